"""A goal-in-view probe: a small MLP on a frozen encoder's features that says whether the goal is in
view, from the camera alone (pure torch).

Input: a frame's features [B, D] and its episode goal's features [B, D], the same vectors the policy
reads (for a goal-fused encoder, the encoding of (observation, goal) and of (goal, goal)); output:
the logit [B] of "the goal position is in view" (`ignav.sim.visibility.in_view`). The features are
standardised with the training frames' mean and std, kept as buffers. `python -m
ignav.analysis.in_view_probe` fits one on a store's cached features; `eval.in_view_probe=<dir>` makes a
rollout read the in-view bit of `model.inputs=[goal_in_view]` from it instead of the simulator, so
that policy runs on its camera only.

A probe gives the bit of one input of `PROBE_INPUTS`: `goal_in_view` (the default) or, fitted with
`--input goal_overlap`, whether the goal image's content is in view (`ignav.sim.visibility.
view_overlap`); its manifest's `input` says which (probes written before it existed give
`goal_in_view`). A probe directory holds `probe.pt` (the state dict) and `manifest.json` (the
encoder's feature key, the input, the widths, the held-out figures and the command that wrote it).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from torch import nn

from ignav.errors import IgnavError

PROBE_FILE, MANIFEST_FILE = "probe.pt", "manifest.json"
PROBE_INPUTS = ("goal_in_view", "goal_overlap")  # the one-bit step inputs a probe can give


class InViewProbe(nn.Module):
    """MLP [frame features ⊕ goal features] -> in-view logit.

    Args:
        dim: the encoder's feature width D.
        hidden: the hidden width.
    """

    def __init__(self, dim: int, hidden: int = 256):
        super().__init__()
        self.dim, self.hidden = int(dim), int(hidden)
        self.register_buffer("mean", torch.zeros(2 * self.dim))
        self.register_buffer("std", torch.ones(2 * self.dim))
        self.net = nn.Sequential(
            nn.Linear(2 * self.dim, self.hidden), nn.ReLU(), nn.Linear(self.hidden, 1)
        )

    def set_normalisation(self, x: torch.Tensor) -> None:
        """Standardise inputs [N, 2D] with their mean and std (from the training frames)."""
        self.mean.copy_(x.mean(0))
        self.std.copy_(x.std(0).clamp_min(1e-6))

    def forward(self, frames: torch.Tensor, goals: torch.Tensor) -> torch.Tensor:
        """Features [B, D] of the frames and of their goals -> logits [B]."""
        x = torch.cat([frames.float(), goals.float()], dim=1)
        return self.net((x - self.mean) / self.std).squeeze(1)

    @torch.no_grad()
    def in_view(
        self, frames: torch.Tensor, goals: torch.Tensor, threshold: float = 0.5
    ) -> torch.Tensor:
        """bool [B]: the probe says the goal is in view (its probability above `threshold`)."""
        return torch.sigmoid(self(frames, goals)) > threshold


def frame_bits(probe: InViewProbe, frames, goals, episode) -> np.ndarray:
    """bool [N]: the probe's bit for each stored frame, from the frames' cached features [N, D],
    the goals' [E, D] and each frame's episode [N] (numpy arrays, as a store's feature cache holds
    them); what `datamodule.in_view_probe` trains on."""
    x, g = torch.from_numpy(frames), torch.from_numpy(goals)
    ep = torch.from_numpy(episode)
    return torch.cat(
        [probe.in_view(x[i], g[ep[i]]) for i in torch.arange(len(x)).split(65536)]
    ).numpy()


def probe_input(manifest: dict) -> str:
    """The input whose bit a probe gives (`goal_in_view` for probes from before the key)."""
    return str(manifest.get("input", "goal_in_view"))


def probe_inputs_problem(names, given: str | None = None) -> str | None:
    """Why a policy with `model.inputs=names` cannot take its bit from a probe of input `given`
    (None: it can): the probe says one bit only, so the inputs must be `given`, with `collided` at
    most beside it (a bearing, a pose or another bit would come from the simulator). `given`
    None: whichever of `PROBE_INPUTS` the inputs hold (the check before a probe is read)."""
    names = list(names)
    given = given or next((n for n in PROBE_INPUTS if n in names), PROBE_INPUTS[0])
    if given in names and set(names) <= {given, "collided"}:
        return None
    return (
        f"a probe of {given} gives the bit of model.inputs=[{given}] (beside collided at most), "
        f"but model.inputs=[{', '.join(names)}]"
    )


def save_probe(probe: InViewProbe, out: Path, manifest: dict) -> None:
    """Write `probe.pt` and `manifest.json` (with the widths) into the directory `out`."""
    out.mkdir(parents=True, exist_ok=True)
    torch.save(probe.state_dict(), out / PROBE_FILE)
    full = {**manifest, "dim": probe.dim, "hidden": probe.hidden}
    (out / MANIFEST_FILE).write_text(json.dumps(full, indent=2) + "\n")


def load_probe(
    path: str | Path, encoder_key: str, setting: str = "eval.in_view_probe", inputs=None
) -> tuple[InViewProbe, dict]:
    """The probe in directory `path` and its manifest; IgnavError (one line naming `setting`, the
    config key that gave `path`, and the fix) when it is missing, unreadable, was fitted on
    another encoder's features than `encoder_key`, or (with `inputs`, the policy's model.inputs)
    gives a bit those inputs cannot take (`probe_inputs_problem`)."""
    path = Path(path).expanduser()
    fix = "fit one with `python -m ignav.analysis.in_view_probe <data dir> --out <dir>`"
    files = path / PROBE_FILE, path / MANIFEST_FILE
    if not all(f.is_file() for f in files):
        raise IgnavError(f"{setting}={path}: no {PROBE_FILE} + {MANIFEST_FILE} there; {fix}")
    try:
        manifest = json.loads(files[1].read_text())
        probe = InViewProbe(int(manifest["dim"]), int(manifest["hidden"]))
        probe.load_state_dict(torch.load(files[0], map_location="cpu", weights_only=True))
    except (OSError, ValueError, KeyError, RuntimeError) as err:
        raise IgnavError(f"{setting}={path}: unreadable probe ({err}); {fix}") from None
    if manifest.get("encoder_key") != encoder_key:
        raise IgnavError(
            f"{setting}={path} was fitted on features {manifest.get('encoder_key')!r}, "
            f"but this checkpoint's encoder gives {encoder_key!r}; {fix} on that encoder's features"
        )
    if inputs is not None and (problem := probe_inputs_problem(inputs, probe_input(manifest))):
        raise IgnavError(
            f"{setting}={path}: {problem}; fit a probe with --input matching the policy's bit, "
            f"or leave {setting}=null"
        )
    return probe.eval(), manifest
