"""TrajectoryDataModule on a small synthetic store: features, filters, refusals, images, baseline."""

from pathlib import Path

import numpy as np
import pytest
import torch

from ignav.data.datamodule import TrajectoryDataModule
from ignav.data.synthetic import write_synthetic_store
from ignav.errors import IgnavError

S = 16  # image size of the synthetic frames


class _FakeEncoder(torch.nn.Module):
    """Mean colour per quadrant: cheap, deterministic, enough to check wiring."""

    name, key, dim = "fake", "fake.k", 12
    fingerprint = {"encoder": "fake", "key": "fake.k"}

    def forward(self, images):
        x = images.float().view(images.shape[0], 2, S // 2, 2, S // 2, 3).mean(dim=(2, 4))
        return x.flatten(1)


def write_store(path: Path, num_steps, seed=0, features=True) -> None:
    """A store with E episodes of given lengths; path types/difficulties cycle through all six."""
    write_synthetic_store(
        path, num_steps, S, seed=seed, action_probs=[0.05, 0.65, 0.15, 0.15], attrs={"data_name": "fake"}
    )
    if features:
        from ignav.data.featurize import build_features

        build_features(path, _FakeEncoder(), batch_size=64, progress=False)


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("fake_data")
    for split, steps in (("train", [9, 20, 3, 14, 8, 11]), ("val", [5, 9]), ("test", [12] * 6)):
        write_store(root / f"{split}.zarr", steps, seed=len(split))
    return root


def test_batches_of_cached_features(data_dir):
    dm = TrajectoryDataModule(str(data_dir), "fake.k", context_length=4, batch_size=3)
    dm.setup("fit")
    batch = next(iter(dm.train_dataloader()))
    assert batch["obs"].shape == (3, 4, 12) and batch["goal"].shape == (3, 12)
    assert batch["obs"].dtype == torch.float32
    n_val = sum(int(b["mask"].sum()) for b in dm.val_dataloader())
    assert n_val == 14  # every val step exactly once
    assert len(list(dm.train_dataloader())) == 2  # 6 trajectories, one window each, batch 3


def test_windows_per_trajectory_sets_the_train_epoch(data_dir):
    # Train lengths [9, 20, 3, 14, 8, 11], T = 4: proportional gives 3+5+1+4+2+3 = 18 windows.
    dm = TrajectoryDataModule(
        str(data_dir), "fake.k", context_length=4, batch_size=3, windows_per_trajectory="proportional"
    )
    dm.setup("fit")
    assert len(list(dm.train_dataloader())) == 6
    assert sum(int(b["mask"].sum()) for b in dm.val_dataloader()) == 14  # val unchanged
    two = TrajectoryDataModule(str(data_dir), "fake.k", context_length=4, windows_per_trajectory=2)
    two.setup("fit")
    assert len(two.train_dataloader().sampler) == 12
    with pytest.raises(IgnavError, match=r"^datamodule\.windows_per_trajectory=0: give an integer"):
        TrajectoryDataModule(str(data_dir), "fake.k", windows_per_trajectory=0)


def test_filters_and_bad_filter_values(data_dir):
    dm = TrajectoryDataModule(
        str(data_dir), "fake.k", path_types=["curved"], difficulties=["easy", "hard"]
    )
    dm.setup("test")
    ds = dm.datasets["test"]
    assert ds.path_type.tolist() == [1, 1] and ds.difficulty.tolist() == [0, 2]
    with pytest.raises(IgnavError, match="path_types"):
        TrajectoryDataModule(str(data_dir), "fake.k", path_types=["diagonal"])


def test_refuses_missing_features_and_missing_store(data_dir, tmp_path):
    dm = TrajectoryDataModule(str(data_dir), "dinov2_vitb14_reg.other", batch_size=2)
    with pytest.raises(IgnavError, match=r"python -m ignav\.features"):
        dm.setup("fit")
    with pytest.raises(IgnavError, match=r"python -m ignav\.collect"):
        TrajectoryDataModule(str(tmp_path), "fake.k").setup("fit")


def test_image_source_matches_cached_features(data_dir):
    feats = TrajectoryDataModule(str(data_dir), "fake.k", context_length=4, batch_size=6)
    imgs = TrajectoryDataModule(
        str(data_dir), "fake.k", context_length=4, batch_size=6, source="images"
    )
    feats.setup("test")
    imgs.setup("test")
    a, b = next(iter(feats.test_dataloader())), next(iter(imgs.test_dataloader()))
    enc = _FakeEncoder()
    obs = enc(b["obs_rgb"].flatten(0, 1)).view(6, 4, -1)
    torch.testing.assert_close(obs, a["obs"], atol=0.05, rtol=1e-3)  # float16 cache
    torch.testing.assert_close(enc(b["goal_rgb"]), a["goal"], atol=0.05, rtol=1e-3)
    assert torch.equal(a["target"], b["target"]) and torch.equal(a["mask"], b["mask"])


def test_constant_baseline(data_dir):
    dm = TrajectoryDataModule(str(data_dir), "fake.k")
    train, test = dm.label_counts("train"), dm.label_counts("test")
    assert train.sum() == 65 and test.sum() == 72
    assert dm.constant_baseline() == pytest.approx(test[np.argmax(train)] / 72)


def test_a_one_bit_input_takes_the_callers_bits_and_refuses_a_wrong_count(data_dir):
    from ignav.data.store import TrajectoryStore

    n = TrajectoryStore.open(data_dir / "train.zarr").num_frames
    bits = np.arange(n) % 3 == 0
    dm = TrajectoryDataModule(
        str(data_dir), "fake.k", inputs=["goal_in_view"], frame_bits={"goal_in_view": {"train": bits}}
    )
    np.testing.assert_array_equal(dm.dataset("train").step_inputs[:, 0].numpy(), bits)
    for given, what in ((bits[:-1], f"{n - 1} bits"), (None, "none bits")):
        split_bits = {} if given is None else {"val": given, "train": given}
        wrong = TrajectoryDataModule(
            str(data_dir), "fake.k", inputs=["goal_in_view"], frame_bits={"goal_in_view": split_bits}
        )
        with pytest.raises(IgnavError, match=rf"frame_bits\['goal_in_view'\]\['train'\]: {what} for"):
            wrong.dataset("train")
