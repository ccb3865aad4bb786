"""Goal-fused encoder: observation and goal stacked as 6 channels into one small strided CNN.

FGPrompt-style early fusion: the network sees the observation and the goal image together from its
first layer on, so it can compare them pixel by pixel (where in the view the goal is, whether it is
in view at all) instead of leaving that to the policy on two separate embeddings.

`FusedCNNEncoder(images, goals)` maps uint8 observations [B,H,W,3] and the goal images of their
episodes [B,H,W,3] to float32 features [B,dim]. Both are resized (bilinear, antialiased) to
`image_size` and normalised to [-1, 1]; then `layers` (each [out_channels, kernel, stride], padded
so that each shrinks the side by exactly its stride) with ReLU, flatten, Linear to `dim`, LayerNorm.

The policy keeps the paper's token layout: its goal token is the fused encoding of (goal, goal),
the observation tokens are the fused encodings of (observation, episode goal). Because a frame's
features depend on its episode's goal, `ignav.features` caches each frame with that frame's episode
goal, under a key that says so (`...fused-episode-goal...`).

Weights are seeded random (`pretrained: false`) or GridHouse-pretrained (`pretrained: true`,
`weights: <dir>` written by `python -m ignav.pretrain +experiment=pretrain_fused_cnn`: the CNN and
a head trained on (observation, goal) pairs to predict the goal's relative pose, distance, STOP and
visibility). Frozen, they are rebuilt exactly from the config (seed, or the local weights directory)
and left out of checkpoints like FrozenEncoder's; with `trainable=true` they train with the policy
(from either start) and checkpoints hold them.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import torch
from torch import nn

from ignav.errors import IgnavError
from ignav.models.augment import ImageAugment
from ignav.models.encoder import (
    _check_manifest,
    _drop_model_weights,
    _file_hash,
    _fill_model_weights,
    _short_hash,
    check_dtype,
    resize,
    resolve_weights,
)

log = logging.getLogger(__name__)
FAMILY = "ignav_fused_cnn"  # config.json's `family` in a weights directory of this encoder
WEIGHTS_FILE = "model.safetensors"


def _conv(c_in: int, c_out: int, kernel: int, stride: int) -> nn.Conv2d:
    # Output side = input side / stride exactly (for sides divisible by the stride).
    pad = (kernel - stride + 1) // 2 if kernel >= stride else 0
    return nn.Conv2d(c_in, c_out, kernel, stride=stride, padding=pad)


class FusedCNNEncoder(nn.Module):
    """6-channel (observation ⊕ goal) strided CNN -> float32 features [B, dim].

    Args:
        name: encoder name (first part of the feature key).
        layers: conv layers as [out_channels, kernel, stride].
        dim: feature width (the Linear after the flattened last feature map).
        image_size: input side after resizing (64 or 128 typical; divisible by the total stride).
        pretrained: load `weights` (a directory written by `save_pretrained`) instead of seeding.
        weights: that directory (`ignav:<path>` for one shipped under ignav/assets/).
        seed: seed of the random weights.
        dtype: fp32 (or auto, which is fp32).
        trainable: train with the policy (end to end).
        augment: `ImageAugment` options (used by end-to-end training).
    """

    goal_fused = True

    def __init__(
        self,
        name: str = "fused_cnn",
        layers: list | None = None,
        dim: int = 256,
        image_size: int = 64,
        pretrained: bool = False,
        weights: str | None = None,
        seed: int = 0,
        dtype: str = "fp32",
        trainable: bool = False,
        augment: dict | None = None,
    ):
        super().__init__()
        self.trainable = bool(trainable)
        if check_dtype(dtype, True) != "fp32":  # fp32 only, frozen or not
            raise IgnavError(f"encoder {name}: encoder.dtype={dtype}; use fp32")
        self.name, self.image_size, self.dtype_name = name, int(image_size), "fp32"
        self.layers = [
            [int(v) for v in layer] for layer in (layers or [[32, 4, 4], [64, 3, 2], [64, 3, 2]])
        ]
        self.out_dim = int(dim)
        self.augment = ImageAugment.from_config(augment)
        stride = 1
        for layer in self.layers:
            if len(layer) != 3 or min(layer) < 1:
                raise IgnavError(
                    f"encoder.layers entry {layer}: give [out_channels, kernel, stride], all >= 1"
                )
            stride *= layer[2]
        if self.image_size % stride:
            raise IgnavError(
                f"encoder.image_size={image_size} is not divisible by the CNN's total stride "
                f"{stride}; pick an image size that is"
            )
        side = self.image_size // stride
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(seed))
            convs, c_in = [], 6
            for c_out, kernel, s in self.layers:
                convs += [_conv(c_in, c_out, kernel, s), nn.ReLU(inplace=True)]
                c_in = c_out
            self.model = nn.Sequential(
                *convs,
                nn.Flatten(),
                nn.Linear(c_in * side * side, self.out_dim),
                nn.LayerNorm(self.out_dim),
            )
        self.seed = int(seed)
        self.weights_id = f"rand-s{self.seed}"
        if pretrained:
            self.weights_id = self._load(weights)
        # Channels-last convolutions are about twice as fast on CPU (forward and backward); the
        # uint8 [B,H,W,3] inputs already are channels-last once permuted.
        self.model.to(memory_format=torch.channels_last)
        self.model.requires_grad_(self.trainable)
        self.model.train(self.trainable)
        if not self.trainable and not pretrained:
            log.warning(
                "encoder %s: frozen seeded random weights (seed %d); train it end to end with "
                "encoder.trainable=true datamodule.source=images",
                name,
                self.seed,
            )
        if not self.trainable:
            self.register_state_dict_post_hook(_drop_model_weights)
            self.register_load_state_dict_pre_hook(_fill_model_weights)

    def _load(self, weights: str | None) -> str:
        """Load GridHouse-pretrained weights from a local directory; returns their identity."""
        fix = (
            "point encoder.weights at a directory written by `python -m ignav.pretrain "
            "+experiment=pretrain_fused_cnn`, or set encoder.pretrained=false (seeded random)"
        )
        if not weights:
            raise IgnavError(
                f"encoder {self.name}: pretrained=true but encoder.weights is empty; {fix}"
            )
        source = Path(resolve_weights(str(weights))).expanduser()
        config, file = source / "config.json", source / WEIGHTS_FILE
        if not (config.is_file() and file.is_file()):
            raise IgnavError(
                f"encoder {self.name}: no goal-fused CNN weights at {source} (need config.json and "
                f"{WEIGHTS_FILE}); {fix}"
            )
        try:
            saved = json.loads(config.read_text())
        except (OSError, ValueError) as err:
            raise IgnavError(f"encoder {self.name}: unreadable {config} ({err})") from None
        if saved.get("family") != FAMILY:
            raise IgnavError(
                f"encoder {self.name}: {source} holds weights of another architecture "
                f"({saved.get('model_type') or saved.get('family') or 'unknown'}), not a goal-fused "
                f"CNN's; {fix}"
            )
        _check_manifest(source, self.name, self.image_size)
        arch = {k: saved.get(k) for k in ("layers", "dim", "image_size")}
        if arch != self.arch:
            raise IgnavError(
                f"encoder {self.name}: weights at {source} are for layers={arch['layers']} "
                f"dim={arch['dim']} image_size={arch['image_size']}, but the config asks for "
                f"layers={self.layers} dim={self.out_dim} image_size={self.image_size}; set "
                "encoder.layers / encoder.dim / encoder.image_size to the weights' values"
            )
        from safetensors.torch import load_file

        self.model.load_state_dict(load_file(str(file)))
        return f"pt-{_file_hash(source)}"

    def save_pretrained(self, directory: str | Path) -> None:
        """Write the CNN's weights and shape (config.json) where `encoder.weights=<dir>` loads them."""
        from safetensors.torch import save_file

        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        state = {k: v.detach().contiguous() for k, v in self.model.state_dict().items()}
        save_file(state, str(out / WEIGHTS_FILE))
        (out / "config.json").write_text(
            json.dumps({"family": FAMILY, **self.arch}, indent=2) + "\n"
        )

    @property
    def dim(self) -> int:
        """Feature width."""
        return self.out_dim

    @property
    def arch(self) -> dict:
        """What determines the network's shape."""
        return {"layers": self.layers, "dim": self.out_dim, "image_size": self.image_size}

    @property
    def key(self) -> str:
        """Cache key; `fused-episode-goal`: each frame is encoded with its episode's goal image."""
        return f"{self.name}.{self.weights_id}.fused-episode-goal.fp32.{_short_hash(self.arch)}"

    @property
    def fingerprint(self) -> dict:
        """Everything that determines the features (stored beside cached features)."""
        return {
            "encoder": self.name,
            "key": self.key,
            "weights": self.weights_id,
            "goal_fused": True,
            "pairs": "each frame with its episode's goal; goals with themselves",
            **self.arch,
        }

    def train(self, mode: bool = True) -> FusedCNNEncoder:
        """A frozen encoder stays in eval mode whatever the parent module asks."""
        return super().train(mode and self.trainable)

    def preprocess(self, images: torch.Tensor) -> torch.Tensor:
        """uint8 [B,H,W,3] -> float [B,S,S,3] in [-1, 1]."""
        x = torch.as_tensor(images)
        if x.dtype != torch.uint8 or x.ndim != 4 or x.shape[-1] != 3:
            raise ValueError(f"expected uint8 [B,H,W,3], got {x.dtype} {tuple(x.shape)}")
        device = next(self.model.parameters()).device
        x = x.to(device).float()
        if tuple(x.shape[1:3]) != (self.image_size, self.image_size):
            x = resize(x.permute(0, 3, 1, 2), self.image_size).permute(0, 2, 3, 1)
        return x / 127.5 - 1.0

    @torch.no_grad()
    def forward(self, images: torch.Tensor, goals: torch.Tensor) -> torch.Tensor:
        """Encode (observation, goal) pairs of uint8 images [B,H,W,3] into features [B, dim]."""
        return self.features(images, goals)

    def features(self, images: torch.Tensor, goals: torch.Tensor | None = None) -> torch.Tensor:
        """`forward` with gradients where the weights require them."""
        if goals is None:
            raise ValueError(f"encoder {self.name} is goal-fused: pass each image's goal image")
        if tuple(goals.shape) != tuple(images.shape):
            raise ValueError(
                f"goals {tuple(goals.shape)} must match images {tuple(images.shape)} one to one"
            )
        return self.fuse(self.preprocess(images), self.preprocess(goals))

    def fuse(self, images: torch.Tensor, goals: torch.Tensor) -> torch.Tensor:
        """Features [B, dim] of pairs already preprocessed (float [B,S,S,3] each, `preprocess`):
        for callers that preprocess a goal image once for the many frames paired with it."""
        x = torch.cat([images, goals], dim=-1)  # [B,S,S,6]
        return self.model(x.permute(0, 3, 1, 2)).float()  # a channels-last [B,6,S,S] view
