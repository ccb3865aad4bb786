"""Batched online rollouts: agents (learned / expert / random) stepping `batch_size` environments.

`rollout` keeps `batch_size` environments stepping together. Every step the agent sees the active
slots at once, so a learned agent encodes all new observations in one encoder call and its
inference object (ignav.models.inference.PolicyInference: FIFO context, action rule) decodes all
contexts in one policy call. An episode's outcome depends only on that episode: its RNG is seeded
from (seed, episode_id) with a stable hash, never from the batch order or Python's `hash`, so
results do not change with the batch size (up to float differences between batched and unbatched
matmuls).

Results report the env's own measures (its final `info`: success, SPL, SoftSPL, distance and path
length, defined in ignav.sim.metrics); this module only adds what the env does not track per
episode (NRNS success from the final euclidean distance, the closest the agent came to the goal,
collisions counted per kind - walls and furniture -, whether the goal view is blank, and the
failure taxonomy of ignav.eval.metrics).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import time
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from ignav.errors import IgnavError
from ignav.eval.metrics import classify_failure
from ignav.eval.scan import Scans, load_detector_rule
from ignav.models.in_view import load_probe, probe_inputs_problem
from ignav.models.inference import PolicyInference, action_rule
from ignav.sim.locator import LocatorErrors
from ignav.sim.metrics import nrns_success
from ignav.sim.protocol import env_class, make_env
from ignav.sim.step_inputs import check_step_inputs
from ignav.sim.views import blank_view
from ignav.sim.visibility import overlap_seen
from ignav.task import MOVE_FORWARD, NUM_ACTIONS, STOP, TURN_LEFT, TURN_RIGHT

MOVES = (MOVE_FORWARD, TURN_LEFT, TURN_RIGHT)  # every action but STOP


def episode_seed(seed: int, episode_id: str) -> int:
    """A 63-bit seed from (seed, episode_id) that is stable across processes and batch orders."""
    digest = hashlib.sha256(f"{int(seed)}:{episode_id}".encode()).digest()
    return int.from_bytes(digest[:8], "little") & ((1 << 63) - 1)


@dataclasses.dataclass
class EpisodeResult:
    """Everything measured in one rollout episode (frames only for recorded episodes)."""

    episode_id: str
    scene_id: str
    path_type: str
    difficulty: str
    geodesic_distance: float
    success: float
    spl: float
    soft_spl: float
    nrns_success: float
    distance_to_goal: float
    final_euclidean: float
    collisions: int
    wall_collisions: int
    furniture_collisions: int
    min_distance_to_goal: float  # the least distance_to_goal at any step, the start included
    blank_goal: bool  # the goal image is mostly one flat surface (ignav.sim.views.blank_view)
    episode_length: int
    path_length: float
    called_stop: bool
    truncated: bool
    failure: str | None
    actions: list[int]
    path: list[tuple[float, float]]
    frames: list[np.ndarray] | None = None
    episode: Any = dataclasses.field(default=None, repr=False)

    def to_json(self) -> dict[str, Any]:
        """A JSON-serialisable dict of every field except the frames and the episode object."""
        skip = ("frames", "episode")
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in skip}
        d["actions"] = list(self.actions)
        d["path"] = [[round(float(x), 4), round(float(y), 4)] for x, y in self.path]
        return d


# ------------------------------------------------------------------------------------------------
# Agents
# ------------------------------------------------------------------------------------------------


class Agent(Protocol):
    """A batched agent; slots are indices of the parallel environments."""

    name: str

    def reset(
        self, slots: list[int], episodes: list, obs: list[dict], envs: list, seeds: list[int]
    ):
        """Start the given episodes in the given slots."""

    def act(self, slots: list[int], obs: list[dict], envs: list) -> list[int]:
        """Next action for each active slot."""


def _same_preprocessing(a, b) -> bool:
    """Whether two goal-fused encoders turn a view into the same input (`preprocess`)."""
    return type(a).preprocess is type(b).preprocess and a.image_size == b.image_size


class LearnedAgent:
    """A trained policy: encodes observations, then its PolicyInference picks the actions.

    Args:
        module: a GCBCModule (or anything with .policy, .context_length and .encode or .encoder).
        k: top-k sampling (1 = greedy).
        temperature: sampling temperature.
        context_length: context steps T (default: the module's; at most the policy's positions).
        name: the agent's label.
        stop: the stop rule (`eval.stop`: sample | argmax | prob | head | oracle | oracle_view |
            oracle_seen | detector; see ignav.models.inference.action_rule).
        stop_head: the head rule's settings (`eval.stop_head`: tau, n).
        stop_prob: the prob rule's STOP probability threshold (`eval.stop_prob`).
        stop_detector: the detector rule's settings (`eval.stop_detector`: path, a directory of
            `python -m ignav.stop_detector`; threshold, the probability from which its "inside
            the STOP region" counts; n, how many consecutive steps it must say so; scan_policy_prob,
            scan_detector_prob, scan_oracle, scan_cooldown: when the agent turns a full circle in
            place, reading the detector at every heading, ignav.eval.scan). Read for stop="detector"
            only: the agent runs that camera-only detector on every step's (observation, goal
            image) and STOPs on its word.
        inputs: the per-step extra inputs requested (`eval.inputs`); None: the module's own
            (`module.inputs`, what it was trained with). Any other list is an error naming the fix.
        bearing_noise_deg, bearing_noise_kind, bearing_bins, in_view_miss,
        in_view_false_alarm: `eval.<same name>`, an imperfect goal locator's errors on the goal
            inputs (ignav.sim.locator.LocatorErrors: a Gaussian bearing error per step or per
            episode, a binned bearing, missed and false detections); 0: exact. A checkpoint whose
            inputs they cannot apply to refuses them, one line naming the fix.
        in_view_probe: `eval.in_view_probe`: a probe directory (ignav.models.in_view) whose MLP on
            this agent's own encoder features says whether the goal is in view; the bit of
            `model.inputs=[goal_in_view]` then comes from it, not from the simulator, so the
            policy acts on its camera alone. Refused for other goal inputs, beside locator errors,
            or for a probe fitted on another encoder's features.
        in_view_probe_threshold: `eval.in_view_probe_threshold`: the probe says "in view" above
            this probability (0.5 by default; lower: fewer misses, more false alarms).

    The extra inputs (ignav.sim.step_inputs) are computed from each env's state at every step, and a
    module with `episode_state` carries its recurrent policy's hidden state over whole episodes.
    """

    def __init__(
        self,
        module,
        k: int = 2,
        temperature: float = 1.0,
        context_length: int | None = None,
        name: str = "learned",
        stop: str = "sample",
        stop_head: dict | None = None,
        stop_prob: float = 0.5,
        stop_detector: dict | None = None,
        inputs=None,
        bearing_noise_deg: float = 0.0,
        bearing_noise_kind: str = "step",
        bearing_bins: int = 0,
        in_view_miss: float = 0.0,
        in_view_false_alarm: float = 0.0,
        in_view_probe: str | None = None,
        in_view_probe_threshold: float = 0.5,
    ):
        self.module, self.name = module, name
        self.policy = module.policy
        self.inputs = check_step_inputs(getattr(module, "inputs", None) or [])
        if inputs is not None:
            wanted = check_step_inputs(inputs, "eval.inputs")
            if wanted != self.inputs:
                raise IgnavError(
                    f"{name}: eval.inputs={wanted} but this checkpoint was trained with "
                    f"model.inputs={self.inputs}; evaluate a policy trained with those inputs "
                    f"(python -m ignav.train model.inputs=[{','.join(wanted)}]; "
                    "+experiment=privileged trains with [goal_pose]), or leave eval.inputs=null "
                    "to use the checkpoint's own inputs"
                )
        self.locator = LocatorErrors(
            self.inputs,
            bearing_noise_deg,
            bearing_noise_kind,
            bearing_bins,
            in_view_miss,
            in_view_false_alarm,
            who=name,
        )
        self.probe = None
        if in_view_probe:
            self.probe = self._load_probe(in_view_probe, module)
        self.probe_threshold = float(in_view_probe_threshold)
        if not 0 < self.probe_threshold < 1:
            raise IgnavError(
                f"eval.in_view_probe_threshold={in_view_probe_threshold}: give a probability "
                "strictly between 0 and 1 (e.g. 0.5)"
            )
        self.goal_feats: dict[int, torch.Tensor] = {}
        # GCBCModule.encode moves images to the module's device; a bare encoder is called directly.
        self.encoder = getattr(module, "encode", None) or module.encoder
        # A goal-fused encoder encodes each observation with its episode's goal image, kept per slot
        # as the encoder's preprocessed input (`preprocess`: resized once per episode, not per step).
        self.goal_fused = bool(getattr(getattr(module, "encoder", None), "goal_fused", False))
        self.goal_x: dict[int, torch.Tensor] = {}
        rule = action_rule(k, temperature, stop, stop_head, stop_prob)
        self.inference = PolicyInference(
            self.policy,
            rule=rule,
            context_length=int(context_length) if context_length else int(module.context_length),
            episode_state=bool(getattr(module, "episode_state", False)),
        )
        self.detector, self.scans, self.shared_x = None, None, False
        if getattr(rule, "source", None) == "detector":
            detector, self.detector_threshold, self.detector_n, scan = load_detector_rule(
                stop_detector
            )
            self.detector = detector.to(self.device)
            self.detector_runs: dict[int, int] = {}  # slot -> consecutive steps it said "inside"
            self.detector_goal_x: dict[int, torch.Tensor] = {}  # slot -> its preprocessed goal
            # The same preprocessing as the policy's encoder: each view is resized once per step.
            self.shared_x = self.goal_fused and _same_preprocessing(
                module.encoder, detector.encoder
            )
            self.scans = Scans(scan) if scan.active else None
        # eval.stop=oracle_seen: slot -> whether the goal image's content has been in view yet.
        self.goal_seen: dict[int, bool] = {}
        self.T = self.inference.T  # context steps kept per episode
        self.timings = {"encode": 0.0, "decode": 0.0}

    def _load_probe(self, path: str, module):
        problem = probe_inputs_problem(self.inputs)
        if problem or self.locator.active:
            raise IgnavError(
                f"{self.name}: eval.in_view_probe: "
                + (problem or "it cannot be combined with the eval locator errors")
                + "; evaluate a policy trained with model.inputs=[goal_in_view] (or "
                "[goal_overlap]; no locator errors), or leave eval.in_view_probe=null"
            )
        probe, _ = load_probe(path, str(getattr(module.encoder, "key", "")), inputs=self.inputs)
        return probe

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

    def reset(self, slots, episodes, obs, envs, seeds) -> None:
        """Encode the goals of the new episodes and start their contexts."""
        goals = [o["goal_rgb"] for o in obs]
        t0 = time.perf_counter()
        with torch.no_grad():
            goals_x = None  # the policy's encoder's preprocessed goals (goal-fused only)
            if self.goal_fused:
                goals_x = self.module.encoder.preprocess(torch.from_numpy(np.stack(goals)))
                self.goal_x.update(zip(slots, goals_x))
            if self.detector is not None:
                detector_x = goals_x if self.shared_x else None
                if detector_x is None:
                    detector_x = self.detector.encoder.preprocess(torch.from_numpy(np.stack(goals)))
                self.detector_goal_x.update(zip(slots, detector_x))
                self.detector_runs.update(dict.fromkeys(slots, 0))
        self.timings["encode"] += time.perf_counter() - t0
        if self.scans is not None:
            self.scans.reset(slots)
        self.goal_seen.update(dict.fromkeys(slots, False))
        for slot, seed in zip(slots, seeds, strict=True) if self.locator.active else ():
            self.locator.start(slot, seed)
        goal_feats = self._encode(goals, slots, goals_x)  # the goal token: (goal, goal) if fused
        if self.probe is not None:
            self.goal_feats.update(zip(slots, goal_feats))
        self.inference.reset(slots, goal_feats, seeds)

    def act(self, slots, obs, envs) -> list[int]:
        """Encode the new observations in one batch; decode all contexts in one batch and sample.

        Slots in a scan (`eval.stop_detector.scan_*`, ignav.eval.scan) only read the detector: the
        policy neither sees nor decides those steps."""
        det_p, obs_x = (
            self._detector_probs(obs, slots) if self.detector is not None else (None, None)
        )
        detected = self._detector_runs(slots, det_p) if det_p is not None else None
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
        slots, obs = [slots[i] for i in deciding], [obs[i] for i in deciding]
        if obs_x is not None and len(deciding) < len(obs_x):
            obs_x = obs_x[deciding]
        feats = self._encode([o["rgb"] for o in obs], slots, obs_x)
        t0 = time.perf_counter()
        extra = None
        if self.inputs:
            if self.probe is not None:  # the probe's bit from the camera, not the simulator
                said = self._probe_says(feats, slots)
                rows = [
                    envs[s].sensor("step_inputs", names=self.inputs, seen=b)
                    for s, b in zip(slots, said)
                ]
            else:
                rows = [self.locator.row(s, envs[s]) for s in slots]
            extra = torch.from_numpy(np.stack(rows))
        at_goal, rule = None, self.inference.rule
        if getattr(rule, "needs_at_goal", False):
            if rule.source == "detector":  # eval.stop=detector: the camera's word
                at_goal = [detected[i] for i in deciding]
            elif rule.source == "oracle_view":  # eval.stop=oracle_view / oracle (privileged)
                # The default region: within 0.75 m, facing within 30 deg of the goal heading.
                at_goal = [envs[s].sensor("at_goal") for s in slots]
            elif rule.source == "oracle_seen":  # within reach, once the goal view was seen
                for s in slots:
                    self.goal_seen[s] = self.goal_seen[s] or bool(
                        overlap_seen(envs[s].sensor("goal_overlap"))
                    )
                at_goal = [
                    self.goal_seen[s] and envs[s].sensor("stop_would_succeed") for s in slots
                ]
            else:
                at_goal = [envs[s].sensor("stop_would_succeed") for s in slots]
        kw = {} if at_goal is None else {"at_goal": at_goal}  # only rules that read it get it
        chosen = self.inference.select_action(slots, feats, extra, **kw)
        if scans is not None:
            p_stop = torch.softmax(self.inference.last_logits.float(), dim=-1)[:, STOP].tolist()
            near = [scans.settings.oracle and envs[s].sensor("stop_would_succeed") for s in slots]
            chosen = [
                a if a == STOP else scans.before_move(s, a, p_stop[j], float(det_p[i]), near[j])
                for j, (i, s, a) in enumerate(zip(deciding, slots, chosen, strict=True))
            ]
        for i, a in zip(deciding, chosen, strict=True):
            actions[i] = a
        self.timings["decode"] += time.perf_counter() - t0
        return actions

    def _detector_probs(self, obs, slots) -> tuple[torch.Tensor, torch.Tensor | None]:
        """The stop detector's probability of "inside the STOP region" per slot [n] (CPU), and the
        views as it preprocessed them where the policy's encoder preprocesses alike (else None)."""
        t0 = time.perf_counter()
        images_x = self.detector.encoder.preprocess(
            torch.from_numpy(np.stack([o["rgb"] for o in obs]))
        )
        goals_x = torch.stack([self.detector_goal_x[s] for s in slots])
        probs = self.detector.prob_preprocessed(images_x, goals_x).cpu()
        self.timings["encode"] += time.perf_counter() - t0
        return probs, (images_x if self.shared_x else None)

    def _detector_runs(self, slots, probs: torch.Tensor) -> list[bool]:
        """Whether the detector has said "inside" for n consecutive steps, per slot."""
        said = []
        for s, p in zip(slots, probs, strict=True):
            run = self.detector_runs.get(s, 0) + 1 if p >= self.detector_threshold else 0
            self.detector_runs[s] = run
            said.append(run >= self.detector_n)
        return said

    def _probe_says(self, feats: torch.Tensor, slots) -> list[bool]:
        goals = torch.stack([self.goal_feats[s] for s in slots])
        probe = self.probe.to(feats.device)
        return [bool(b) for b in probe.in_view(feats, goals, self.probe_threshold).cpu()]


