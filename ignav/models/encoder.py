"""Frozen DINOv2-with-registers image encoder (HF transformers) and its feature recipe.

Recipe (config `recipe`): `blocks` = how many of the last blocks contribute their CLS token, `cls`
= whether CLS tokens are used at all, `pool` = how the last block's patch tokens are pooled: `mean`
(one vector), `grid2`/`grid3` (average-pooled to a 2x2/3x3 spatial grid, flattened row-major) or
`none`. Every selected token goes through the model's final LayerNorm, as DINOv2's
`get_intermediate_layers(norm=True)` does. Paper default: CLS of the last 4 blocks + mean patch
token = 5 x 768 = 3840 dims for ViT-B/14.

Pretrained weights come from a local directory (`ignav:<path>` names one shipped under
ignav/assets/) or the local Hugging Face cache, never the network. A `manifest.json` beside them
(written by `python -m ignav.pretrain`) records the image size they were trained at, and loading
them at another `image_size` is refused.

A frozen encoder's weights are deliberately left out of `state_dict()` (and tolerated as missing
when loading): checkpoints rebuild the encoder from its config, which is exact because pretrained
weights are read from a fixed local source and random weights are seeded.

The encoder interface (what `GCBCModule`, `ignav.features` and rollouts use): `dim`, `key`,
`fingerprint`, `image_size`, `trainable`, `goal_fused`, `augment` (an `ImageAugment`),
`forward(images[, goals])` (no gradients), `features(images[, goals])` (gradients where the
weights require them) and `save_pretrained(dir)` (weights that `encoder.weights=<dir>` loads).
Per-image encoders (here) take images only; goal-fused ones (`ignav.models.fused_cnn`) take each
image with its episode's goal image.

`trainable=true` (end-to-end training with the policy, from images): the weights require gradients,
follow the parent's train/eval mode, train in fp32 and are saved in checkpoints like the policy's.
"""

from __future__ import annotations

import functools
import hashlib
import json
import logging
from pathlib import Path
from typing import Any

import hydra
import torch
import torch.nn.functional as F
from torch import nn

from ignav.errors import IgnavError
from ignav.models.augment import ImageAugment

log = logging.getLogger(__name__)

POOLS = {"mean": 1, "grid2": 4, "grid3": 9, "none": 0}
DTYPES = {"bf16": torch.bfloat16, "fp32": torch.float32}
HUB_IDS = {
    "dinov2_vitb14_reg": "facebook/dinov2-with-registers-base",
    "dinov2_vits14_reg": "facebook/dinov2-with-registers-small",
}
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
# `encoder.weights=ignav:<path>`: a weights directory shipped in the package, under ignav/assets/.
ASSET_PREFIX = "ignav:"
ASSETS = Path(__file__).parents[1] / "assets"
# Architecture fields a pretrained checkpoint must agree on with the configured hf_config.
_ARCH_FIELDS = ("hidden_size", "num_hidden_layers", "patch_size", "num_register_tokens")


def cpu_has_amx() -> bool:
    """Whether this CPU has AMX tiles for bf16 (Linux /proc/cpuinfo; False where unreadable)."""
    try:
        return "amx_bf16" in Path("/proc/cpuinfo").read_text()
    except OSError:
        return False


def resolve_dtype(dtype: str) -> str:
    """`auto` -> bf16 where it is fast (CUDA, or CPUs with AMX), else fp32.

    So with `auto` features (and results) differ slightly between machines; `encoder.dtype=fp32`
    makes them identical everywhere.
    """
    if dtype != "auto":
        return dtype
    if torch.cuda.is_available():
        return "bf16"
    # Without AMX, CPU bf16 matmuls are no faster than fp32, so bf16 would only cost precision.
    return "bf16" if cpu_has_amx() else "fp32"


def _short_hash(obj: Any) -> str:
    return hashlib.blake2b(json.dumps(obj, sort_keys=True).encode(), digest_size=4).hexdigest()


def _file_hash(directory: Path) -> str:
    """Content hash of the weight files in a model directory (identity of pretrained weights)."""
    files = sorted(directory.glob("*.safetensors")) or sorted(directory.glob("*.bin"))
    stats = tuple((str(p.resolve()), p.stat().st_size, p.stat().st_mtime_ns) for p in files)
    return _hash_files(stats)


@functools.lru_cache(maxsize=8)
def _hash_files(stats: tuple) -> str:
    # Keyed on (path, size, mtime): rebuilding the encoder (checkpoint loads, eval) skips re-reading
    # hundreds of MB unless the files changed.
    h = hashlib.blake2b(digest_size=4)
    for path, _, _ in stats:
        with open(path, "rb") as f:
            while block := f.read(1 << 22):
                h.update(block)
    return h.hexdigest()


