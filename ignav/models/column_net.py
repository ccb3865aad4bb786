"""`ColumnNet`: per image column, the wall's log depth and a descriptor (pure torch).

A small CNN that keeps every image column (stride 1 along the width) and folds the height away:
the image is resized to `rows` rows, strided 3x3 convolutions halve them (the width stays), the
remaining rows are stacked into channels, then 1-D convolutions along the columns mix neighbours.
Out come, at full column resolution W, log perpendicular depth [B, W], the log scale of its error
[B, W] (a Laplace fit: large where the image says little, e.g. a plain wall too near for its top
edge to show) and an L2-normalised descriptor [B, W, D]. The
learned localiser (`ignav.localize.learned`) builds the geometric localiser's per-column analysis
from them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn
from torch.nn import functional as F

LOG_SCALE_RANGE = (-5.0, 2.0)  # the predicted log error scale is clamped to this


@dataclass(frozen=True)
class ColumnNetConfig:
    """Architecture: `channels` of the row-halving convolutions (each one halves the rows),
    `hidden` width and `column_layers` 1-D convolutions (kernel `kernel`) along the columns, and
    the descriptor size `desc_dim`. `image_size` is the input height (and width)."""

    image_size: int = 128
    rows: int = 64  # the image is first resized to this many rows (averaging), columns kept
    channels: tuple[int, ...] = (16, 32, 32)
    hidden: int = 64
    column_layers: int = 2
    kernel: int = 5
    desc_dim: int = 16

    def to_dict(self) -> dict:
        d = asdict(self)
        d["channels"] = list(self.channels)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> ColumnNetConfig:
        d = dict(d)
        d["channels"] = tuple(int(c) for c in d["channels"])
        return cls(**d)


class ColumnNet(nn.Module):
    """uint8 [B, H, W, 3] -> (log depth [B, W], log error scale [B, W], unit descriptor [B, W, D])."""

    def __init__(self, config: ColumnNetConfig) -> None:
        super().__init__()
        self.config = config
        convs, c_in, rows = [], 3, config.rows
        for c in config.channels:
            convs.append(nn.Conv2d(c_in, c, 3, stride=(2, 1), padding=1))
            c_in, rows = c, (rows + 1) // 2
        self.convs = nn.ModuleList(convs)
        self.fold = nn.Conv1d(c_in * rows, config.hidden, 1)
        pad = config.kernel // 2
        self.columns = nn.ModuleList(
            nn.Conv1d(config.hidden, config.hidden, config.kernel, padding=pad)
            for _ in range(config.column_layers)
        )
        self.out = nn.Conv1d(config.hidden, 2 + config.desc_dim, 1)

    def pool(self, images: torch.Tensor) -> torch.Tensor:
        """The network's input: uint8 images [B, H, W, 3] scaled to [-0.5, 0.5] and averaged to
        `rows` rows, float32 [B, 3, rows, W] (channels-last strides, as the convolutions like)."""
        x = images.float().mul(1.0 / 255.0).sub_(0.5)  # [B, H, W, 3]; a copy, never the input
        b, h, w, c = x.shape
        rows = self.config.rows
        if h != rows and h % rows == 0:
            # Average each run of h // rows rows in place of adaptive_avg_pool2d: the same sums
            # (bitwise equal for 2 rows), without the pooling kernel's slow strided path.
            k = h // rows
            x = x.view(b, rows, k, w, c)
            pooled = torch.add(x[:, :, 0], x[:, :, 1])
            for q in range(2, k):
                pooled.add_(x[:, :, q])
            return pooled.div_(k).permute(0, 3, 1, 2)
        x = x.permute(0, 3, 1, 2)
        return F.adaptive_avg_pool2d(x, (rows, w)) if h != rows else x

    def forward(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        x = self.pool(images)
        conv = _conv_relu if _fused(x) else _conv_then_relu
        for layer in self.convs:
            x = conv(x, layer, True)
        b, c, h, w = x.shape
        x = conv(x.reshape(b, c * h, w), self.fold, True)
        for layer in self.columns:
            x = x + conv(x, layer, True)
        y = conv(x, self.out, False)
        log_scale = y[:, 1].clamp(*LOG_SCALE_RANGE)
        return y[:, 0], log_scale, F.normalize(y[:, 2:], dim=1).transpose(1, 2)


def _fused(x: torch.Tensor) -> bool:
    """Whether the forward pass may use oneDNN's fused convolution + ReLU: inference (no
    gradients) in float32 on a CPU build with oneDNN, outside autocast. It gives the same numbers
    as a convolution then a ReLU (`tests/localize/test_learned.py` checks it bitwise) in less
    time: no second pass over each layer's output."""
    return (
        not torch.is_grad_enabled()
        and x.device.type == "cpu"
        and x.dtype == torch.float32
        and not torch.is_autocast_enabled("cpu")
        and torch.backends.mkldnn.is_available()
    )


def _conv_relu(x: torch.Tensor, layer: nn.Module, relu: bool) -> torch.Tensor:
    return torch.ops.mkldnn._convolution_pointwise(
        x, layer.weight, layer.bias, layer.padding, layer.stride, layer.dilation, layer.groups,
        "relu" if relu else "none", [], "",
    )  # fmt: skip


def _conv_then_relu(x: torch.Tensor, layer: nn.Module, relu: bool) -> torch.Tensor:
    y = layer(x)
    return F.relu(y, inplace=True) if relu else y
