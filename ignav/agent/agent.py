"""The learned agent: a batch of raw observations in, one action per episode out.

    agent = Agent.from_config(cfg.eval, module, name="ours")  # module: a loaded checkpoint's
    agent.reset(batch)            # new episodes: {"slot", "seed", "goal_rgb", "rgb"[, "hfov_deg"]}
    actions = agent.select_action(batch)  # {"slot", "rgb", <the keys of agent.sensors>}

A batch is a dict of equal-length lists, one entry per episode; `slot` names the episode's place
(the env it runs in), so an agent keeps each episode's state (context, goal, detector runs, scan)
by slot. `from_config` reads the `eval` group (ignav.schema.eval) and composes the parts:

- the policy's inference (ignav.models.inference.PolicyInference: FIFO context, the action rule of
  `eval.sampling` and `eval.stop`);
- the step inputs the checkpoint was trained with (`model.inputs`; `eval.inputs` must match), an
  imperfect goal locator's errors on them (ignav.sim.locator.LocatorErrors) or an in-view probe's
  bit (`eval.in_view_probe`, ignav.models.in_view);
- for `eval.stop=detector`, the camera stop (ignav.agent.detector.CameraStop) and its scans
  (ignav.agent.scan);
- for `eval.stop=tracking`, `eval.goal_source=tracker` or a `goal_estimate` input, a goal
  localiser and its tracker (`Tracking`): the camera's estimate of where the goal is, which fills
  `goal_estimate` (the checkpoint's `model.localizer`) and, with `goal_source=tracker`, the goal
  inputs a policy was trained with from the simulator (camera only at test time).

Privileged signals arrive as observation keys: `agent.sensors` maps each key the agent reads to the
env protocol's named sensor (ignav.sim.protocol.SENSORS) and its arguments, and whoever steps the
envs (ignav.eval.rollout) adds `env.sensor(name, **kwargs)` under that key to every step's batch.
`agent.env_members` names the env protocol's members the reset batch carries (`hfov_deg`, for the
locator's false detections). The agent never reads an env itself.
"""

from __future__ import annotations

import time
from collections.abc import Mapping

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from ignav.agent.detector import CameraStop, load_detector_rule
from ignav.agent.scan import Scans
from ignav.errors import IgnavError
from ignav.models.in_view import load_probe, probe_inputs_problem
from ignav.models.inference import PolicyInference, action_rule
from ignav.schema.eval import EvalConfig
from ignav.schema.fields import as_dict, settle
from ignav.sim.locator import LocatorErrors
from ignav.sim.step_inputs import CAMERA_INPUTS, GOAL_INPUTS, check_step_inputs
from ignav.sim.visibility import overlap_seen
from ignav.task import MOVE_FORWARD, STEP_INPUT_DIMS, STOP

GOAL_SOURCES = (None, "tracker")  # eval.goal_source: the goal inputs' own source, or the tracker

# The step-input sensor's keys by the in-view bit asked for (None: the env's own).
STEP_INPUT_KEYS = {None: "step_inputs", True: "step_inputs_seen", False: "step_inputs_unseen"}


def plain(node):
    """A config node as plain Python containers (other values unchanged)."""
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node


# eval_settings' loose names -> their place in the `eval` group (the rest are top-level keys).
_LOOSE = {"k": "sampling", "temperature": "sampling"} | dict.fromkeys(
    ("context_length", "batch_size", "seed"), "online"
)


def eval_settings(**given) -> dict:
    """An `eval` group of the given settings (`k`, `temperature`, `context_length`, `batch_size`,
    `seed` and the group's top-level keys; None: not given), for callers that hold loose settings
    (the training callbacks, DAgger's rounds). `Agent.from_config` fills in the rest from the
    schema (ignav.schema.eval)."""
    out: dict = {}
    for name, value in given.items():
        if value is not None:
            node = out.setdefault(_LOOSE[name], {}) if name in _LOOSE else out
            node[name] = value
    return out


def settings_of(eval_cfg) -> EvalConfig:
    """An `eval` group (a DictConfig or mapping, possibly partial) over the schema's defaults;
    IgnavError (one line, naming the nearest valid key) for a key the group lacks."""
    return settle(EvalConfig, "eval", plain(eval_cfg))


