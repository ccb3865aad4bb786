"""The rollout benchmark's figures and keys, on a shrunken configuration (not a timed test)."""

from __future__ import annotations

import pytest

import ignav.bench.rollout as bench


def test_bench_rollout_keys(monkeypatch):
    monkeypatch.setattr(bench, "BATCH_SIZES", (1, 3))
    # Both "encoders" tiny, so this runs in seconds; the real run uses ViT-S for the headline keys.
    monkeypatch.setattr(bench, "ENCODERS", {"tiny": ["encoder=tiny"], "vits": ["encoder=tiny"]})
    monkeypatch.setattr(bench, "_module", _small_policy(bench._module))
    out = bench.run(quick=True)
    assert set(out["steps_per_s"]) == {"1", "3"} and all(v > 0 for v in out["steps_per_s"].values())
    assert out["batch_speedup"] == pytest.approx(out["steps_per_s"]["3"] / out["steps_per_s"]["1"])
    assert 0.0 < out["encoder_share"] < 1.0
    for b in (1, 3):
        share = out[f"tiny_share_b{b}"]
        assert set(share) == {"sim", "encode", "decode"}
        assert sum(share.values()) == pytest.approx(1.0)
    assert out["torch_threads"] == 1


def _small_policy(build):
    def module(overrides, device):
        small = ["model.policy.n_layers=1", "model.policy.d_model=32", "model.policy.n_heads=2"]
        return build(
            [*overrides, *small, "model.policy.d_ff=64", "model.policy.feature_hidden=64"], device
        )

    return module
