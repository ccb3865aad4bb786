"""`ColumnNet`: per image column, the wall's log depth and a descriptor (pure torch).

A small CNN that keeps every image column (stride 1 along the width) and folds the height away:
the image is resized to `rows` rows, strided 3x3 convolutions halve them (the width stays), the
remaining rows are stacked into channels, then 1-D convolutions along the columns mix neighbours.
Out come, at full column resolution W, log perpendicular depth [B, W], the log scale of its error
[B, W] (a Laplace fit: large where the image says little, e.g. a plain wall too near for its top
edge to show) and an L2-normalised descriptor [B, W, D]. The
learned localiser (`ignav.localize.learned`) builds the geometric localiser's per-column analysis
from them. Without gradients on the CPU the forward pass takes a faster route to the same function
(`ColumnNet._infer`: the image's scaling folded into the first layer, every layer on channels-last
tensors with its ReLU fused in oneDNN); its outputs match the training pass up to float rounding.
"""

from __future__ import annotations

import functools
import weakref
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
        if _fast(self, images):
            return self._infer(images)
        x = self.pool(images)
        for layer in self.convs:
            x = F.relu(layer(x), inplace=True)
        b, c, h, w = x.shape
        x = F.relu(self.fold(x.reshape(b, c * h, w)), inplace=True)
        for layer in self.columns:
            x = x + F.relu(layer(x), inplace=True)
        return _heads(self.out(x))

    def _infer(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """`forward` without gradients on the CPU (oneDNN): the same function in exact arithmetic,
        in about two thirds of the time; float rounding apart (about 1e-6 on the outputs) the
        same numbers. Every layer keeps channels-last strides and fuses its ReLU, so no layer's
        output is copied or passed over again, and its weights are prepared once (`_packed`):
        - the image's scaling folds into the first convolution: its input is the sum of each run
          of k = H / rows rows minus 127.5 k (integers, exact in float32; zero where the scaled
          image is zero, so the zero padding stays the same) and its weights are divided by 255 k;
        - the fold reads the last convolution's rows as one (rows, 1) convolution, and the column
          layers run as (1, kernel) convolutions on the same tensor (their weights, viewed)."""
        b, h, w, c = images.shape
        k = h // self.config.rows
        u = images.reshape(b, self.config.rows, k, w, c)
        x = u[:, :, 0].to(torch.float32, copy=True)  # never the input itself
        for q in range(1, k):
            x.add_(u[:, :, q])
        x = x.sub_(127.5 * k).permute(0, 3, 1, 2)
        layers = _packed(self, b, k, w)
        n = len(self.convs)
        for layer in layers[: n + 1]:  # the row-halving convolutions, then the fold
            x = _conv(x, *layer)
        for layer in layers[n + 1 : -1]:
            x = x + _conv(x, *layer)
        return _heads(_conv(x, *layers[-1], relu=False)[:, :, 0])


# Per network: (its parameters' stamp, {input shape: `_packed` layers}); see `_packed`.
_PACKS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _packed(net: ColumnNet, b: int, k: int, w: int) -> list:
    """`ColumnNet._infer`'s layers (weight, bias, stride, padding) for b images of k * rows rows
    and w columns: the first layer's weights divided by 255 k, the fold's viewed as an (rows, 1)
    kernel, the 1-D layers' as (1, kernel) ones, each reordered once to oneDNN's own layout for
    that input. Cached per network and shape; a change to any parameter (training, loading)
    rebuilds them."""
    stamp = tuple((p.data_ptr(), p._version) for p in net.parameters())
    cached = _PACKS.get(net)
    if cached is None or cached[0] != stamp:
        cached = _PACKS[net] = (stamp, {})
    if (b, k, w) not in cached[1]:
        specs, c_in, rows = [], 3, net.config.rows
        for i, layer in enumerate(net.convs):
            weight = layer.weight * (1.0 / (255.0 * k)) if i == 0 else layer.weight
            specs.append((weight, layer.bias, layer.stride, layer.padding, (b, c_in, rows, w)))
            c_in, rows = layer.out_channels, (rows + 1) // 2
        fold = net.fold.weight.view(-1, c_in, rows, 1)
        specs.append((fold, net.fold.bias, (1, 1), (0, 0), (b, c_in, rows, w)))
        size = (b, net.config.hidden, 1, w)
        for layer in net.columns:
            pad = (0, layer.padding[0])
            specs.append((layer.weight.unsqueeze(2), layer.bias, (1, 1), pad, size))
        specs.append((net.out.weight.unsqueeze(2), net.out.bias, (1, 1), (0, 0), size))
        reorder = torch._C._nn.mkldnn_reorder_conv2d_weight
        cached[1][(b, k, w)] = [
            (reorder(wt.contiguous().to_mkldnn(), [*pad], [*st], [1, 1], 1, [*sz]), bias, st, pad)
            for wt, bias, st, pad, sz in specs
        ]
    return cached[1][(b, k, w)]


def _heads(y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(log depth, clamped log error scale, unit descriptors [B, W, D]) of the last layer [B, C, W]."""
    log_scale = y[:, 1].clamp(*LOG_SCALE_RANGE)
    return y[:, 0], log_scale, F.normalize(y[:, 2:], dim=1).transpose(1, 2)


def _fast(net: ColumnNet, images: torch.Tensor) -> bool:
    """Whether `forward` takes `ColumnNet._infer`: no gradients, float32 weights on the CPU of a
    torch with oneDNN, outside autocast, an image height a whole multiple of `rows`."""
    weight = net.out.weight
    return (
        not torch.is_grad_enabled()
        and weight.device.type == "cpu"
        and weight.dtype == torch.float32
        and not torch.is_autocast_enabled("cpu")
        and _has_onednn()
        and images.shape[1] % net.config.rows == 0
    )


@functools.cache
def _has_onednn() -> bool:
    """Whether this torch has oneDNN and its fused convolution (a CPU build's)."""
    return (
        torch.backends.mkldnn.is_available()
        and hasattr(torch.ops.mkldnn, "_convolution_pointwise")
        and hasattr(torch._C._nn, "mkldnn_reorder_conv2d_weight")
    )


def _conv(x, weight, bias, stride=(1, 1), padding=(0, 0), relu=True) -> torch.Tensor:
    """oneDNN's 2-D convolution, its ReLU fused (`relu`)."""
    return torch.ops.mkldnn._convolution_pointwise(
        x, weight, bias, padding, stride, (1, 1), 1, "relu" if relu else "none", [], ""
    )