def check_stop_settings(eval_cfg) -> None:
    """Refuse bad `eval.stop*` / `eval.sampling` settings (one line) without a model: the training
    callbacks call it before training begins."""
    ev = settings_of(eval_cfg)
    if ev.stop == "detector":  # bad settings or a missing detector fail first
        load_detector_rule(as_dict(ev.stop_detector))
    action_rule(
        ev.sampling.k, ev.sampling.temperature, ev.stop, as_dict(ev.stop_head), ev.stop_prob
    )


def _same_preprocessing(a, b) -> bool:
    """Whether two goal-fused encoders turn a view into the same input (`preprocess`)."""
    return type(a).preprocess is type(b).preprocess and a.image_size == b.image_size


class _Readings:
    """One slot's sensor readings, shaped as the env protocol's `sensor` (for LocatorErrors)."""

    def __init__(self, batch: Mapping, i: int, hfov_deg: float | None):
        self.batch, self.i, self.hfov_deg = batch, i, hfov_deg

    def sensor(self, name: str, names=None, seen=None):
        if name == "step_inputs":
            return self.batch[STEP_INPUT_KEYS[None if seen is None else bool(seen)]][self.i]
        return self.batch[name][self.i]


class Agent:
    """A trained policy behind `reset(batch)` / `select_action(batch)`; build it with `from_config`.

    Args:
        module: a GCBCModule (or anything with .policy, .context_length and .encode or .encoder).
        rule: the action rule (ignav.models.inference.action_rule).
        context_length: context steps T (None: the module's; at most the policy's positions).
        name: the agent's label.
        inputs: the per-step extra inputs (checked names; the module's own).
        locator: the goal locator's errors on those inputs.
        probe: an in-view probe whose bit replaces the simulator's (or None).
        probe_threshold: the probe says "in view" above this probability.
        camera_stop: the detector's word for `eval.stop=detector` (or None).
        scans: the detector's scans (or None).
        tracking: the goal localiser and tracker (`eval.stop=tracking`, `eval.goal_source=tracker`,
            a `goal_estimate` input), or None.
        goal_source: None (each goal input from its own source) or "tracker" (the goal inputs of
            `ignav.sim.step_inputs.GOAL_INPUTS`, and `goal_estimate`, from the tracker).

    The extra inputs are the env's `step_inputs` sensor at every step (the camera's inputs,
    `goal_estimate`, and with `goal_source=tracker` the goal inputs, from `tracking` instead), and a module with
    `episode_state` carries its recurrent policy's hidden state over whole episodes.
    """

    def __init__(
        self,
        module,
        rule,
        *,
        context_length: int | None = None,
        name: str = "learned",
        inputs: list[str] | None = None,
        locator: LocatorErrors | None = None,
        probe=None,
        probe_threshold: float = 0.5,
        camera_stop: CameraStop | None = None,
        scans: Scans | None = None,
        tracking: Tracking | None = None,
        goal_source: str | None = None,
    ):
        self.module, self.name = module, name
        self.tracking, self.goal_source = tracking, goal_source
        self.policy = module.policy
        self.inputs = list(inputs or [])
        # The inputs the agent computes from the camera; the env's sensor gives the others.
        self.camera_inputs = camera_inputs(self.inputs, goal_source)
        self.env_inputs = [n for n in self.inputs if n not in self.camera_inputs]
        self.locator = locator or LocatorErrors(self.env_inputs, who=name)
        self.probe, self.probe_threshold = probe, float(probe_threshold)
        self.goal_feats: dict[int, torch.Tensor] = {}
        # GCBCModule.encode moves images to the module's device; a bare encoder is called directly.
        self.encoder = getattr(module, "encode", None) or module.encoder
        # A goal-fused encoder encodes each observation with its episode's goal image, kept per slot
        # as the encoder's preprocessed input (`preprocess`: resized once per episode, not per step).
        self.goal_fused = bool(getattr(getattr(module, "encoder", None), "goal_fused", False))
        self.goal_x: dict[int, torch.Tensor] = {}
        self.inference = PolicyInference(
            self.policy,
            rule=rule,
            context_length=int(context_length) if context_length else int(module.context_length),
            episode_state=bool(getattr(module, "episode_state", False)),
        )
        self.camera_stop, self.scans, self.shared_x = camera_stop, scans, False
        if camera_stop is not None:
            camera_stop.to(self.device)
            # The same preprocessing as the policy's encoder: each view is resized once per step.
            self.shared_x = self.goal_fused and _same_preprocessing(
                module.encoder, camera_stop.detector.encoder
            )
        # eval.stop=oracle_seen: slot -> whether the goal image's content has been in view yet.
        self.goal_seen: dict[int, bool] = {}
        self.hfov: dict[int, float] = {}  # slot -> its env's hfov_deg (the locator's false alarms)
        self.T = self.inference.T  # context steps kept per episode
        self.timings = {"encode": 0.0, "decode": 0.0}
        self.sensors = self._sensor_requests()
        self.env_members = ("hfov_deg",) if self.env_inputs and self.locator.detector else ()

    @classmethod
    def from_config(cls, eval_cfg, module, name: str = "learned") -> Agent:
        """The agent of an `eval` group (ignav.schema.eval; missing keys take the defaults)
        over a loaded checkpoint's module; IgnavError (one line) for settings it cannot apply."""
        ev = settings_of(eval_cfg)
        inputs = check_step_inputs(getattr(module, "inputs", None) or [])
        if ev.inputs is not None:
            wanted = check_step_inputs(ev.inputs, "eval.inputs")
            if wanted != inputs:
                raise IgnavError(
                    f"{name}: eval.inputs={wanted} but this checkpoint was trained with "
                    f"model.inputs={inputs}; evaluate a policy trained with those inputs "
                    f"(python -m ignav.train model.inputs=[{','.join(wanted)}]; "
                    "+experiment=privileged trains with [goal_pose]), or leave eval.inputs=null "
                    "to use the checkpoint's own inputs"
                )
        goal_source = ev.goal_source
        _check_goal_source(ev, inputs, name)
        camera = camera_inputs(inputs, goal_source)
        locator = LocatorErrors(
            [n for n in inputs if n not in camera],
            ev.bearing_noise_deg,
            ev.bearing_noise_kind,
            ev.bearing_bins,
            ev.in_view_miss,
            ev.in_view_false_alarm,
            who=name,
        )
        probe = None
        if ev.in_view_probe:
            probe = _load_probe(ev.in_view_probe, module, inputs, locator, name)
        threshold = ev.in_view_probe_threshold
        if not 0 < float(threshold) < 1:
            raise IgnavError(
                f"eval.in_view_probe_threshold={threshold}: give a probability "
                "strictly between 0 and 1 (e.g. 0.5)"
            )
        rule = action_rule(
            ev.sampling.k,
            ev.sampling.temperature,
            ev.stop,
            as_dict(ev.stop_head),
            ev.stop_prob,
        )
        camera_stop, scans = None, None
        if getattr(rule, "source", None) == "detector":
            detector, det_threshold, n, scan = load_detector_rule(as_dict(ev.stop_detector))
            camera_stop = CameraStop(detector, det_threshold, n)
            scans = Scans(scan) if scan.active else None
        tracking = None
        stop_tracking = getattr(rule, "source", None) == "tracking"
        if stop_tracking or goal_source == "tracker" or set(CAMERA_INPUTS) & set(inputs):
            tracking = _tracking(as_dict(ev.tracking), module, inputs, stop_tracking, name)
        agent = cls.__new__(cls)
        Agent.__init__(
            agent,
            module,
            rule,
            context_length=ev.online.context_length,
            name=name,
            inputs=inputs,
            locator=locator,
            probe=probe,
            probe_threshold=threshold,
            camera_stop=camera_stop,
            scans=scans,
            tracking=tracking,
            goal_source=goal_source,
        )
        return agent

    def _sensor_requests(self) -> dict[str, tuple[str, dict]]:
        """obs key -> (the env protocol's sensor, its keyword arguments), for each key read."""
        want: dict[str, tuple[str, dict]] = {}
        source = getattr(self.inference.rule, "source", None)
        if source == "oracle_view":
            want["at_goal"] = ("at_goal", {})
        elif source == "oracle_seen":
            want["goal_overlap"] = ("goal_overlap", {})
        if source in ("oracle", "oracle_seen") or (self.scans and self.scans.settings.oracle):
            want["stop_would_succeed"] = ("stop_would_succeed", {})
        if self.env_inputs:
            names = list(self.env_inputs)
            if self.probe is None and not self.locator.detector:
                want["step_inputs"] = ("step_inputs", {"names": names})
            else:  # the in-view bit is the probe's or the locator's: both readings
                for seen in (True, False):
                    want[STEP_INPUT_KEYS[seen]] = ("step_inputs", {"names": names, "seen": seen})
            if self.probe is None and self.locator.detector:
                want["goal_visible"] = ("goal_visible", {})
                want["goal_bearing"] = ("goal_bearing", {})
        return want

    @property
    def device(self) -> torch.device:
        return self.inference.device

    def _encode(self, images, slots, images_x: torch.Tensor | None = None) -> torch.Tensor:
        """Features [n, D] of uint8 views [n,H,W,3] (a list of arrays); a goal-fused encoder pairs
        each with its slot's preprocessed goal, and takes `images_x`, the views preprocessed
        already, where the detector's preprocessing gave them."""
        t0 = time.perf_counter()
        with torch.no_grad():
            if self.goal_fused:
                encoder = self.module.encoder
                if images_x is None:
                    images_x = encoder.preprocess(torch.from_numpy(np.stack(images)))
                goals_x = torch.stack([self.goal_x[s] for s in slots])
                feats = encoder.fuse(images_x, goals_x).float()
            else:
                feats = self.encoder(torch.from_numpy(np.stack(images)).to(self.device)).float()
        if feats.is_cuda:
            # Kernels run asynchronously; without a sync the encoder's time would show up as decode.
            torch.cuda.synchronize(feats.device)
        self.timings["encode"] += time.perf_counter() - t0
        return feats

    def reset(self, batch: Mapping) -> None:
        """Start new episodes: encode their goals (`goal_rgb`), start their contexts, seeded by
        `seed` (the episode's own RNG)."""
        slots, seeds = list(batch["slot"]), list(batch["seed"])
        goals = list(batch["goal_rgb"])
        t0 = time.perf_counter()
        with torch.no_grad():
            goals_x = None  # the policy's encoder's preprocessed goals (goal-fused only)
            if self.goal_fused:
                goals_x = self.module.encoder.preprocess(torch.from_numpy(np.stack(goals)))
                self.goal_x.update(zip(slots, goals_x))
            if self.camera_stop is not None:
                detector_x = goals_x if self.shared_x else None
                if detector_x is None:
                    detector_x = self.camera_stop.preprocess(goals)
                self.camera_stop.reset(slots, detector_x)
        self.timings["encode"] += time.perf_counter() - t0
        if self.scans is not None:
            self.scans.reset(slots)
        self.goal_seen.update(dict.fromkeys(slots, False))
        if self.tracking is not None:
            self.tracking.reset(slots, goals)
        if "hfov_deg" in batch:
            self.hfov.update(zip(slots, batch["hfov_deg"]))
        for slot, seed in zip(slots, seeds, strict=True) if self.locator.active else ():
            self.locator.start(slot, seed)
        goal_feats = self._encode(goals, slots, goals_x)  # the goal token: (goal, goal) if fused
        if self.probe is not None:
            self.goal_feats.update(zip(slots, goal_feats))
        self.inference.reset(slots, goal_feats, seeds)

    def select_action(self, batch: Mapping) -> list[int]:
        """One action per row of `batch`: encode the new views (`rgb`) in one batch, decode all
        contexts in one batch and apply the rule.

        Slots in a scan (`eval.stop_detector.scan_*`, ignav.agent.scan) only read the detector: the
        policy neither sees nor decides those steps."""
        slots = list(batch["slot"])
        images = list(batch["rgb"])
        det_p, obs_x, detected = None, None, None
        if self.camera_stop is not None:
            det_p, obs_x = self._detector_probs(images, slots)
            detected = self.camera_stop.says_stop(slots, det_p)
        scans = self.scans
        # Rows in a scan as the step begins take the scan's action; the policy decides the rest.
        in_scan = [scans is not None and scans.scanning(s) for s in slots]
        deciding = [i for i, scanning in enumerate(in_scan) if not scanning]
        actions = [STOP] * len(slots)
        for i, scanning in enumerate(in_scan):
            if scanning:
                actions[i] = scans.during(slots[i], detected[i])
        if not deciding:
            return actions
        if obs_x is not None and len(deciding) < len(obs_x):
            obs_x = obs_x[deciding]
        chosen_slots = [slots[i] for i in deciding]
        feats = self._encode([images[i] for i in deciding], chosen_slots, obs_x)
        t0 = time.perf_counter()
        estimate = None
        if self.tracking is not None:  # the localiser's fixes of the new views, and the track
            estimate = self.tracking.observe([images[i] for i in deciding], chosen_slots)
            self.timings["localize"] = self.timings.get("localize", 0.0) + (
                time.perf_counter() - t0
            )
        extra = None
        if self.env_inputs:
            if self.probe is not None:  # the probe's bit from the camera, not the simulator
                said = self._probe_says(feats, chosen_slots)
                rows = [batch[STEP_INPUT_KEYS[b]][i] for i, b in zip(deciding, said)]
            else:
                rows = [
                    self.locator.row(s, _Readings(batch, i, self.hfov.get(s)))
                    for i, s in zip(deciding, chosen_slots)
                ]
            extra = np.stack(rows)
        if self.camera_inputs:
            extra = self._with_camera_inputs(extra, estimate, chosen_slots)
        if extra is not None:
            extra = torch.from_numpy(extra)
        at_goal, rule = None, self.inference.rule
        if getattr(rule, "needs_at_goal", False):
            if rule.source == "detector":  # eval.stop=detector: the camera's word
                at_goal = [detected[i] for i in deciding]
            elif rule.source == "tracking":  # eval.stop=tracking: the camera's goal tracker
                at_goal = self.tracking.says(chosen_slots)
            elif rule.source == "oracle_view":  # eval.stop=oracle_view (privileged)
                # The default region: within 0.75 m, facing within 30 deg of the goal heading.
                at_goal = [batch["at_goal"][i] for i in deciding]
            elif rule.source == "oracle_seen":  # within reach, once the goal view was seen
                for i, s in zip(deciding, chosen_slots):
                    self.goal_seen[s] = self.goal_seen[s] or bool(
                        overlap_seen(batch["goal_overlap"][i])
                    )
                at_goal = [
                    self.goal_seen[s] and batch["stop_would_succeed"][i]
                    for i, s in zip(deciding, chosen_slots)
                ]
            else:
                at_goal = [batch["stop_would_succeed"][i] for i in deciding]
        kw = {} if at_goal is None else {"at_goal": at_goal}  # only rules that read it get it
        chosen = self.inference.select_action(chosen_slots, feats, extra, **kw)
        if scans is not None:
            p_stop = torch.softmax(self.inference.last_logits.float(), dim=-1)[:, STOP].tolist()
            near = [scans.settings.oracle and batch["stop_would_succeed"][i] for i in deciding]
            chosen = [
                a if a == STOP else scans.before_move(s, a, p_stop[j], float(det_p[i]), near[j])
                for j, (i, s, a) in enumerate(zip(deciding, chosen_slots, chosen, strict=True))
            ]
        for i, a in zip(deciding, chosen, strict=True):
            actions[i] = a
        if self.tracking is not None:
            self.tracking.took(chosen_slots, chosen, [images[i] for i in deciding])
        self.timings["decode"] += time.perf_counter() - t0
        return actions

    def _with_camera_inputs(self, env_rows, estimate, slots) -> np.ndarray:
        """The step inputs [n, E] in `self.inputs` order: the env's rows of `env_inputs` with the
        camera's blocks spliced in (`goal_estimate`: the localiser's estimate, or the tracker's
        goal with `goal_source=tracker`; `goal_tracked` and, with `goal_source=tracker`, the goal
        inputs: the tracker's goal; ignav.localize.inputs)."""
        from ignav.localize.inputs import camera_rows, tracked_inputs

        tracked = self.tracking.goal(slots)
        blocks, at = [], 0
        for name in self.inputs:
            width = STEP_INPUT_DIMS[name]
            if name in CAMERA_INPUTS:
                seen = tracked if self.goal_source == "tracker" else estimate
                blocks.append(camera_rows(name, seen, tracked))
            elif name in self.camera_inputs:
                blocks.append(tracked_inputs([name], tracked))
            else:
                blocks.append(env_rows[:, at : at + width])
                at += width
        return np.concatenate(blocks, axis=1).astype(np.float32)

    def _detector_probs(self, images, slots) -> tuple[torch.Tensor, torch.Tensor | None]:
        """The stop detector's probability of "inside the STOP region" per slot [n] (CPU), and the
        views as it preprocessed them where the policy's encoder preprocesses alike (else None)."""
        t0 = time.perf_counter()
        images_x = self.camera_stop.preprocess(images)
        probs = self.camera_stop.probs(slots, images_x)
        self.timings["encode"] += time.perf_counter() - t0
        return probs, (images_x if self.shared_x else None)

    def _probe_says(self, feats: torch.Tensor, slots) -> list[bool]:
        goals = torch.stack([self.goal_feats[s] for s in slots])
        probe = self.probe.to(feats.device)
        return [bool(b) for b in probe.in_view(feats, goals, self.probe_threshold).cpu()]


