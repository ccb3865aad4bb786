"""An imperfect goal locator at rollout: the errors a camera-based goal detector would make, laid on
the privileged goal inputs of `ignav.sim.step_inputs` (numpy; one RNG per episode, from its seed).

The in-view inputs say what a perfect locator would: whether the goal is in view and, for some,
where. `LocatorErrors` degrades them; each kind of error has its own setting, off by default:

- `bearing_noise_deg` + `bearing_noise_kind`: a Gaussian error on the goal's bearing, drawn afresh
  every step (`step`) or once per episode (`episode`, a constant bias); any goal input with a
  bearing (`BEARING_PAIRS`), `goal_pose` included.
- `bearing_bins`: N > 0 reports a visible goal's bearing as the centre of the one of N equal bins
  across the field of view that it falls in (a coarse detector: 3 bins say left, ahead or right).
- `miss`: the probability, at each step with the goal in view, that the locator says it is not
  (the input's block reads as out of view: zeros and a bit of 0).
- `false_alarm`: the probability, at each step with the goal out of view, that the locator says it
  is in view, at a bearing drawn uniformly across the field of view.

The last three model a detector, so they need an in-view input and no `goal_pose` beside it
(`bearing_bins`: one with a bearing; `false_alarm`: not `goal_pose_in_view`, whose false detection
would need a distance and a goal heading that nothing here models). Each refusal is one line.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ignav.errors import IgnavError
from ignav.sim.step_inputs import (
    BEARING_PAIRS,
    IN_VIEW_INPUTS,
    bearing_noise_radians,
    check_step_inputs,
    turn_goal_bearing,
)

NOISE_KINDS = ("step", "episode")


def bin_bearing(angle: float, bins: int, hfov: float) -> float:
    """The centre of the one of `bins` equal bins across the field of view `hfov` (radians) that
    `angle` (radians, 0 straight ahead) falls in; angles outside the view go to the outer bins."""
    width = hfov / bins
    index = min(max(math.floor((angle + hfov / 2) / width), 0), bins - 1)
    return -hfov / 2 + (index + 0.5) * width


class LocatorErrors:
    """The goal inputs of `names` for one env at a time, with the configured locator errors.

    Args:
        names: the policy's `model.inputs`.
        bearing_noise_deg, bearing_noise_kind, bearing_bins, miss, false_alarm: see the module
            docstring (`eval.<same name>`; miss and false_alarm are `eval.in_view_miss` and
            `eval.in_view_false_alarm`).
        who: the agent's name, for error messages.
    """

    def __init__(
        self,
        names: Sequence[str],
        bearing_noise_deg: float = 0.0,
        bearing_noise_kind: str = "step",
        bearing_bins: int = 0,
        miss: float = 0.0,
        false_alarm: float = 0.0,
        who: str = "learned",
    ):
        self.names = check_step_inputs(names)
        self.shown = f"[{', '.join(self.names)}]"  # as a user writes model.inputs
        self.noise = bearing_noise_radians(
            bearing_noise_deg,
            self.names,
            f"{who}: eval.bearing_noise_deg",
            "leave eval.bearing_noise_deg=0 or evaluate a checkpoint trained with one "
            "(+experiment=privileged_in_view)",
        )
        if bearing_noise_kind not in NOISE_KINDS:
            raise IgnavError(
                f"eval.bearing_noise_kind={bearing_noise_kind!r}: choose step or episode"
            )
        self.per_step = bearing_noise_kind == "step"
        self.bins, self.miss, self.false_alarm = int(bearing_bins), float(miss), float(false_alarm)
        self.detector = bool(self.bins or self.miss or self.false_alarm)
        if self.detector:
            self._check_detector(who)
        self.noise_rngs: dict[int, np.random.Generator] = {}
        self.noise_bias: dict[int, float] = {}
        self.detector_rngs: dict[int, np.random.Generator] = {}

    def _check_detector(self, who: str) -> None:
        seen = [n for n in self.names if n in IN_VIEW_INPUTS]
        keys = [
            key
            for key, value in (
                ("eval.bearing_bins", self.bins),
                ("eval.in_view_miss", self.miss),
                ("eval.in_view_false_alarm", self.false_alarm),
            )
            if value
        ]
        leave = " ".join(f"{key}=0" for key in keys)
        fix = f"leave {leave} or evaluate a checkpoint trained with model.inputs="
        if not seen or "goal_pose" in self.names:
            raise IgnavError(
                f"{who}: {', '.join(keys)} model a goal detector's errors on an in-view input "
                f"({', '.join(IN_VIEW_INPUTS)}) without goal_pose, but this checkpoint has "
                f"model.inputs={self.shown}; {fix}[goal_bearing_in_view]"
            )
        if self.bins and not set(seen) & set(BEARING_PAIRS):
            raise IgnavError(
                f"{who}: eval.bearing_bins={self.bins} bins a visible goal's bearing, but "
                f"model.inputs={self.shown} carries none; {fix}[goal_bearing_in_view]"
            )
        if self.false_alarm and "goal_pose_in_view" in self.names:
            raise IgnavError(
                f"{who}: eval.in_view_false_alarm={self.false_alarm} needs a goal input whose "
                "false detection is a bearing alone (goal_bearing_in_view, goal_in_view), not "
                f"goal_pose_in_view; {fix}[goal_bearing_in_view]"
            )

    @property
    def active(self) -> bool:
        """Whether any error is configured (otherwise `row` is `env_step_inputs`)."""
        return bool(self.noise or self.detector)

    def start(self, slot: int, seed: int) -> None:
        """Begin the episode in `slot`: its RNGs, from its seed (apart from the action sampling's;
        each kind of error its own, so adding one leaves the others' draws unchanged)."""
        if self.noise and self.per_step:
            self.noise_rngs[slot] = np.random.default_rng([int(seed), 0x6E6F6973])
        elif self.noise:
            bias = np.random.default_rng([int(seed), 0x62696173])
            self.noise_bias[slot] = bias.normal(0.0, self.noise)
        if self.miss or self.false_alarm:
            self.detector_rngs[slot] = np.random.default_rng([int(seed), 0x64657463])

    def row(self, slot: int, env) -> np.ndarray:
        """float32 [E]: the inputs of `names` for `env`'s current state, as the locator says (read
        through the env protocol's sensors: `step_inputs`, `goal_visible`, `goal_bearing`)."""
        if not self.detector:
            values = env.sensor("step_inputs", names=self.names)
            return self._turn(values, slot, 0.0) if self.noise else values
        seen = env.sensor("goal_visible")
        said, turn = seen, 0.0
        hfov = math.radians(env.hfov_deg)
        truth = env.sensor("goal_bearing")
        if self.miss or self.false_alarm:
            rng = self.detector_rngs[slot]
            draw = rng.random()  # one draw every step, so the stream stays aligned with the steps
            if seen and draw < self.miss:
                said = False
            elif not seen and draw < self.false_alarm:
                said, turn = True, rng.uniform(-hfov / 2, hfov / 2) - truth
        if seen and said and self.bins:
            turn = bin_bearing(truth, self.bins, hfov) - truth
        return self._turn(env.sensor("step_inputs", names=self.names, seen=said), slot, turn)

    def _turn(self, values: np.ndarray, slot: int, turn: float) -> np.ndarray:
        if self.noise:
            per_step = self.per_step
            turn += (
                self.noise_rngs[slot].normal(0.0, self.noise) if per_step else self.noise_bias[slot]
            )
        return turn_goal_bearing(values, self.names, turn) if turn or self.noise else values
