"""Frozen DINOv2 encoder: configs, feature shapes, seeded weights, key, missing-weights message."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from ignav.errors import IgnavError
from ignav.models.encoder import FrozenEncoder, build_encoder

CONF = str(Path(__file__).resolve().parents[2] / "conf")


def encoder_cfg(name: str = "tiny", overrides: tuple[str, ...] = ()):
    """The composed `encoder` node of the features app."""
    with initialize_config_dir(CONF, version_base="1.3"):
        return compose("features", overrides=[f"encoder={name}", *overrides]).encoder


def images(n: int = 3, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.randint(0, 256, (n, 128, 128, 3), dtype=torch.uint8, generator=g)


@pytest.mark.parametrize(
    ("recipe", "dim"),
    [
        ((), 2 * 32 + 4 * 32),  # tiny default: CLS of the last 2 blocks + 2x2 grid
        (("encoder.recipe.pool=mean",), 3 * 32),
        (("encoder.recipe.pool=grid3", "encoder.recipe.blocks=1"), 10 * 32),
        (("encoder.recipe.pool=none",), 2 * 32),
        (("encoder.recipe.cls=false",), 4 * 32),
    ],
)
def test_tiny_feature_shape_and_dtype(recipe, dim):
    enc = instantiate(encoder_cfg("tiny", ("encoder.dtype=fp32", *recipe)))
    out = enc(images())
    assert out.shape == (3, dim) and enc.dim == dim
    assert out.dtype == torch.float32 and torch.isfinite(out).all()
    assert not out.requires_grad


@pytest.mark.slow  # builds the 86M-parameter ViT-B/14
def test_paper_recipe_dim_is_3840():
    cfg = encoder_cfg("dinov2_vitb14_reg", ("encoder.pretrained=false",))
    enc = instantiate(cfg)
    assert enc.dim == 3840 and enc.model.config.num_register_tokens == 4
    assert enc(images(1)).shape == (1, 3840)


def test_frozen_eval_and_no_weights_in_state_dict():
    enc = instantiate(encoder_cfg())
    assert not any(p.requires_grad for p in enc.parameters())
    parent = torch.nn.Sequential(enc, torch.nn.Linear(2, 2))
    parent.train()
    assert not enc.training and not enc.model.training
    state = parent.state_dict()
    assert list(state) == ["1.weight", "1.bias"]  # checkpoints rebuild the encoder from config
    parent.load_state_dict(state, strict=True)


def test_seeded_random_weights_are_reproducible(caplog):
    a, b = instantiate(encoder_cfg()), instantiate(encoder_cfg())
    c = instantiate(encoder_cfg("tiny", ("encoder.seed=1",)))
    sa, sb, sc = a.model.state_dict(), b.model.state_dict(), c.model.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert not all(torch.equal(sa[k], sc[k]) for k in sa)
    assert torch.equal(a(images()), b(images()))
    assert "not comparable" in caplog.text
    assert a.key == b.key != c.key


def test_global_rng_untouched():
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    instantiate(encoder_cfg())
    assert torch.equal(torch.rand(3), expected)


def test_key_changes_with_recipe_and_is_filesystem_safe():
    def key(*overrides):
        return instantiate(encoder_cfg("tiny", ("encoder.dtype=fp32", *overrides))).key

    base = key()
    variants = [
        key("encoder.recipe.pool=mean"),
        key("encoder.recipe.blocks=1"),
        key("encoder.recipe.cls=false"),
        key("encoder.dtype=bf16"),
        key("encoder.seed=3"),
        key("encoder.hf_config.num_hidden_layers=1"),
    ]
    assert len({base, *variants}) == 7
    assert base == key() and base.startswith("tiny.rand-s0.cls2-grid2.fp32.")
    assert all(k.replace(".", "").replace("-", "").replace("_", "").isalnum() for k in variants)


def test_bf16_close_to_fp32():
    x = images()
    f32 = instantiate(encoder_cfg("tiny", ("encoder.dtype=fp32",)))(x)
    bf16 = instantiate(encoder_cfg("tiny", ("encoder.dtype=bf16",)))(x)
    assert bf16.dtype == torch.float32
    torch.testing.assert_close(bf16, f32, atol=0.1, rtol=0.05)


def test_missing_weights_message_for_a_directory(tmp_path):
    missing = tmp_path / "no-such-dir"
    cfg = encoder_cfg("dinov2_vits14_reg", (f"encoder.weights={missing}",))
    with pytest.raises(IgnavError) as err:
        build_encoder(cfg)
    msg = str(err.value)
    assert f"looked in {missing}" in msg
    assert f"hf download facebook/dinov2-with-registers-small --local-dir {missing}" in msg
    assert "encoder.pretrained=false" in msg


def test_missing_weights_message_for_the_hf_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("HF_HUB_CACHE", str(tmp_path / "hub"))
    monkeypatch.setattr("huggingface_hub.constants.HF_HUB_CACHE", str(tmp_path / "hub"))
    with pytest.raises(IgnavError) as err:
        build_encoder(encoder_cfg("dinov2_vitb14_reg"))
    msg = str(err.value)
    assert "facebook/dinov2-with-registers-base are not in the local Hugging Face cache" in msg
    assert str(tmp_path / "hub" / "models--facebook--dinov2-with-registers-base") in msg
    assert "hf download facebook/dinov2-with-registers-base" in msg
    assert "encoder.pretrained=false" in msg


def test_pretrained_from_local_directory(tmp_path):
    # A saved random model stands in for downloaded weights: same loading path, no network.
    # Pinned: with dtype=auto an AMX CPU would build (and round) the source weights in bf16.
    src = instantiate(encoder_cfg("tiny", ("encoder.dtype=fp32",)))
    src.model.save_pretrained(tmp_path / "weights")
    cfg = encoder_cfg(
        "tiny",
        (
            "encoder.pretrained=true",
            f"encoder.weights={tmp_path / 'weights'}",
            "encoder.dtype=fp32",
        ),
    )
    enc = instantiate(cfg)
    assert enc.key.startswith("tiny.pt-") and enc.key != src.key
    ref = instantiate(encoder_cfg("tiny", ("encoder.dtype=fp32",)))
    torch.testing.assert_close(enc(images()), ref(images()))
    wrong = encoder_cfg(
        "tiny",
        (
            "encoder.pretrained=true",
            f"encoder.weights={tmp_path / 'weights'}",
            "encoder.hf_config.hidden_size=64",
        ),
    )
    with pytest.raises(IgnavError, match=r"hidden_size=32 but encoder\.hf_config\.hidden_size=64"):
        build_encoder(wrong)


def test_bad_recipe_is_user_error():
    with pytest.raises(IgnavError, match=r"recipe\.pool"):
        FrozenEncoder("tiny", {"hidden_size": 32}, False, recipe={"pool": "max"})


def test_preprocess_matches_antialiased_bilinear_resize():
    enc = instantiate(encoder_cfg("tiny", ("encoder.dtype=fp32",)))
    for shape in ((2, 128, 128, 3), (1, 140, 100, 3)):
        x = torch.randint(0, 256, shape, dtype=torch.uint8)
        ref = torch.nn.functional.interpolate(
            x.permute(0, 3, 1, 2).float() / 255, size=(126, 126), mode="bilinear", antialias=True
        )
        ref = (ref - enc.mean) / enc.std
        torch.testing.assert_close(enc.preprocess(x), ref, atol=1e-5, rtol=0)


def test_auto_dtype_follows_the_cpu(monkeypatch):
    import ignav.models.encoder as encoder_module

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    monkeypatch.setattr(encoder_module, "cpu_has_amx", lambda: True)
    assert encoder_module.resolve_dtype("auto") == "bf16"
    assert encoder_module.resolve_dtype("fp32") == "fp32"
    monkeypatch.setattr(encoder_module, "cpu_has_amx", lambda: False)
    assert encoder_module.resolve_dtype("auto") == "fp32"


def test_pretrained_loading_is_exact_on_an_amx_cpu(monkeypatch, tmp_path):
    # The same check as test_pretrained_from_local_directory on a CPU that `auto` maps to bf16.
    import ignav.models.encoder as encoder_module

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    monkeypatch.setattr(encoder_module, "cpu_has_amx", lambda: True)
    test_pretrained_from_local_directory(tmp_path)
