"""The periodic online-evaluation callback, ModelCheckpoint on online success, rollout videos."""

from __future__ import annotations

from pathlib import Path

import lightning as L
import pytest
import torch
from lightning.pytorch.callbacks import ModelCheckpoint
from torch import nn
from torch.utils.data import DataLoader, TensorDataset

from ignav.callbacks.online_eval import OnlineEvalCallback
from ignav.callbacks.video import RolloutVideoCallback

SIM = {"width": 64, "height": 64, "step_limits": {"easy": 15, "medium": 15, "hard": 15}}


pytestmark = pytest.mark.usefixtures("one_torch_thread")


class MeanColour(nn.Module):
    def __init__(self):
        super().__init__()
        self.proj = nn.Linear(3, 8)

    def forward(self, images):
        return self.proj(images.float().mean(dim=(1, 2)) / 255.0)


class TinyPolicyModule(L.LightningModule):
    """A LightningModule with the GCBCModule rollout surface: encode, policy, context_length."""

    def __init__(self):
        super().__init__()
        from ignav.models.policy import GCBCTransformer

        self.encoder = MeanColour()
        self.policy = GCBCTransformer(
            8, d_model=16, n_layers=1, n_heads=2, d_ff=32, context_length=4
        )
        self.context_length = 4

    @torch.no_grad()
    def encode(self, images):
        return self.encoder(images.to(self.device))

    def training_step(self, batch, _):
        (x,) = batch
        goal, obs = x[:, 0], x[:, 1:]
        prev = torch.full(obs.shape[:2], 4, dtype=torch.long)
        return self.policy(goal, obs, prev).logsumexp(-1).mean()

    def validation_step(self, batch, _):
        pass

    def configure_optimizers(self):
        return torch.optim.SGD(self.parameters(), lr=0.1)


@pytest.fixture(scope="module")
def val_episodes(tmp_path_factory):
    from ignav.sim.episodes import sample_episodes, save_episodes
    from ignav.sim.nav import NavGrid
    from ignav.sim.scenes import make_scene
    from ignav.task import DIFFICULTIES, PATH_TYPES

    scene = make_scene(100000)
    quotas = {(p, d): 2 for p in PATH_TYPES for d in DIFFICULTIES}
    path = tmp_path_factory.mktemp("val") / "val.json.gz"
    save_episodes(path, sample_episodes(scene, NavGrid(scene), quotas, seed=0))
    return path


def _loader():
    return DataLoader(TensorDataset(torch.randn(8, 3, 8)), batch_size=4)


def test_logs_online_success_and_checkpoints_on_it(tmp_path, val_episodes):
    cb = OnlineEvalCallback(
        str(val_episodes), num_per_category=1, every_n_epochs=2, batch_size=4, sim=SIM
    )
    ckpt = ModelCheckpoint(dirpath=tmp_path, monitor="val/online_success", mode="max", save_top_k=1)
    trainer = L.Trainer(
        max_epochs=3, callbacks=[cb, ckpt], logger=False, enable_progress_bar=False,
        enable_model_summary=False, num_sanity_val_steps=1, accelerator="cpu",
    )  # fmt: skip
    trainer.fit(TinyPolicyModule(), _loader(), _loader())
    assert [h["epoch"] for h in cb.history] == [0, 1]  # first epoch, then every 2nd; not epoch 2
    assert len(cb.episodes()) == 6
    metrics = trainer.callback_metrics
    assert {"val/online_success", "val/online_spl", "val/online_soft_spl"} <= set(metrics)
    assert float(metrics["val/online_spl"]) == pytest.approx(cb.history[-1]["spl"])
    assert ckpt.best_model_path and Path(ckpt.best_model_path).exists()
    assert float(ckpt.best_model_score) == max(h["success"] for h in cb.history)


def test_fixed_episode_list_gives_repeatable_figures(val_episodes):
    cb = OnlineEvalCallback(str(val_episodes), num_per_category=1, batch_size=3, sim=SIM, k=2)
    trainer = L.Trainer(logger=False, accelerator="cpu", enable_progress_bar=False)
    module = TinyPolicyModule()
    trainer.strategy.connect(module)
    first = cb.evaluate(trainer, module)
    assert cb.evaluate(trainer, module) == first
    assert set(first) == {"success", "spl", "soft_spl"} and 0.0 <= first["soft_spl"] <= 1.0


def test_stop_rule_reaches_the_rollout_and_bad_rules_fail_up_front(val_episodes, monkeypatch):
    import ignav.callbacks.online_eval as online_eval
    from ignav.errors import IgnavError
    from ignav.models.inference import ArgmaxStop

    with pytest.raises(IgnavError, match=r"eval\.stop must be one of sample, argmax"):
        OnlineEvalCallback(str(val_episodes), sim=SIM, stop="never")
    rules = []

    build = online_eval.Agent.from_config

    def spy(*a, **kw):
        agent = build(*a, **kw)
        rules.append(agent.inference.rule)
        return agent

    monkeypatch.setattr(online_eval.Agent, "from_config", spy)
    cb = OnlineEvalCallback(str(val_episodes), num_per_category=1, sim=SIM, stop="argmax")
    trainer = L.Trainer(logger=False, accelerator="cpu", enable_progress_bar=False)
    module = TinyPolicyModule()
    trainer.strategy.connect(module)
    cb.evaluate(trainer, module)
    assert len(rules) == 1 and isinstance(rules[0], ArgmaxStop)


def test_rollout_video_callback(tmp_path, val_episodes):
    cb = RolloutVideoCallback(
        str(val_episodes), str(tmp_path), num_episodes=2, every_n_epochs=1, sim=SIM
    )
    trainer = L.Trainer(
        max_epochs=1, callbacks=[cb], logger=False, enable_progress_bar=False,
        enable_model_summary=False, num_sanity_val_steps=0, accelerator="cpu",
        enable_checkpointing=False, default_root_dir=tmp_path,
    )  # fmt: skip
    trainer.fit(TinyPolicyModule(), _loader(), _loader())
    assert len(cb.written) == 2 and all(p.suffix == ".gif" and p.exists() for p in cb.written)
    assert all(p.parent == tmp_path / "videos" for p in cb.written)
