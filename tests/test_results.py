"""ignav.results: the public API of finished runs, on real `ignav.evaluate` runs of random agents."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest
from app_runner import FAST_SIM, run_app

from ignav.errors import IgnavError
from ignav.results import episodes, load_eval_run, pool_seeds, pooled, replay, run_config

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def eval_runs(tiny_data_dir, tmp_path_factory):
    """Two evaluate runs (online seeds 0 and 1) of the random agent beside the expert."""
    out = tmp_path_factory.mktemp("results")
    runs = []
    for seed in (0, 1):
        run = out / f"s{seed}"
        proc = run_app(
            "ignav.evaluate", "agent=random", "baselines=[expert]",
            f"episodes={tiny_data_dir}/test.json.gz", "logger=none", "progress=false",
            "num_threads=1", "video.num_episodes=0", "num_per_category=1",
            f"eval.online.seed={seed}", f"hydra.run.dir={run}", *FAST_SIM,
            cwd=ROOT, env={"IGNAV_ROOT": out},
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr[-3000:]
        runs.append(run)
    return runs


def test_a_run_reads_as_the_report_reads_it(eval_runs, tiny_data_dir):
    run = load_eval_run(eval_runs[0])
    summary = json.loads((eval_runs[0] / "summary.json").read_text())
    assert run.agents == list(summary["agents"]) == ["random", "expert"]
    assert run.results("expert") == summary["agents"]["expert"]
    assert run.episodes_file == Path(tiny_data_dir) / "test.json.gz"
    assert run.config.task_name == "evaluate" and run.config.sim.step_limits.easy == 12
    assert run_config(eval_runs[0]).eval.online.seed == 0
    with pytest.raises(IgnavError, match=r"holds agents \['random', 'expert'\]: pass agent="):
        run.results()


def test_episodes_are_the_records_of_episodes_jsonl(eval_runs):
    lines = (eval_runs[0] / "episodes.jsonl").read_text().splitlines()
    rows = episodes(eval_runs[0])
    assert rows == [json.loads(x) for x in lines] and len(rows) == 12
    expert = episodes(load_eval_run(eval_runs[0]), agent="expert")
    assert len(expert) == 6 and {r["agent"] for r in expert} == {"expert"}
    with pytest.raises(IgnavError, match="has no agent 'ours'; its agents: "):
        episodes(eval_runs[0], agent="ours")


def test_pooled_seeds_are_every_run_s_episodes(eval_runs):
    pool = pool_seeds(eval_runs, agent="random")
    assert (
        len(pool) == 12
        and [r["run"] for r in pool] == [str(eval_runs[0])] * 6 + [str(eval_runs[1])] * 6
    )
    mean, lo, hi = pooled(pool, "soft_spl")
    assert mean == pytest.approx(sum(r["soft_spl"] for r in pool) / 12) and lo <= mean <= hi
    curved = [r["success"] for r in pool if r["path_type"] == "curved"]
    assert pooled(pool, "success", "curved")[0] == pytest.approx(sum(curved) / len(curved))
    assert all(math.isnan(v) for v in pooled(pool, "success", "no such type"))
    with pytest.raises(IgnavError, match="no episodes to pool"):
        pool_seeds([])


def test_replay_sees_every_recorded_step_and_ends_where_the_run_did(eval_runs):
    seen = []

    def hook(rec, t, obs, env):
        seen.append((rec["episode_id"], rec["agent"], t, env.state.x, env.state.y))
        assert obs["rgb"].shape[-1] == 3

    records = replay(eval_runs[1], hook, agent="random")
    assert len(records) == 6 and len(seen) == sum(len(r["actions"]) for r in records)
    for rec in records:  # the start of each episode is the first point of its recorded path
        first = next(s for s in seen if s[0] == rec["episode_id"])
        assert first[2] == 0 and first[3:] == pytest.approx(rec["path"][0])
    some = replay(eval_runs[1], lambda *a: None, select=lambda r: r["difficulty"] == "easy")
    assert {r["difficulty"] for r in some} == {"easy"} and len(some) == 4


def test_replay_refuses_a_run_its_env_does_not_reproduce(eval_runs, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(eval_runs[0], run)
    rows = episodes(run)
    moved = next(i for i, r in enumerate(rows) if r["distance_to_goal"] > 0.5)
    rows[moved]["distance_to_goal"] -= 0.25
    (run / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    with pytest.raises(
        IgnavError, match=f"episode {rows[moved]['episode_id']} of .* does not replay"
    ):
        replay(run, lambda *a: None)


def test_what_is_not_a_finished_evaluate_run_is_refused(eval_runs, tmp_path):
    with pytest.raises(IgnavError, match=r"is not a folder: pass an ignav\.evaluate run folder"):
        load_eval_run(tmp_path / "missing")
    with pytest.raises(IgnavError, match="not one the report reads"):
        load_eval_run(tmp_path)
    run = tmp_path / "run"
    shutil.copytree(eval_runs[0], run)
    (run / "summary.json").unlink()
    with pytest.raises(IgnavError, match=r"interrupted or still running: no results yet"):
        load_eval_run(run)
    shutil.copy(eval_runs[0] / "summary.json", run)
    (run / "episodes.jsonl").unlink()
    with pytest.raises(IgnavError, match=r"has no episodes\.jsonl"):
        episodes(run)
