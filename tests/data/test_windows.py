"""Window sampling: random starts cover trajectories, sequential windows cover every step once."""

import numpy as np
import pytest
import torch

import ignav.data.windows as W
from ignav.data.windows import (
    WindowDataset,
    WindowSampler,
    passthrough,
    random_starts,
    sequential_windows,
)
from ignav.task import BOS

T = 4


def _dataset(num_steps=(10, 3, 8), D=2):
    num_steps = np.array(num_steps)
    frame_start = np.concatenate([[0], np.cumsum(num_steps)[:-1]])
    N = int(num_steps.sum())
    # Feature of frame i is (i, i); action of frame i is i % 4; expert label (i + 1) % 4.
    frames = torch.arange(N, dtype=torch.float16)[:, None].repeat(1, D)
    goals = -torch.arange(len(num_steps), dtype=torch.float16)[:, None].repeat(1, D)
    actions = torch.arange(N) % 4
    labels = (torch.arange(N) + 1) % 4
    episodes = {
        "frame_start": frame_start,
        "num_steps": num_steps,
        "path_type": np.arange(len(num_steps)) % 2,
        "difficulty": (np.arange(len(num_steps)) + 2) % 3,
    }
    return WindowDataset(frames, goals, actions, labels, episodes, np.arange(len(num_steps)), T)


def test_random_starts_cover_every_possible_start():
    rng = np.random.default_rng(0)
    num_steps = np.array([10, 3, 4])
    seen = [set() for _ in num_steps]
    for _ in range(400):
        for i, s in enumerate(random_starts(num_steps, T, rng)):
            seen[i].add(int(s))
    assert seen[0] == set(range(0, 10 - T + 1))  # a full window wherever it fits
    assert seen[1] == {0}  # shorter than T: one padded window
    assert seen[2] == {0}


def test_sequential_windows_cover_every_step_exactly_once():
    num_steps = np.array([10, 3, 8, 1])
    keys = sequential_windows(num_steps, T)
    ds = _dataset(num_steps)
    batch = ds.__getitems__([tuple(k) for k in keys.tolist()])
    counts = {}
    for traj, start, mask in zip(keys[:, 0], keys[:, 1], batch["mask"]):
        for j in np.flatnonzero(mask.numpy()):
            counts[(int(traj), int(start) + j)] = counts.get((int(traj), int(start) + j), 0) + 1
    expected = {(i, s) for i, n in enumerate(num_steps) for s in range(n)}
    assert set(counts) == expected
    assert set(counts.values()) == {1}
    assert keys[:, 1].tolist() == [0, 4, 8, 0, 0, 4, 0]


def test_window_contents_previous_actions_targets_padding():
    ds = _dataset()
    mid = ds[(0, 5)]  # trajectory 0, steps 5..8: frames 5..8, a real previous action
    assert mid["obs"][:, 0].tolist() == [5, 6, 7, 8]
    assert mid["prev_actions"].tolist() == [4 % 4, 5 % 4, 6 % 4, 7 % 4]
    assert mid["target"].tolist() == [(i + 1) % 4 for i in range(5, 9)]
    assert mid["mask"].all() and mid["window_index"] == 1
    torch.testing.assert_close(mid["goal"], torch.zeros(2))
    short = ds[(1, 0)]  # trajectory 1 has 3 steps: padded to 4, BOS at the episode start
    assert short["mask"].tolist() == [True, True, True, False]
    assert short["prev_actions"][:3].tolist() == [BOS, 10 % 4, 11 % 4]
    assert short["obs"][3].abs().sum() == 0  # padded features are zero
    assert short["obs"][:3, 0].tolist() == [10, 11, 12]
    assert int(short["path_type"]) == 1 and int(short["difficulty"]) == 0
    assert short["goal"].tolist() == [-1.0, -1.0]
    assert mid["obs"].dtype == torch.float32


