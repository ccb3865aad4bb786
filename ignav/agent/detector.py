"""The camera-only stop (`eval.stop=detector`): the learned stop detector's word, per slot.

`CameraStop` holds a loaded `ignav.models.stop_detector.StopDetector` (eval mode, frozen), each
slot's preprocessed goal image, and how many consecutive steps the detector has said "inside the
STOP region" (probability >= `threshold`); it says STOP once that run reaches `n`. The policy's
`DetectorStop` rule (ignav.models.inference) takes that word as `at_goal`. `load_detector_rule`
reads the whole `eval.stop_detector` group: the detector, its threshold and n, and the scan's
settings (ignav.agent.scan).
"""

from __future__ import annotations

import numpy as np
import torch

from ignav.agent.scan import SCAN_KEYS, ScanSettings
from ignav.models.stop_detector import StopDetector, load_stop_detector


def load_detector_rule(settings: dict) -> tuple[StopDetector, float, int, ScanSettings]:
    """`eval.stop_detector`'s detector, threshold, consecutive-step count and scan settings;
    IgnavError (one line) for an unknown key, a bad value or a missing or unreadable detector."""
    settings = dict(settings or {})
    scan = ScanSettings.from_settings(settings)
    return (*load_stop_detector(settings, more=SCAN_KEYS), scan)


class CameraStop:
    """The detector's word per slot: "inside" for `n` consecutive steps at `threshold` or more.

    Args:
        detector: the stop detector (its `encoder.preprocess` turns uint8 views into its input).
        threshold: the probability from which a step counts as "inside".
        n: consecutive such steps before the word is STOP.
    """

    def __init__(self, detector: StopDetector, threshold: float, n: int):
        self.detector, self.threshold, self.n = detector, float(threshold), int(n)
        self.runs: dict[int, int] = {}  # slot -> consecutive steps it said "inside"
        self.goal_x: dict[int, torch.Tensor] = {}  # slot -> its preprocessed goal

    def to(self, device) -> CameraStop:
        self.detector = self.detector.to(device)
        return self

    def preprocess(self, images) -> torch.Tensor:
        """uint8 views (a list of [H, W, 3] arrays) as the detector's encoder takes them."""
        return self.detector.encoder.preprocess(torch.from_numpy(np.stack(images)))

    def reset(self, slots, goals_x: torch.Tensor) -> None:
        """New episodes in `slots`, with their goals preprocessed (`preprocess`)."""
        self.goal_x.update(zip(slots, goals_x))
        self.runs.update(dict.fromkeys(slots, 0))

    def probs(self, slots, images_x: torch.Tensor) -> torch.Tensor:
        """Its probability of "inside the STOP region" per slot [n] (CPU), for preprocessed views."""
        goals_x = torch.stack([self.goal_x[s] for s in slots])
        return self.detector.prob_preprocessed(images_x, goals_x).cpu()

    def says_stop(self, slots, probs: torch.Tensor) -> list[bool]:
        """Whether the detector has said "inside" for n consecutive steps, per slot (counts it)."""
        said = []
        for s, p in zip(slots, probs, strict=True):
            run = self.runs.get(s, 0) + 1 if p >= self.threshold else 0
            self.runs[s] = run
            said.append(run >= self.n)
        return said
