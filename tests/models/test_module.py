"""GCBCModule: masked loss, image/feature paths agree, checkpoints without encoder weights, errors."""

from pathlib import Path

import lightning as L
import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from torch.utils.data import DataLoader

from ignav.config_schema import validate_app
from ignav.data.windows import WindowDataset, WindowSampler, passthrough
from ignav.errors import IgnavError
from ignav.models.module import GCBCModule

CONF = str(Path(__file__).parents[2] / "conf")


def _cfg(*overrides):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose("train", overrides=list(overrides) or ["+experiment=smoke"])


def _module(*overrides) -> GCBCModule:
    torch.manual_seed(0)
    return instantiate(_cfg(*overrides).model)


def _loader(module, num_steps=(9, 5, 12, 3), batch_size=2, seed=0):
    g = torch.Generator().manual_seed(seed)
    num_steps = np.array(num_steps)
    N, E, D = int(num_steps.sum()), len(num_steps), module.encoder.dim
    episodes = {
        "frame_start": np.concatenate([[0], np.cumsum(num_steps)[:-1]]),
        "num_steps": num_steps,
        "path_type": np.arange(E) % 2,
        "difficulty": np.arange(E) % 3,
    }
    actions = torch.randint(0, 4, (N,), generator=g)
    ds = WindowDataset(
        torch.randn(N, D, generator=g).half(),
        torch.randn(E, D, generator=g).half(),
        actions,
        None,
        episodes,
        np.arange(E),
        module.context_length,
    )
    sampler = WindowSampler(num_steps, module.context_length, "sequential")
    return DataLoader(ds, batch_size=batch_size, sampler=sampler, collate_fn=passthrough)


def test_loss_ignores_padded_steps():
    module = _module().eval()  # no dropout: two calls must agree exactly
    batch = next(iter(_loader(module)))
    batch["mask"][:, -2:] = False
    loss = module.training_step(batch, 0)
    batch["target"][:, -2:] = (batch["target"][:, -2:] + 1) % 4
    torch.testing.assert_close(module.training_step(batch, 0), loss)
    loss.backward()
    assert module.policy.feature_mlp.net[0].weight.grad is not None
    assert all(p.grad is None for p in module.encoder.parameters())


def test_image_batches_are_encoded_like_cached_features():
    module = _module().eval()
    g = torch.Generator().manual_seed(0)
    obs_rgb = torch.randint(0, 256, (2, 8, 32, 32, 3), dtype=torch.uint8, generator=g)
    goal_rgb = torch.randint(0, 256, (2, 32, 32, 3), dtype=torch.uint8, generator=g)
    prev = torch.randint(0, 5, (2, 8), generator=g)
    from_images = module({"obs_rgb": obs_rgb, "goal_rgb": goal_rgb, "prev_actions": prev})
    feats = {
        "obs": module.encode(obs_rgb.flatten(0, 1)).view(2, 8, -1),
        "goal": module.encode(goal_rgb),
        "prev_actions": prev,
    }
    torch.testing.assert_close(from_images, module(feats))


def test_nan_loss_is_a_clear_error():
    module = _module()
    batch = next(iter(_loader(module)))
    batch["obs"][:] = float("nan")
    with pytest.raises(IgnavError, match="loss became nan"):
        module.training_step(batch, 0)


def test_checkpoint_has_no_encoder_weights_and_rebuilds_itself(tmp_path):
    module = _module()
    trainer = L.Trainer(
        max_steps=2,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        default_root_dir=tmp_path,
    )
    trainer.fit(module, train_dataloaders=_loader(module))
    path = tmp_path / "m.ckpt"
    trainer.save_checkpoint(path)
    ckpt = torch.load(path, weights_only=True)  # plain types only
    assert not [k for k in ckpt["state_dict"] if k.startswith("encoder.")]
    loaded = GCBCModule.load_from_checkpoint(path)
    for (k, a), (_, b) in zip(module.state_dict().items(), loaded.state_dict().items()):
        torch.testing.assert_close(a, b, msg=k)
    images = torch.randint(0, 256, (2, 32, 32, 3), dtype=torch.uint8)
    torch.testing.assert_close(loaded.encode(images), module.encode(images))
    assert loaded.context_length == module.context_length
    with pytest.raises(IgnavError, match="does not match the configured model"):
        GCBCModule.load_from_checkpoint(
            path, policy={**ckpt["hyper_parameters"]["policy"], "d_model": 64}
        )
    # A checkpoint saved before model.distance_weight existed loads as the model without the head.
    del ckpt["hyper_parameters"]["distance_weight"]
    torch.save(ckpt, tmp_path / "old.ckpt")
    old = GCBCModule.load_from_checkpoint(tmp_path / "old.ckpt")
    assert old.distance_weight == 0 and not old.policy.has_distance_head