def _normalise_recipe(recipe: dict | None) -> dict:
    recipe = {"blocks": 4, "cls": True, "pool": "mean", **dict(recipe or {})}
    unknown = set(recipe) - {"blocks", "cls", "pool"}
    if unknown:
        raise IgnavError(f"unknown encoder.recipe keys {sorted(unknown)}; use blocks, cls, pool")
    if recipe["pool"] not in POOLS:
        raise IgnavError(f"encoder.recipe.pool={recipe['pool']!r}; choose one of {list(POOLS)}")
    recipe["blocks"], recipe["cls"] = int(recipe["blocks"]), bool(recipe["cls"])
    if recipe["cls"] and recipe["blocks"] < 1:
        raise IgnavError("encoder.recipe.blocks must be >= 1 when recipe.cls is true")
    if not recipe["cls"] and recipe["pool"] == "none":
        raise IgnavError("encoder.recipe selects nothing (cls=false, pool=none)")
    return recipe


def _is_hub_id(weights: str) -> bool:
    # "org/name" is a Hugging Face id; anything absolute, relative-dotted or deeper is a directory.
    return not weights.startswith((".", "~", "/")) and weights.count("/") == 1


def resolve_weights(weights: str) -> str:
    """`ignav:<path>` names a directory shipped inside the package (ignav/assets/<path>)."""
    if weights.startswith(ASSET_PREFIX):
        return str(ASSETS / weights[len(ASSET_PREFIX) :])
    return weights


def _check_manifest(source: Path, name: str, image_size: int | None) -> None:
    """Refuse GridHouse-pretrained weights (manifest.json beside them) of another image size."""
    manifest = source / "manifest.json"
    if image_size is None or not manifest.is_file():
        return
    try:
        trained = json.loads(manifest.read_text()).get("image_size")
    except (OSError, ValueError) as err:
        raise IgnavError(f"encoder {name}: unreadable {manifest} ({err})") from None
    if trained is not None and int(trained) != int(image_size):
        raise IgnavError(
            f"encoder {name}: weights at {source} were pretrained at image_size={trained} but "
            f"encoder.image_size={image_size}; set encoder.image_size={trained}, or pretrain at "
            f"this size (python -m ignav.pretrain pretrain.image_size={image_size} "
            f"pretrain.render_size=<at least {image_size}> ...)"
        )


def _load_pretrained(weights: str | None, name: str, image_size: int | None = None):
    """Load weights from a local directory or the local HF cache only; IgnavError when absent."""
    # Deferred here and in DinoV2Encoder: transformers/huggingface_hub are slow to import, and the
    # tiny encoder (tests, smoke runs) never needs them.
    from huggingface_hub import snapshot_download
    from huggingface_hub.constants import HF_HUB_CACHE
    from transformers import Dinov2WithRegistersModel

    repo = HUB_IDS.get(name, "facebook/dinov2-with-registers-base")
    ways_out = (
        "Either download them on a connected machine with `hf download {repo} --local-dir {dir}` "
        "and bring that directory here (then encoder.weights={dir}), or set "
        "encoder.pretrained=false (seeded random weights; results are not comparable to "
        "pretrained runs)"
    )
    if not weights:
        raise IgnavError(
            f"encoder {name}: pretrained=true but encoder.weights is empty. "
            + ways_out.format(repo=repo, dir="<dir>")
        )
    weights = resolve_weights(str(weights))
    path = Path(weights).expanduser()
    if path.is_dir():
        source = path
    elif _is_hub_id(weights):
        try:
            source = Path(snapshot_download(weights, local_files_only=True))
        except Exception:  # hub raises several types for "not in the cache"
            cache = Path(HF_HUB_CACHE) / f"models--{weights.replace('/', '--')}"
            raise IgnavError(
                f"encoder {name}: pretrained weights {weights} are not in the local Hugging Face "
                f"cache (looked in {cache}; the network is never used). "
                + ways_out.format(repo=weights, dir="<dir>")
            ) from None
    else:
        raise IgnavError(
            f"encoder {name}: pretrained weights not found; looked in {path} (no such "
            "directory). " + ways_out.format(repo=repo, dir=path)
        )
    _check_manifest(source, name, image_size)
    try:
        model = Dinov2WithRegistersModel.from_pretrained(str(source), local_files_only=True)
    except (OSError, ValueError) as err:
        raise IgnavError(
            f"encoder {name}: could not load weights from {source} ({err}). "
            + ways_out.format(repo=repo, dir=source)
        ) from None
    return model, f"pt-{_file_hash(source)}"


