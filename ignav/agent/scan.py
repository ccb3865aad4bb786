"""The look-around of the camera-only stop (`eval.stop=detector` with `eval.stop_detector.scan_*`).

The stop detector can only say "stop here" when the camera faces the goal view, and a policy that
walks past the goal facing another way never shows it that view. A scan turns the agent a full
circle in place (twelve 30-degree turns, the same direction), the detector reading every heading:
where it fires, the agent STOPs; otherwise the agent is back at its pose and heading and takes the
move its policy had chosen. A scan starts where the policy's own STOP probability reaches
`policy_prob`, or the detector's probability reaches `detector_prob` without firing (or, privileged,
wherever a STOP would succeed: `oracle`, an upper bound for the trigger), at most once per
`cooldown` forward moves. Turns add no path length, so a scan costs steps, not SPL.

The scan's steps stay out of the policy's context: it ends where it began, so the policy resumes
exactly as if its chosen move had followed its last observation. The state here is per slot and
pure Python; `ignav.agent.Agent` feeds it the detector's word and the policy's move.
"""

from __future__ import annotations

import dataclasses

from ignav.errors import IgnavError
from ignav.sim.agent import NUM_HEADINGS
from ignav.task import MOVE_FORWARD, STOP, TURN_LEFT

SCAN_KEYS = ("scan_policy_prob", "scan_detector_prob", "scan_oracle", "scan_cooldown")


@dataclasses.dataclass(frozen=True)
class ScanSettings:
    """When a scan starts (`eval.stop_detector.scan_*`); both probabilities 0: never.

    Args:
        policy_prob: the policy's STOP probability (softmax over all actions) from which a scan
            starts, in [0, 1); 0: the policy never starts one.
        detector_prob: the detector's probability from which a scan starts, in [0, 1); 0: never.
        oracle: privileged, an upper bound: a scan also starts wherever a STOP would succeed (the
            simulator says so), a perfect "the goal is near" for the scan; the detector still
            decides where to STOP.
        cooldown: forward moves the agent must command after a scan before the next one, >= 0.
    """

    policy_prob: float = 0.0
    detector_prob: float = 0.0
    oracle: bool = False
    cooldown: int = 8

    def __post_init__(self):
        for name in ("policy_prob", "detector_prob"):
            p = getattr(self, name)
            if isinstance(p, bool) or not isinstance(p, int | float) or not 0 <= p < 1:
                raise IgnavError(
                    f"eval.stop_detector.scan_{name}={p!r}: give a probability in [0, 1) "
                    "(0: no scan from it; e.g. 0.2)"
                )
        if not isinstance(self.oracle, bool):
            raise IgnavError(f"eval.stop_detector.scan_oracle={self.oracle!r}: give true or false")
        c = self.cooldown
        if isinstance(c, bool) or not isinstance(c, int) or c < 0:
            raise IgnavError(
                f"eval.stop_detector.scan_cooldown={c!r}: give a number of forward moves >= 0 "
                "(e.g. 8)"
            )

    @property
    def active(self) -> bool:
        return self.policy_prob > 0 or self.detector_prob > 0 or self.oracle

    @classmethod
    def from_settings(cls, settings: dict) -> ScanSettings:
        """The scan keys of an `eval.stop_detector` dict (missing ones take the defaults)."""
        return cls(**{k[len("scan_") :]: settings[k] for k in SCAN_KEYS if k in settings})


class Scans:
    """Each slot's scan: idle, or turning with the policy's chosen move held back.

    Args:
        settings: when scans start.
        turns: turns in a full circle (the agent's twelve headings).
    """

    def __init__(self, settings: ScanSettings, turns: int = NUM_HEADINGS):
        self.settings, self.turns = settings, int(turns)
        self.left: dict[int, int] = {}  # slot -> turns still to command in its scan
        self.held: dict[int, int] = {}  # slot -> the policy's move, taken when the scan ends
        self.forwards: dict[int, int] = {}  # slot -> forward moves since its last scan ended
        self.count: dict[int, int] = {}  # slot -> scans started this episode

    def reset(self, slots) -> None:
        """New episodes in `slots`: idle, and free to scan at once."""
        for s in slots:
            self.left[s], self.count[s] = 0, 0
            self.forwards[s] = self.settings.cooldown
            self.held.pop(s, None)

    def scanning(self, slot: int) -> bool:
        return slot in self.held

    def before_move(
        self, slot: int, move: int, policy_p: float, detector_p: float, near: bool = False
    ) -> int:
        """The action for an idle slot whose policy chose `move` (not STOP): the move itself, or
        the first turn of a scan that holds the move back. `near`: whether a STOP would succeed
        here (read with `oracle` only)."""
        cfg = self.settings
        wants = (0 < cfg.policy_prob <= policy_p) or (0 < cfg.detector_prob <= detector_p)
        wants = wants or (cfg.oracle and near)
        if wants and self.forwards[slot] >= cfg.cooldown:
            self.held[slot], self.left[slot] = int(move), self.turns - 1
            self.count[slot] += 1
            return TURN_LEFT
        return self._take(slot, move)

    def during(self, slot: int, detected: bool) -> int:
        """The action for a scanning slot at its new heading: STOP where the detector fired, the
        next turn, or, back at the start, the held move."""
        if detected:
            del self.held[slot]
            self.left[slot] = 0
            return STOP
        if self.left[slot] > 0:
            self.left[slot] -= 1
            return TURN_LEFT
        self.forwards[slot] = 0
        return self._take(slot, self.held.pop(slot))

    def _take(self, slot: int, move: int) -> int:
        self.forwards[slot] += int(move == MOVE_FORWARD)
        return int(move)
