"""End-to-end encoders: gradients reach the encoder, augmentation, the goal-fused CNN, checkpoints."""

from pathlib import Path

import lightning as L
import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from ignav.agent import Agent, eval_settings
from ignav.data.datamodule import TrajectoryDataModule, resize_uint8
from ignav.data.features_cache import load_features
from ignav.data.featurize import build_features
from ignav.data.store import TrajectoryStore
from ignav.data.synthetic import write_synthetic_store
from ignav.errors import IgnavError
from ignav.eval.checkpoints import load_learned_module
from ignav.models.augment import ImageAugment
from ignav.models.fused_cnn import FusedCNNEncoder
from ignav.models.module import GCBCModule

CONF = str(Path(__file__).parents[2] / "conf")
# Tiny models for every test here: the smoke decoder, a small fused CNN.
TINY = ["model=transformer_tiny", "encoder.dim=32", "encoder.layers=[[8,4,4],[8,3,2]]"]


def _cfg(*overrides):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose("train", overrides=list(overrides))


def _module(*overrides) -> GCBCModule:
    torch.manual_seed(0)
    return instantiate(_cfg(*overrides).model)


def _batch(B=2, T=8, size=64, seed=0) -> dict:
    g = torch.Generator().manual_seed(seed)
    return {
        "obs_rgb": torch.randint(0, 256, (B, T, size, size, 3), dtype=torch.uint8, generator=g),
        "goal_rgb": torch.randint(0, 256, (B, size, size, 3), dtype=torch.uint8, generator=g),
        "prev_actions": torch.randint(0, 5, (B, T), generator=g),
        "target": torch.randint(0, 4, (B, T), generator=g),
        "mask": torch.ones(B, T, dtype=torch.bool),
        "path_type": torch.zeros(B, dtype=torch.long),
        "difficulty": torch.zeros(B, dtype=torch.long),
    }


def _optimised(module) -> set[int]:
    opt = module.configure_optimizers()
    opt = opt["optimizer"] if isinstance(opt, dict) else opt
    return {id(p) for group in opt.param_groups for p in group["params"]}


@pytest.mark.parametrize(
    "overrides",
    [["+experiment=e2e_fused_cnn", *TINY], ["+experiment=e2e_tiny", "model=transformer_tiny"]],
    ids=["fused_cnn", "tiny"],
)
def test_end_to_end_gradients_reach_the_encoder_and_its_optimiser(overrides):
    module = _module(*overrides)
    module.train()
    assert module.encoder.training  # a trainable encoder follows the parent's mode
    size = 64 if module.goal_fused else 56
    loss, _, _, _ = module._step(_batch(size=size), "train")
    loss.backward()
    # (DINOv2's mask token is only used for masked inputs.)
    unused = {n for n, p in module.encoder.named_parameters() if p.grad is None}
    assert unused <= {"model.embeddings.mask_token"}
    grads = [p.grad for p in module.encoder.parameters() if p.grad is not None]
    assert sum(float(g.abs().sum()) for g in grads) > 0
    assert {id(p) for p in module.encoder.parameters()} <= _optimised(module)


def test_frozen_encoders_get_no_gradients_and_stay_out_of_the_optimiser():
    module = _module("+experiment=features_fused_cnn", *TINY).train()
    assert not module.encoder.training
    loss, _, _, _ = module._step(_batch(), "train")
    loss.backward()
    assert all(p.grad is None for p in module.encoder.parameters())
    assert not {id(p) for p in module.encoder.parameters()} & _optimised(module)


def test_trainable_encoder_with_cached_features_is_refused_naming_the_override(tmp_path):
    from ignav.training import run

    cfg = _cfg("+experiment=e2e_fused_cnn", *TINY, "datamodule.source=features")
    with pytest.raises(IgnavError, match=r"datamodule\.source=images") as err:
        run(cfg)
    assert "encoder.trainable=true" in str(err.value)
    # Also at the module, for a datamodule built by hand: a batch of features is refused.
    module = _module("+experiment=e2e_fused_cnn", *TINY)
    feats = {
        "obs": torch.zeros(1, 8, 32),
        "goal": torch.zeros(1, 32),
        "prev_actions": torch.zeros(1, 8, dtype=torch.long),
    }
    with pytest.raises(IgnavError, match=r"datamodule\.source=images"):
        module(feats)