class ExpertAgent:
    """The oracle: the env's shortest-path expert towards the goal pose (`env.expert()`)."""

    name = "expert"

    def __init__(self, stop_radius: float | None = None):
        self.stop_radius = stop_radius
        self.followers: dict[int, Any] = {}

    def reset(self, slots, episodes, obs, envs, seeds) -> None:
        """Ask each new episode's env for its oracle expert."""
        kw = {} if self.stop_radius is None else {"stop_radius": self.stop_radius}
        for slot in slots:
            self.followers[slot] = envs[slot].expert(**kw)

    def act(self, slots, obs, envs) -> list[int]:
        """The expert's next action in each env's current state."""
        return [int(self.followers[s].next_action()) for s in slots]


class RandomAgent:
    """Uniformly random actions: STOP included (as in habitat-lab's RandomAgent) or never.

    With STOP among the four actions an episode stops after about four steps, so its figures say
    little; `stop=False` draws uniformly among the three moves and never stops, so every episode
    runs to its step limit and its SPL, SoftSPL and final distance show how far chance walks.

    Args:
        stop: whether STOP is one of the actions drawn.
        name: the agent's label.
    """

    def __init__(self, stop: bool = True, name: str | None = None):
        self.stop = bool(stop)
        self.name = name or ("random" if self.stop else "random_no_stop")
        self.actions = tuple(range(NUM_ACTIONS)) if self.stop else MOVES
        self.rngs: dict[int, np.random.Generator] = {}

    def reset(self, slots, episodes, obs, envs, seeds) -> None:
        """One seeded generator per new episode."""
        for slot, s in zip(slots, seeds):
            self.rngs[slot] = np.random.default_rng(s)

    def act(self, slots, obs, envs) -> list[int]:
        """One uniform action per slot."""
        return [int(self.actions[self.rngs[s].integers(len(self.actions))]) for s in slots]