def check_dtype(dtype: str, trainable: bool) -> str:
    """The resolved dtype name; a trainable encoder trains in fp32 (`auto` resolves to it)."""
    if dtype not in (*DTYPES, "auto"):
        raise IgnavError(f"encoder.dtype={dtype!r}; choose one of {[*DTYPES, 'auto']}")
    if trainable:
        if dtype == "bf16":
            raise IgnavError(
                "encoder.trainable=true trains in fp32; set encoder.dtype=fp32 (or auto)"
            )
        return "fp32"
    return resolve_dtype(dtype)


def build_encoder(cfg) -> FrozenEncoder:
    """`hydra.utils.instantiate(cfg)`, re-raising an IgnavError that Hydra wrapped."""
    try:
        return hydra.utils.instantiate(cfg)
    except hydra.errors.InstantiationException as err:
        if isinstance(err.__cause__, IgnavError):
            raise err.__cause__ from None
        raise


class FrozenEncoder(nn.Module):
    """DINOv2-with-registers mapping uint8 images [B,H,W,3] to float32 features [B,dim]; frozen
    unless `trainable`."""

    goal_fused = False  # one image in, one feature out (late fusion: the policy sees the goal)

    def __init__(
        self,
        name: str,
        hf_config: dict,
        pretrained: bool,
        weights: str | None = None,
        recipe: dict | None = None,
        image_size: int = 126,
        dtype: str = "bf16",
        seed: int = 0,
        trainable: bool = False,
        augment: dict | None = None,
    ):
        super().__init__()
        from transformers import Dinov2WithRegistersConfig, Dinov2WithRegistersModel

        self.trainable = bool(trainable)
        dtype = check_dtype(dtype, self.trainable)
        self.augment = ImageAugment.from_config(augment)
        self.name, self.image_size, self.dtype_name = name, int(image_size), dtype
        self.recipe = _normalise_recipe(recipe)
        self.hf_config = dict(hf_config)
        self.pretrained = bool(pretrained)
        if self.image_size % int(self.hf_config.get("patch_size", 14)):
            raise IgnavError(
                f"encoder.image_size={image_size} is not a multiple of the patch size "
                f"{self.hf_config.get('patch_size', 14)}"
            )
        if self.pretrained:
            model, self.weights_id = _load_pretrained(weights, name, self.image_size)
            for field in _ARCH_FIELDS:
                have, want = getattr(model.config, field), self.hf_config.get(field)
                if want is not None and have != want:
                    raise IgnavError(
                        f"encoder {name}: weights at {weights} have {field}={have} but "
                        f"encoder.hf_config.{field}={want}; point encoder.weights at the matching "
                        "model or pick the matching encoder config"
                    )
        else:
            config = Dinov2WithRegistersConfig(**self.hf_config)
            # A private RNG stream: same seed -> bit-identical weights, and the caller's global
            # RNG state is left untouched.
            with torch.random.fork_rng(devices=[]):
                torch.manual_seed(int(seed))
                model = Dinov2WithRegistersModel(config)
            self.weights_id = f"rand-s{int(seed)}"
            log.warning(
                "encoder %s: pretrained=false, using seeded random weights (seed %d); results are "
                "not comparable to runs with pretrained DINOv2 weights",
                name,
                seed,
            )
        self.model = model.to(DTYPES[dtype]).train(self.trainable)
        self.model.requires_grad_(self.trainable)
        self.hidden = int(self.model.config.hidden_size)
        self.num_registers = int(self.model.config.num_register_tokens)
        self.grid = self.image_size // int(self.model.config.patch_size)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)
        if not self.trainable:
            # A frozen encoder is rebuilt exactly from its config; a trained one is in checkpoints.
            self.register_state_dict_post_hook(_drop_model_weights)
            self.register_load_state_dict_pre_hook(_fill_model_weights)

    @property
    def dim(self) -> int:
        """Feature width of the recipe."""
        r = self.recipe
        return self.hidden * ((r["blocks"] if r["cls"] else 0) + POOLS[r["pool"]])

    @property
    def key(self) -> str:
        """Filesystem-safe cache key: name, weights identity, recipe, dtype, architecture hash."""
        r = self.recipe
        parts = ([f"cls{r['blocks']}"] if r["cls"] else []) + (
            [r["pool"]] if r["pool"] != "none" else []
        )
        arch = _short_hash({"hf_config": self.hf_config, "image_size": self.image_size})
        return f"{self.name}.{self.weights_id}.{'-'.join(parts)}.{self.dtype_name}.{arch}"

    @property
    def fingerprint(self) -> dict:
        """Everything that determines the features (stored beside cached features)."""
        return {
            "encoder": self.name,
            "key": self.key,
            "weights": self.weights_id,
            "recipe": self.recipe,
            "hf_config": self.hf_config,
            "image_size": self.image_size,
            "dtype": self.dtype_name,
        }

    def train(self, mode: bool = True) -> FrozenEncoder:
        """A frozen encoder stays in eval mode whatever the parent module asks."""
        return super().train(mode and self.trainable)

    def save_pretrained(self, directory: str | Path) -> None:
        """Hugging Face weights (config.json + model.safetensors) that `encoder.weights` loads."""
        self.model.save_pretrained(str(directory))

    def preprocess(self, images: torch.Tensor) -> torch.Tensor:
        """uint8 [B,H,W,3] -> normalised [B,3,S,S] in the model dtype (bilinear, antialiased)."""
        x = images.to(self.mean.device).permute(0, 3, 1, 2).float()
        x = resize(x, self.image_size)
        x = (x / 255.0 - self.mean) / self.std
        return x.to(DTYPES[self.dtype_name])

    @torch.no_grad()
    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """Encode uint8 images [B,H,W,3] into float32 features [B, dim]."""
        return self.features(images)

    def features(self, images: torch.Tensor) -> torch.Tensor:
        """`forward` without its no_grad: gradients reach the model where it requires them
        (pretraining trains the encoder through exactly the recipe the policy sees)."""
        images = torch.as_tensor(images)
        if images.dtype != torch.uint8 or images.ndim != 4 or images.shape[-1] != 3:
            raise ValueError(f"expected uint8 [B,H,W,3], got {images.dtype} {tuple(images.shape)}")
        out = self.model(self.preprocess(images), output_hidden_states=True)
        hidden = out.hidden_states  # (embeddings, block 1, ..., block L), each [B, 1+R+P, C]
        norm = self.model.layernorm
        feats = []
        r = self.recipe
        if r["cls"]:
            feats += [norm(h[:, 0]) for h in hidden[-r["blocks"] :]]
        if r["pool"] != "none":
            patches = out.last_hidden_state[:, 1 + self.num_registers :]  # already normed [B,P,C]
            if r["pool"] == "mean":
                feats.append(patches.mean(dim=1))
            else:
                b, _, c = patches.shape
                side = POOLS[r["pool"]] ** 0.5
                grid = patches.transpose(1, 2).reshape(b, c, self.grid, self.grid)
                pooled = F.adaptive_avg_pool2d(grid.float(), int(side))  # [B,C,g,g]
                feats.append(pooled.flatten(2).transpose(1, 2).flatten(1))  # [B, g*g*C], cell-major
        return torch.cat([f.float() for f in feats], dim=1)