def _load_probe(path: str, module, inputs, locator, name: str):
    problem = probe_inputs_problem(inputs)
    if problem or locator.active:
        raise IgnavError(
            f"{name}: eval.in_view_probe: "
            + (problem or "it cannot be combined with the eval locator errors")
            + "; evaluate a policy trained with model.inputs=[goal_in_view] (or "
            "[goal_overlap]; no locator errors), or leave eval.in_view_probe=null"
        )
    probe, _ = load_probe(path, str(getattr(module.encoder, "key", "")), inputs=inputs)
    return probe


class Tracking:
    """A goal localiser and a `GoalTracker` over the agent's slots: `eval.stop=tracking`,
    `eval.goal_source=tracker` and a `goal_estimate` input share it.

    Each step `observe` first carries every slot's track through the action the slot took
    (a forward move whose view did not change is a collision: the camera's own bump sensor),
    then takes in the localiser's fixes of the new (goal image, view) pairs and returns that
    estimate. `says` is the stop rule: the tracked goal within `radius` m, confirmed by a fix
    within `confirmed_within` steps; `goal` is the tracked goal of the slots."""

    def __init__(self, localizer, tracker, radius: float, confirmed_within: int):
        self.localizer, self.tracker = localizer, tracker
        self.radius, self.confirmed_within = float(radius), int(confirmed_within)
        self.goals: dict[int, np.ndarray] = {}
        self.last: dict[int, tuple[int, np.ndarray]] = {}  # slot -> (its action, the view it saw)

    def reset(self, slots, goals) -> None:
        self.tracker.ensure(max(slots) + 1)
        self.tracker.reset(list(slots))
        for s, g in zip(slots, goals, strict=True):
            self.goals[s] = np.asarray(g)
            self.last.pop(s, None)

    def observe(self, images, slots):
        """The localiser's estimate of the slots' new views (a GoalEstimate), once the tracks
        were moved by the slots' last actions and updated with it."""
        moved = [i for i, s in enumerate(slots) if s in self.last]
        if moved:
            acts = np.array([self.last[slots[i]][0] for i in moved])
            bumped = np.array(
                [a == MOVE_FORWARD and np.array_equal(self.last[slots[i]][1], images[i])
                 for a, i in zip(acts, moved, strict=True)]
            )  # fmt: skip
            self.tracker.move(acts, bumped, [slots[i] for i in moved])
        goals = np.stack([self.goals[s] for s in slots])
        estimate = self.localizer.estimate(goals, np.stack(images))
        self.tracker.update(estimate, slots)
        return estimate

    def says(self, slots) -> list[bool]:
        return self.tracker.stop(self.radius, self.confirmed_within, slots).tolist()

    def goal(self, slots):
        """The tracked goal (a GoalEstimate) of each slot of `slots`."""
        return self.tracker.goal().take(np.asarray(slots, np.int64))

    def took(self, slots, actions, images) -> None:
        for s, a, img in zip(slots, actions, images, strict=True):
            self.last[s] = (int(a), img)