def test_augmentation_is_off_by_default_and_deterministic_per_seed():
    for name in ("fused_cnn", "tiny", "dinov2_vitb14_reg"):
        cfg = _cfg(f"encoder={name}").encoder
        assert not ImageAugment.from_config(cfg.augment).enabled
    images = torch.randint(0, 256, (6, 32, 32, 3), dtype=torch.uint8)
    off = ImageAugment()
    assert off(images, off.generator(0)) is images
    aug = ImageAugment(shift=3, brightness=0.3, contrast=0.3, saturation=0.3, seed=5)
    a = aug(images, aug.generator(7))
    assert a.dtype == torch.uint8 and a.shape == images.shape
    assert torch.equal(a, aug(images, aug.generator(7)))  # same seed and step: same images
    assert not torch.equal(a, images)
    assert not torch.equal(a, aug(images, aug.generator(8)))  # another step: other draws
    other = ImageAugment(shift=3, brightness=0.3, contrast=0.3, saturation=0.3, seed=6)
    assert not torch.equal(a, other(images, other.generator(7)))
    # A shift alone moves content by whole pixels: each output is a crop of the padded input.
    shift = ImageAugment(shift=2)
    out = shift(images, shift.generator(0))
    padded = torch.nn.functional.pad(images.permute(0, 3, 1, 2).float(), (2,) * 4, mode="replicate")
    for i in range(len(images)):
        crops = [padded[i, :, y : y + 32, x : x + 32] for y in range(5) for x in range(5)]
        assert any(torch.equal(out[i].permute(2, 0, 1).float(), c) for c in crops)
    with pytest.raises(IgnavError, match=r"encoder\.augment"):
        ImageAugment.from_config({"jitter": 1})


def test_module_augments_training_batches_only_and_by_global_step():
    overrides = ["+experiment=e2e_fused_cnn_aug", *TINY, "model.policy.dropout=0"]
    module = _module(*overrides)
    batch = _batch()
    module.train()
    first = module(batch)
    assert torch.equal(first, module(batch))  # same global step: same augmentation
    module.eval()
    plain = module(batch)
    assert not torch.allclose(first, plain)  # evaluation sees the images as they are
    clean = _module("+experiment=e2e_fused_cnn", *TINY, "model.policy.dropout=0")
    clean.load_state_dict(module.state_dict())
    torch.testing.assert_close(clean.train()(batch), plain)


def _fused(**kw) -> FusedCNNEncoder:
    return FusedCNNEncoder(layers=[[8, 4, 4], [8, 3, 2]], dim=16, image_size=32, **kw)


def test_fused_features_depend_on_the_goal_and_resize_like_the_data():
    enc = _fused()
    g = torch.Generator().manual_seed(0)
    obs = torch.randint(0, 256, (3, 64, 64, 3), dtype=torch.uint8, generator=g)
    goal = torch.randint(0, 256, (3, 64, 64, 3), dtype=torch.uint8, generator=g)
    a = enc(obs, goal)
    assert a.shape == (3, 16) and a.dtype == torch.float32
    assert not torch.allclose(a, enc(obs, goal.flip(0)))
    # Images the datamodule resized once in memory encode (almost) like full-size ones.
    small = enc(resize_uint8(obs, 32), resize_uint8(goal, 32))
    torch.testing.assert_close(small, a, atol=0.05, rtol=0)
    assert "fused-episode-goal" in enc.key
    with pytest.raises(ValueError, match="goal-fused"):
        enc.features(obs)
    with pytest.raises(IgnavError, match="total stride"):
        FusedCNNEncoder(layers=[[8, 4, 4], [8, 3, 2]], image_size=36)
    with pytest.raises(IgnavError, match="pretrained"):
        FusedCNNEncoder(pretrained=True)