# ------------------------------------------------------------------------------------------------
# The rollout loop
# ------------------------------------------------------------------------------------------------


def make_env_factory(sim_cfg) -> Callable[[], Any]:
    """A factory of the env the `sim` config group names (`_target_`; GridHouse without one)."""
    if isinstance(sim_cfg, DictConfig):  # plain containers for the frozen dataclasses
        sim_cfg = OmegaConf.to_container(sim_cfg, resolve=True)
    cfg = dict(sim_cfg or {})
    env_class(cfg)  # a bad `_target_` is refused here, before any rollout
    return lambda: make_env(cfg)


@dataclasses.dataclass
class _Slot:
    index: int  # position of the episode in the input list
    episode: Any
    actions: list
    collided: list
    collision_kinds: list
    min_distance: float
    path: list  # positions: the start, then each one a step moved to
    blank_goal: bool
    frames: list | None
    last_info: dict


def rollout(
    agent: Agent,
    episodes: Sequence,
    make_env: Callable[[], Any],
    batch_size: int = 8,
    seed: int = 0,
    nrns_radius: float = 1.0,
    record: set[str] | None = None,
    frame_fn: Callable[[Any, dict], np.ndarray] | None = None,
    progress: bool = False,
    timings: dict | None = None,
) -> list[EpisodeResult]:
    """Run every episode to STOP or its step limit with `batch_size` envs; results in input order.

    The envs are read through the env protocol only (ignav.sim.protocol, docs/ENV_PROTOCOL.md):
    each step's `info` carries the env's measures (distance_to_goal, success, spl, soft_spl,
    path_length, collided, collision_kind, position); success therefore uses the env's own
    success distance, and so does the failure taxonomy (the env's `success_distance`). `nrns_radius` is the NRNS success radius (euclidean, no STOP needed).
    `record` names episode ids whose frames are kept: `frame_fn(env, obs)` turns each step into a
    picture (default: the egocentric RGB).
    """
    if batch_size < 1:
        raise IgnavError(f"batch_size must be >= 1, got {batch_size}")
    episodes = list(episodes)
    record = set(record or ())
    frame_fn = frame_fn or (lambda env, obs: obs["rgb"])
    envs = [make_env() for _ in range(min(batch_size, len(episodes)))]
    results: list[EpisodeResult | None] = [None] * len(episodes)
    slots: dict[int, _Slot] = {}
    obs: dict[int, dict] = {}
    pending = iter(enumerate(episodes))
    sim_time = 0.0
    steps = 0
    bar = None
    if progress:
        bar = tqdm(total=len(episodes), desc=f"rollout {getattr(agent, 'name', '')}", unit="ep")

    def start(free: list[int]) -> None:
        nonlocal sim_time
        started, eps, seeds = [], [], []
        for s in free:
            nxt = next(pending, None)
            if nxt is None:
                continue
            i, ep = nxt
            t0 = time.perf_counter()
            o, info = envs[s].reset(options={"episode": ep})
            sim_time += time.perf_counter() - t0
            obs[s] = o
            keep = ep.episode_id in record
            frames = [frame_fn(envs[s], o)] if keep else None
            d0 = float(info.get("distance_to_goal", math.inf))
            blank = blank_view(o["goal_rgb"])
            path = [tuple(info["position"])]
            slots[s] = _Slot(i, ep, [], [], [], d0, path, blank, frames, info)
            started.append(s)
            eps.append(ep)
            seeds.append(episode_seed(seed, ep.episode_id))
        if started:
            agent.reset(started, eps, [obs[s] for s in started], envs, seeds)

    start(list(range(len(envs))))
    while slots:
        active = sorted(slots)
        actions = agent.act(active, [obs[s] for s in active], envs)
        finished = []
        t0 = time.perf_counter()
        for s, a in zip(active, actions):
            slot = slots[s]
            o, _, terminated, truncated, info = envs[s].step(int(a))
            obs[s] = o
            slot.actions.append(int(a))
            slot.collided.append(bool(info.get("collided", False)))
            slot.collision_kinds.append(info.get("collision_kind"))
            slot.min_distance = min(slot.min_distance, float(info["distance_to_goal"]))
            if tuple(info["position"]) != slot.path[-1]:
                slot.path.append(tuple(info["position"]))
            slot.last_info = info
            if slot.frames is not None:
                slot.frames.append(frame_fn(envs[s], o))
            if terminated or truncated:
                results[slot.index] = _finish(
                    envs[s], slot, bool(truncated) and not terminated, nrns_radius
                )
                finished.append(s)
        sim_time += time.perf_counter() - t0
        steps += len(active)
        for s in finished:
            del slots[s]
        if bar is not None and finished:
            bar.update(len(finished))
        start(finished)
    if bar is not None:
        bar.close()
    if timings is not None:
        timings["sim"] = timings.get("sim", 0.0) + sim_time
        timings["steps"] = timings.get("steps", 0) + steps
    return results  # type: ignore[return-value]