def camera_inputs(inputs, goal_source) -> list[str]:
    """The inputs of `inputs` the agent computes from the camera: `CAMERA_INPUTS`, and with
    `goal_source=tracker` the goal inputs too (the env's sensor gives the others)."""
    return [
        n for n in inputs if n in CAMERA_INPUTS or (goal_source == "tracker" and n in GOAL_INPUTS)
    ]


def _check_goal_source(ev, inputs, name: str) -> None:
    """IgnavError (one line) where `eval.goal_source` cannot apply to this checkpoint or these
    settings."""
    goal_source = ev.goal_source
    if goal_source not in GOAL_SOURCES:
        raise IgnavError(
            f"eval.goal_source={goal_source!r}: choose null (each goal input from its own "
            "source) or tracker (camera only: the goal tracker fills the goal inputs)"
        )
    camera = [n for n in inputs if n in CAMERA_INPUTS]
    if goal_source == "tracker":
        goal = [n for n in inputs if n in GOAL_INPUTS]
        if not goal and not camera:
            raise IgnavError(
                f"{name}: eval.goal_source=tracker fills a goal-pose input, but this checkpoint "
                f"was trained with model.inputs={inputs}; evaluate a policy trained with "
                "[goal_pose] or [goal_pose_in_view] (+experiment=privileged / "
                "privileged_in_view), or leave eval.goal_source=null"
            )
        errors = [
            k
            for k in ("bearing_noise_deg", "bearing_bins", "in_view_miss", "in_view_false_alarm")
            if getattr(ev, k)
        ]
        if errors or ev.in_view_probe:
            what = f"eval.{errors[0]}" if errors else "eval.in_view_probe"
            raise IgnavError(
                f"{name}: eval.goal_source=tracker takes the goal inputs from the tracker, so "
                f"{what} has nothing to act on; leave it at its default"
            )


