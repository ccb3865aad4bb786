"""A learned stop detector: does this view show the place the goal image was taken? (pure torch)

A goal-fused CNN (ignav.models.fused_cnn, the same architecture as the policy's encoder) and a
small MLP head map an (observation, goal image) pair of uint8 images to the logit of "inside the
STOP region" (`ignav.sim.experts.StopRegion`: within 0.75 m, facing within 30 degrees of the goal
heading), the region where the camera sees what the goal image shows. It reads the camera only.
`python -m ignav.stop_detector` trains one on view pairs rendered around goal poses in train-split
scenes (ignav.data.stop_pairs); `eval.stop=detector eval.stop_detector.path=<dir>` makes a rollout
STOP where it says so (ignav.models.inference.DetectorStop), whatever the policy's STOP logit says.

A detector directory holds `detector.pt` (the CNN's and the head's state dicts) and
`manifest.json` (the CNN's shape, the head's width, the region, the held-out figures and the
command that wrote it).
"""

from __future__ import annotations

import json
from pathlib import Path

import torch
from torch import nn

from ignav.errors import IgnavError
from ignav.io import atomic_file
from ignav.models.fused_cnn import FusedCNNEncoder

DETECTOR_FILE, MANIFEST_FILE = "detector.pt", "manifest.json"
TRAIN_FIX = "train one with `python -m ignav.stop_detector`"


class StopDetector(nn.Module):
    """(observation, goal) uint8 images [B,H,W,3] each -> logit [B] of "inside the STOP region".

    Args:
        encoder: a goal-fused CNN (its weights train with the head unless frozen by the caller).
        hidden: the head's hidden width.
    """

    def __init__(self, encoder: FusedCNNEncoder, hidden: int = 256):
        super().__init__()
        if not getattr(encoder, "goal_fused", False):
            raise IgnavError(
                f"the stop detector needs a goal-fused encoder (encoder=fused_cnn or "
                f"fused_cnn_gridhouse), got {getattr(encoder, 'name', type(encoder).__name__)}"
            )
        self.encoder, self.hidden = encoder, int(hidden)
        self.head = nn.Sequential(
            nn.LayerNorm(encoder.dim), nn.Linear(encoder.dim, self.hidden), nn.GELU(),
            nn.Linear(self.hidden, 1),
        )  # fmt: skip

    def forward(self, obs: torch.Tensor, goals: torch.Tensor) -> torch.Tensor:
        """Logits [B] (gradients reach the CNN where its weights require them)."""
        return self.head(self.encoder.features(obs, goals)).squeeze(-1)

    @torch.no_grad()
    def prob(self, obs: torch.Tensor, goals: torch.Tensor, batch: int = 256) -> torch.Tensor:
        """Probabilities [B] of "inside the STOP region", in batches of `batch` pairs."""
        was = self.training
        self.eval()
        out = [
            torch.sigmoid(self(obs[i : i + batch], goals[i : i + batch]))
            for i in range(0, len(obs), batch)
        ]
        self.train(was)
        return torch.cat(out) if out else torch.zeros(0)

    @torch.no_grad()
    def prob_preprocessed(self, obs_x: torch.Tensor, goals_x: torch.Tensor) -> torch.Tensor:
        """`prob` of views already preprocessed by `self.encoder.preprocess` (float [B,S,S,3])."""
        was = self.training
        self.eval()
        out = torch.sigmoid(self.head(self.encoder.fuse(obs_x, goals_x)).squeeze(-1))
        self.train(was)
        return out

    @property
    def arch(self) -> dict:
        """What determines the network's shape (the manifest keeps it)."""
        return {**self.encoder.arch, "hidden": self.hidden}


def build_detector(arch: dict) -> StopDetector:
    """A detector of the shape `arch` (StopDetector.arch), weights seeded random."""
    encoder = FusedCNNEncoder(
        name="stop_detector_cnn",
        layers=arch["layers"],
        dim=int(arch["dim"]),
        image_size=int(arch["image_size"]),
        trainable=True,
    )
    return StopDetector(encoder, int(arch["hidden"]))


def save_detector(detector: StopDetector, out: Path, manifest: dict) -> None:
    """Write `detector.pt` and `manifest.json` (with the shape) into the directory `out`."""
    out.mkdir(parents=True, exist_ok=True)
    state = {"encoder": detector.encoder.model.state_dict(), "head": detector.head.state_dict()}
    # The manifest last: a directory with a manifest holds the detector it describes.
    (out / MANIFEST_FILE).unlink(missing_ok=True)
    with atomic_file(out / DETECTOR_FILE) as tmp:
        torch.save(state, tmp)
    with atomic_file(out / MANIFEST_FILE) as tmp:
        tmp.write_text(json.dumps({**manifest, "arch": detector.arch}, indent=2) + "\n")


def load_stop_detector(settings: dict, more=()) -> tuple[StopDetector, float, int]:
    """The detector of `eval.stop_detector` settings (path, threshold, n; `more`: the other keys
    the caller reads) with its threshold and consecutive-step count; IgnavError (one line) for an
    unknown key, a bad value or a missing or unreadable detector."""
    settings = dict(settings or {})
    known = ["path", "threshold", "n", *more]
    unknown = sorted(set(settings) - set(known))
    if unknown:
        raise IgnavError(f"unknown eval.stop_detector setting(s) {unknown}; known: {known}")
    n = settings.get("n", 1)
    if not (isinstance(n, int) and not isinstance(n, bool) and n >= 1):
        raise IgnavError(
            f"eval.stop_detector.n={n!r}: give an integer >= 1 (consecutive steps, e.g. 1)"
        )
    threshold = settings.get("threshold", 0.5)
    if not (isinstance(threshold, int | float) and not isinstance(threshold, bool)
            and 0 < threshold < 1):  # fmt: skip
        raise IgnavError(
            f"eval.stop_detector.threshold={threshold!r}: give a probability strictly between "
            "0 and 1 (e.g. 0.5)"
        )
    detector, _ = load_detector(settings.get("path"))
    return detector, float(threshold), n


def load_detector(path, setting: str = "eval.stop_detector.path") -> tuple[StopDetector, dict]:
    """The detector in directory `path` (eval mode, frozen) and its manifest; IgnavError (one line
    naming `setting` and the fix) when it is missing or unreadable."""
    if not path:
        raise IgnavError(f"eval.stop=detector needs {setting}=<dir>; {TRAIN_FIX}")
    path = Path(str(path)).expanduser()
    files = path / DETECTOR_FILE, path / MANIFEST_FILE
    if not all(f.is_file() for f in files):
        raise IgnavError(
            f"{setting}={path}: no {DETECTOR_FILE} + {MANIFEST_FILE} there; {TRAIN_FIX}"
        )
    try:
        manifest = json.loads(files[1].read_text())
        detector = build_detector(manifest["arch"])
        state = torch.load(files[0], map_location="cpu", weights_only=True)
        detector.encoder.model.load_state_dict(state["encoder"])
        detector.head.load_state_dict(state["head"])
    except (OSError, ValueError, KeyError, TypeError, RuntimeError) as err:
        raise IgnavError(
            f"{setting}={path}: unreadable stop detector ({err}); {TRAIN_FIX}"
        ) from None
    detector.requires_grad_(False)
    return detector.eval(), manifest