def resize(x: torch.Tensor, size: int) -> torch.Tensor:
    """Float images [B,C,H,W] -> [B,C,size,size], bilinear with antialiasing (identity at size)."""
    h, w = x.shape[-2:]
    if (h, w) == (size, size):
        return x
    # The antialiased bilinear resize is separable and linear, so it is two small matmuls with
    # F.interpolate's own weights: identical output, several times faster on CPU.
    x = _resize_matrix(h, size, x.device) @ x
    return x @ _resize_matrix(w, size, x.device).T


@functools.lru_cache(maxsize=16)
def _resize_matrix(n_in: int, n_out: int, device: torch.device) -> torch.Tensor:
    """[n_out, n_in] weights of F.interpolate(bilinear, antialias=True) along one axis."""
    # Resize along the last axis (a length-1 other axis keeps that axis exact).
    eye = torch.eye(n_in, device=device).view(n_in, 1, 1, n_in)
    out = F.interpolate(eye, size=(1, n_out), mode="bilinear", antialias=True)
    return out[:, 0, 0, :].T.contiguous()


def _drop_model_weights(module, state_dict, prefix, local_metadata) -> None:
    for key in [k for k in state_dict if k.startswith(prefix + "model.")]:
        del state_dict[key]


def _fill_model_weights(module, state_dict, prefix, *args) -> None:
    # Checkpoints carry no encoder weights (see module docstring): keep the rebuilt ones.
    for key, value in module.model.state_dict().items():
        state_dict.setdefault(f"{prefix}model.{key}", value)