def _tracking(settings: dict, module, inputs, stop: bool, who: str) -> Tracking:
    """`eval.tracking`'s localiser and tracker. A camera-input policy's localiser is the one it
    was trained with (`model.localizer`, its settings checked against the training's);
    `eval.tracking.localizer` must then name the same one. One line for a missing localiser."""
    from ignav.localize import build_localizer
    from ignav.localize.cache import localizer_settings, settings_key
    from ignav.localize.tracker import GoalTracker, TrackerConfig

    name = settings["localizer"]
    camera = [n for n in inputs if n in CAMERA_INPUTS]
    if camera:
        trained = getattr(module, "localizer", None)
        if not trained:
            raise IgnavError(
                f"{who}: this checkpoint takes model.inputs=[{camera[0]}] but names no "
                "model.localizer; retrain it with model.localizer=geometric (or learned)"
            )
        if name and str(name) != str(trained):
            raise IgnavError(
                f"{who}: eval.tracking.localizer={name} but this {camera[0]} policy was trained "
                f"with model.localizer={trained}; set eval.tracking.localizer={trained}"
            )
        name = trained
    elif not name:
        raise IgnavError(
            "eval.stop=tracking needs a goal localiser: set eval.tracking.localizer=geometric "
            "(or learned)"
            if stop
            else "eval.goal_source=tracker needs a goal localiser: set "
            "eval.tracking.localizer=geometric (or learned)"
        )
    localizer = build_localizer(str(name))
    key = (getattr(module, "hparams", None) or {}).get("localizer_key")
    if camera and key:
        now = settings_key(localizer_settings(localizer))
        if now != key:
            raise IgnavError(
                f"{who}: this {camera[0]} policy was trained on localiser {key}, but {name}'s "
                f"settings now give {now}; retrain it (python -m ignav.train "
                f"model.inputs=[{camera[0]}] model.localizer={name})"
            )
    config = TrackerConfig.from_settings(settings)
    return Tracking(
        localizer,
        GoalTracker(0, config),
        settings["radius"],
        settings["confirmed_within"],
    )
