"""The rollout benchmark's figures and keys, on a shrunken configuration (not a timed test)."""

from __future__ import annotations

import pytest

import ignav.bench.rollout as bench
from ignav.task import STOP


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


def test_bench_rollout_and_train_report_speed_per_context_length(monkeypatch):
    monkeypatch.setattr(bench, "_module", _small_policy(bench._module))
    out = bench._per_context(True, "cpu", [2, 3])
    assert set(out["steps_per_s_per_T"]) == {"2", "3"}
    assert all(v > 0 for v in out["steps_per_s_per_T"].values())
    assert all(0.0 < v < 1.0 for v in out["decode_share_per_T"].values())

    import ignav.bench.train as train_bench

    sps = train_bench._per_context("tiny", [2, 3], steps=1)
    assert set(sps) == {"2", "3"} and all(v > 0 for v in sps.values())


class _StopAgent:
    """Ends every episode at its first step (STOP), so the benchmark refills every slot each step."""

    def __init__(self, module, k):
        self.timings = {"encode": 0.0, "decode": 0.0}
        self.starts = 0

    def reset(self, batch):
        self.starts += len(batch["slot"])

    def select_action(self, batch):
        return [STOP] * len(batch["slot"])


def test_bench_rollout_has_episodes_for_its_warm_up_steps(monkeypatch):
    # --context 64 used to run out of episodes (StopIteration): the warm-up steps were not counted.
    from ignav.agent import Agent

    agents = []

    def build(settings, module):
        agents.append(_StopAgent(module, settings["sampling"]["k"]))
        return agents[-1]

    monkeypatch.setattr(Agent, "from_config", build)
    out = bench._measure(None, bench._episodes(2), batch=2, steps=3, step_limit=10, warm=5)
    assert out["steps_per_s"] > 0
    assert agents[0].starts == 2 + (5 + 3) * 2  # the first batch, then every slot at every step


def test_bench_context_option_is_checked():
    from ignav.bench.__main__ import main

    with pytest.raises(SystemExit) as err:
        main(["sim", "--context", "8"])
    assert err.value.code == 2
    with pytest.raises(SystemExit):
        main(["train", "--context", "8,x"])