def test_sampler_random_is_seeded_per_epoch_and_sequential_is_fixed():
    num_steps = np.array([40, 30, 50, 20, 60])
    s = WindowSampler(num_steps, T, mode="random", seed=3)
    e0 = list(s)
    assert sorted(k[0] for k in e0) == list(range(5))  # one window per trajectory per epoch
    assert list(s) == e0  # same epoch -> same windows
    s.set_epoch(1)
    e1 = list(s)
    assert e1 != e0
    s2 = WindowSampler(num_steps, T, mode="random", seed=3)
    s2.set_epoch(1)
    assert list(s2) == e1  # a resumed run sees the same windows
    seq = WindowSampler(num_steps, T, mode="sequential")
    assert len(seq) == sum((n + T - 1) // T for n in num_steps)


def test_dataloader_batches():
    ds = _dataset()
    loader = torch.utils.data.DataLoader(
        ds,
        batch_size=2,
        sampler=WindowSampler(ds.num_steps.numpy(), T, "sequential"),
        collate_fn=passthrough,
    )
    batches = list(loader)
    assert [b["obs"].shape for b in batches] == [(2, T, 2), (2, T, 2), (2, T, 2)]
    assert sum(int(b["mask"].sum()) for b in batches) == 21


def _paper_keys(num_steps, T, seed, epoch):
    """The one-window-per-trajectory draw as it was before windows_per_trajectory existed."""
    rng = np.random.default_rng((seed, epoch))
    starts = rng.integers(0, np.maximum(num_steps - T, 0) + 1)
    order = rng.permutation(len(num_steps))
    return np.stack([order, starts[order]], axis=1)


def test_one_window_per_trajectory_is_the_paper_draw_bitwise():
    num_steps = np.array([40, 3, 500, 20, 61, 8, 9])
    for seed in (0, 3):
        default = WindowSampler(num_steps, T, mode="random", seed=seed)
        one = WindowSampler(num_steps, T, mode="random", seed=seed, windows_per_trajectory=1)
        for epoch in range(3):
            default.set_epoch(epoch)
            one.set_epoch(epoch)
            expected = _paper_keys(num_steps, T, seed, epoch)
            np.testing.assert_array_equal(default.keys(), expected)
            np.testing.assert_array_equal(one.keys(), expected)


@pytest.mark.parametrize(
    ("per", "expected"),
    [(3, [3, 3, 3, 3]), ("proportional", [10, 1, 125, 2])],  # ceil(n / T), at least 1
)
def test_windows_per_trajectory_counts_starts_and_determinism(per, expected):
    num_steps = np.array([40, 3, 500, 5])
    s = WindowSampler(num_steps, T, mode="random", seed=1, windows_per_trajectory=per)
    keys = s.keys()
    assert np.bincount(keys[:, 0], minlength=4).tolist() == expected
    assert len(s) == sum(expected)
    highs = np.maximum(num_steps - T, 0)
    assert ((keys[:, 1] >= 0) & (keys[:, 1] <= highs[keys[:, 0]])).all()
    assert len(set(keys[:, 0][:10].tolist())) > 1  # shuffled across trajectories, not grouped
    again = WindowSampler(num_steps, T, mode="random", seed=1, windows_per_trajectory=per)
    np.testing.assert_array_equal(again.keys(), keys)  # same (seed, epoch): same windows
    s.set_epoch(1)
    assert not np.array_equal(s.keys(), keys)
    # Sequential (eval) windows ignore the setting: every step once.
    seq = WindowSampler(num_steps, T, mode="sequential", windows_per_trajectory=per)
    np.testing.assert_array_equal(seq.keys(), sequential_windows(num_steps, T))


def test_proportional_windows_cover_long_trajectories_in_proportion():
    num_steps = np.array([500, 10])
    s = WindowSampler(num_steps, T, seed=0, windows_per_trajectory="proportional")
    covered = np.zeros(500)
    for epoch in range(20):
        s.set_epoch(epoch)
        for traj, start in s.keys():
            if traj == 0:
                covered[start : start + T] += 1
    # ~20 visits per step; one window per epoch would give ~20 * T / 497 ~ 0.16.
    assert covered[T:-T].mean() > 15


def test_windows_per_trajectory_ddp_shards_have_equal_length(monkeypatch):
    num_steps = np.array([40, 3, 50, 7, 9])  # proportional: 10 + 1 + 13 + 2 + 3 = 29 windows
    full = WindowSampler(num_steps, T, seed=2, windows_per_trajectory="proportional").keys()
    shards = []
    for rank in range(4):
        monkeypatch.setattr(W, "_distributed", lambda rank=rank: (rank, 4))
        shards.append(
            WindowSampler(num_steps, T, seed=2, windows_per_trajectory="proportional").keys()
        )
    assert {len(k) for k in shards} == {8}  # 29 padded to 32
    joined = np.concatenate(shards)
    assert set(map(tuple, joined.tolist())) == set(map(tuple, full.tolist()))


@pytest.mark.parametrize("bad", [0, -2, True, 1.5, "all", None, "Proportional"])
def test_bad_windows_per_trajectory_is_refused(bad):
    with pytest.raises(ValueError, match="windows_per_trajectory"):
        WindowSampler(np.array([5]), T, windows_per_trajectory=bad)