def _finish(env, slot: _Slot, truncated: bool, nrns_radius: float) -> EpisodeResult:
    """The episode's result: the env's measures from its last info, plus what only we track."""
    ep, info = slot.episode, slot.last_info
    called_stop = bool(slot.actions) and slot.actions[-1] == STOP and not truncated
    final_euclid = math.dist(tuple(info["position"]), tuple(ep.goal_position))
    succeeded = float(info["success"])
    return EpisodeResult(
        episode_id=ep.episode_id,
        scene_id=ep.scene_id,
        path_type=ep.path_type,
        difficulty=ep.difficulty,
        geodesic_distance=float(ep.geodesic_distance),
        success=succeeded,
        spl=float(info["spl"]),
        soft_spl=float(info["soft_spl"]),
        nrns_success=nrns_success(final_euclid, nrns_radius),
        distance_to_goal=float(info["distance_to_goal"]),
        final_euclidean=final_euclid,
        collisions=int(sum(slot.collided)),
        wall_collisions=sum(k == "wall" for k in slot.collision_kinds),
        furniture_collisions=sum(k == "furniture" for k in slot.collision_kinds),
        min_distance_to_goal=slot.min_distance,
        blank_goal=slot.blank_goal,
        episode_length=len(slot.actions),
        path_length=float(info["path_length"]),
        called_stop=called_stop,
        truncated=truncated,
        failure=classify_failure(
            bool(succeeded),
            called_stop,
            slot.actions,
            slot.collided,
            distance_to_goal=float(info["distance_to_goal"]),
            min_distance_to_goal=slot.min_distance,
            success_distance=float(env.success_distance),
        ),
        actions=slot.actions,
        path=[tuple(map(float, p)) for p in slot.path],
        frames=slot.frames,
        episode=ep,
    )