@pytest.mark.parametrize(
    "store_size", [32, 64]
)  # 64: the job preprocesses (resizes) each goal once
def test_fused_cached_features_equal_on_the_fly_features_with_the_episode_goal(
    tmp_path, store_size
):
    path = tmp_path / "train.zarr"
    write_synthetic_store(path, [5, 3, 7], image_size=store_size)
    enc = _fused()
    key = build_features(path, enc, batch_size=4, progress=False)
    assert key == enc.key
    store = TrajectoryStore.open(path)
    frames, goals = load_features(store, key)
    rgb = torch.from_numpy(store.read_frames("rgb", 0, store.num_frames))
    goal_rgb = torch.from_numpy(store.read_goals("rgb", slice(None)))
    episode = torch.from_numpy(store.read_frames("episode_index", 0, store.num_frames)).long()
    expect = enc(rgb, goal_rgb[episode])
    torch.testing.assert_close(torch.from_numpy(frames).float(), expect, atol=2e-3, rtol=1e-3)
    torch.testing.assert_close(
        torch.from_numpy(goals).float(), enc(goal_rgb, goal_rgb), atol=2e-3, rtol=1e-3
    )


def test_memory_images_are_resized_once_and_gathered(tmp_path):
    write_synthetic_store(tmp_path / "train.zarr", [9, 4], image_size=32)
    dm = TrajectoryDataModule(
        str(tmp_path), "none", context_length=4, batch_size=2, source="images", image_size=16
    )
    ds = dm._load("train")
    batch = ds.__getitems__([(0, 2), (1, 0)])
    store = TrajectoryStore.open(tmp_path / "train.zarr")
    full = torch.from_numpy(store.read_frames("rgb", 2, 6))
    assert batch["obs_rgb"].shape == (2, 4, 16, 16, 3)
    assert torch.equal(batch["obs_rgb"][0], resize_uint8(full, 16))
    goal = torch.from_numpy(store.read_goals("rgb", [1]))
    assert torch.equal(batch["goal_rgb"][1], resize_uint8(goal, 16)[0])


def _save(module: GCBCModule, path: Path) -> Path:
    trainer = L.Trainer(logger=False, enable_checkpointing=False, accelerator="cpu", devices=1)
    trainer.strategy.connect(module)
    path.parent.mkdir(parents=True, exist_ok=True)
    trainer.save_checkpoint(path)
    return path


def test_evaluate_uses_the_trained_encoder(tmp_path):
    module = _module("+experiment=e2e_fused_cnn", *TINY)
    fresh = [p.detach().clone() for p in module.encoder.parameters()]
    opt = torch.optim.SGD(module.parameters(), lr=0.5)
    module.train()
    loss, _, _, _ = module._step(_batch(), "train")
    loss.backward()
    opt.step()
    trained = {k: v.clone() for k, v in module.encoder.state_dict().items()}
    assert any(not torch.equal(a, b) for a, b in zip(fresh, trained.values()))
    ckpt = _save(module, tmp_path / "run" / "checkpoints" / "last.ckpt")
    loaded = load_learned_module(tmp_path / "run")
    assert loaded.encoder_trainable and loaded.goal_fused
    for k, v in loaded.encoder.state_dict().items():
        assert torch.equal(v, trained[k]), k
    # The agent encodes each observation with its own episode's goal, through the trained encoder.
    agent = Agent.from_config(eval_settings(k=1), loaded)
    g = torch.Generator().manual_seed(1)
    imgs = torch.randint(0, 256, (4, 64, 64, 3), dtype=torch.uint8, generator=g).numpy()
    agent.reset({"slot": [0, 1], "seed": [0, 0], "goal_rgb": [imgs[0], imgs[1]]})
    actions = agent.select_action({"slot": [0, 1], "rgb": [imgs[2], imgs[3]]})
    assert len(actions) == 2
    got = agent._encode([imgs[2], imgs[3]], [0, 1])  # slots 0, 1: goals imgs[0], imgs[1]
    want = module.eval().encode(torch.from_numpy(imgs[2:]), torch.from_numpy(imgs[:2]))
    torch.testing.assert_close(got, want)
    assert ckpt.is_file()
