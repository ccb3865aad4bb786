"""Image augmentation for encoders trained end to end: random shift (pad + crop) and colour jitter.

`ImageAugment(shift, brightness, contrast, saturation)` maps uint8 images [N,H,W,3] to uint8 images
of the same shape. Every option is 0 (off) by default, and with all options off it returns its
input unchanged. Each image draws its own shift and jitter factors from the `torch.Generator` it is
given, so the same generator state gives the same images; `GCBCModule` seeds one per training step
from (`augment.seed`, global step), which makes a run's augmentations a function of its seed and
the same for a resumed run as for an uninterrupted one.

- `shift`: pad `shift` pixels on each side by replicating the border, then crop a random H x W
  window (DrQ's random shift: translations of up to +-shift pixels).
- `brightness` / `contrast` / `saturation`: factors drawn uniformly from [1 - x, 1 + x]; brightness
  scales the pixels, contrast blends with the image's mean grey, saturation with its own grey image
  (torchvision's definitions).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from ignav.errors import IgnavError

OPTIONS = ("shift", "brightness", "contrast", "saturation", "seed")
_GREY = (0.299, 0.587, 0.114)  # ITU-R 601 luma, as torchvision's rgb_to_grayscale


class ImageAugment:
    """Random shift and colour jitter of uint8 images; all off by default."""

    def __init__(
        self,
        shift: int = 0,
        brightness: float = 0.0,
        contrast: float = 0.0,
        saturation: float = 0.0,
        seed: int = 0,
    ):
        self.shift = int(shift)
        self.brightness, self.contrast = float(brightness), float(contrast)
        self.saturation, self.seed = float(saturation), int(seed)
        if self.shift < 0:
            raise IgnavError(f"encoder.augment.shift={shift}: must be >= 0 pixels")
        for name in ("brightness", "contrast", "saturation"):
            value = getattr(self, name)
            if not 0.0 <= value < 1.0:
                raise IgnavError(f"encoder.augment.{name}={value}: choose a value in [0, 1)")

    @classmethod
    def from_config(cls, cfg: dict | None) -> ImageAugment:
        """From the `encoder.augment` mapping (None or {}: everything off)."""
        cfg = dict(cfg or {})
        unknown = sorted(set(cfg) - set(OPTIONS))
        if unknown:
            raise IgnavError(f"unknown encoder.augment keys {unknown}; use {list(OPTIONS)}")
        return cls(**cfg)

    @property
    def enabled(self) -> bool:
        """Whether any option is on."""
        return bool(self.shift or self.brightness or self.contrast or self.saturation)

    def config(self) -> dict:
        """The options as a plain mapping (what `from_config` reads)."""
        return {name: getattr(self, name) for name in OPTIONS}

    def generator(self, step: int) -> torch.Generator:
        """A generator seeded from (seed, step): the draws of one training step."""
        return torch.Generator().manual_seed(self.seed * 1_000_003 + int(step))

    def __call__(self, images: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """Augment uint8 images [N,H,W,3] (on CPU or any device) with draws from `generator`."""
        if not self.enabled or images.shape[0] == 0:
            return images
        n, h, w, _ = images.shape
        x = images.permute(0, 3, 1, 2).float()  # [N,3,H,W]
        if self.shift:
            s = self.shift
            x = F.pad(x, (s, s, s, s), mode="replicate")
            dx, dy = (torch.randint(0, 2 * s + 1, (n,), generator=generator) for _ in range(2))
            rows = (dy[:, None] + torch.arange(h))[:, None, :, None].to(x.device)  # [N,1,H,1]
            cols = (dx[:, None] + torch.arange(w))[:, None, None, :].to(x.device)  # [N,1,1,W]
            x = x.gather(2, rows.expand(n, 3, h, x.shape[-1])).gather(3, cols.expand(n, 3, h, w))

        def factors(amount: float) -> torch.Tensor:
            u = torch.rand(n, generator=generator) * 2 - 1
            return (1 + amount * u).view(n, 1, 1, 1).to(x.device)

        if self.brightness:
            x = x * factors(self.brightness)
        if self.contrast:
            grey = _grey(x).mean(dim=(1, 2, 3), keepdim=True)
            x = grey + (x - grey) * factors(self.contrast)
        if self.saturation:
            grey = _grey(x)
            x = grey + (x - grey) * factors(self.saturation)
        return x.clamp(0, 255).round().to(torch.uint8).permute(0, 2, 3, 1).contiguous()


def _grey(x: torch.Tensor) -> torch.Tensor:
    """[N,1,H,W] luma of [N,3,H,W]."""
    weights = torch.tensor(_GREY, device=x.device).view(1, 3, 1, 1)
    return (x * weights).sum(dim=1, keepdim=True)