def test_optimizer_and_epoch_schedule():
    module = _module()
    conf = module.configure_optimizers()
    opt, sched = conf["optimizer"], conf["lr_scheduler"]
    assert isinstance(opt, torch.optim.AdamW) and sched["interval"] == "epoch"
    assert opt.param_groups[0]["weight_decay"] == 0.01 and opt.param_groups[1]["weight_decay"] == 0
    lr0 = opt.param_groups[0]["lr"]
    sched["scheduler"].step()
    assert opt.param_groups[0]["lr"] < lr0


def test_gru_model_trains_through_the_module():
    module = _module(
        "+experiment=baseline_gru",
        "goal=image",  # the synthetic batch carries no step inputs
        "encoder=tiny",
        "model.policy.d_model=32",
        "model.policy.feature_hidden=32",
    )
    assert type(module.policy).__name__ == "BCGRU"
    loss = module.training_step(next(iter(_loader(module))), 0)
    assert torch.isfinite(loss)


def test_extra_inputs_are_built_trained_and_recorded_in_the_checkpoint(tmp_path):
    module = _module("+experiment=smoke", "model.inputs=[goal_pose,collided]").eval()
    assert module.inputs == ["goal_pose", "collided"] and module.policy.step_inputs_dim == 8
    batch = next(iter(_loader(module)))
    with pytest.raises(IgnavError, match="no step_inputs"):
        module(batch)
    batch["step_inputs"] = torch.randn(*batch["mask"].shape, 8)
    logits = module(batch)
    batch["step_inputs"] = batch["step_inputs"] + 1.0
    assert not torch.allclose(module(batch), logits, rtol=1e-3, atol=1e-7)
    trainer = L.Trainer(logger=False, enable_checkpointing=False, accelerator="cpu", devices=1)
    trainer.strategy.connect(module)
    trainer.save_checkpoint(tmp_path / "m.ckpt")
    loaded = GCBCModule.load_from_checkpoint(tmp_path / "m.ckpt")
    assert loaded.inputs == ["goal_pose", "collided"] and loaded.policy.step_inputs_dim == 8
    # The paper's model stays the default: no extra inputs, no extra parameters.
    plain = _module()
    assert plain.inputs == [] and not hasattr(plain.policy, "step_mlp")


def test_bad_inputs_and_episode_state_settings_are_clear_errors():
    from ignav.utils.instantiate import instantiate as ignav_instantiate  # unwraps IgnavError

    with pytest.raises(IgnavError, match="unknown input 'gps'"):
        ignav_instantiate(_cfg("+experiment=smoke", "model.inputs=[gps]").model)
    with pytest.raises(IgnavError, match="episode_state=true needs a recurrent policy"):
        ignav_instantiate(_cfg("+experiment=smoke", "model.episode_state=true").model)
    gru = _module(
        "+experiment=gru_episode",
        "encoder=tiny",
        "model.policy.d_model=32",
        "model.policy.feature_hidden=32",
    )
    assert gru.episode_state and gru.context_length == 64


def test_distance_head_is_off_by_default_and_its_settings_are_checked():
    module = _module()
    assert module.distance_weight == 0 and not module.policy.has_distance_head
    assert not any(".distance." in k for k in module.state_dict())
    cfg = _cfg("+experiment=smoke", "model.distance_weight=-1.0")
    with pytest.raises(
        IgnavError, match=r"model.distance_weight=-1.0 is not valid .* a number >= 0"
    ):
        validate_app(cfg, "train")
    with pytest.raises(IgnavError, match=r"model\.distance_weight=-1\.0 must be >= 0"):
        GCBCModule(**{k: v for k, v in cfg.model.items() if not k.startswith("_")})
    head = _module("+experiment=smoke", "model.distance_weight=1.0").eval()  # no dropout
    assert head.policy.has_distance_head and head.hparams.distance_weight == 1.0
    batch = next(iter(_loader(head)))
    with pytest.raises(IgnavError, match=r"datamodule\.goal_distance=true"):
        head.training_step(batch, 0)
    batch["goal_distance"] = torch.rand(batch["mask"].shape) * 5
    with_distance = head.training_step(batch, 0)
    head.distance_weight = 0.0  # the same weights, the action loss alone
    assert float(with_distance) > float(head.training_step(batch, 0))
