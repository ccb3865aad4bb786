"""Rollouts in the real simulator: expert and random agents, env agreement, the evaluate CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
from app_runner import run_app
from eval_fixtures import ROOT, SIM_CFG, write_gibson_episodes

from ignav.eval.rollout import ExpertAgent, RandomAgent, make_env_factory, rollout


@pytest.fixture(scope="module")
def test_episodes():
    """Two unseen test scenes x 6 categories x 2 episodes, as collect would sample them."""
    from ignav.sim.episodes import sample_episodes
    from ignav.sim.nav import NavGrid
    from ignav.sim.scenes import make_scene
    from ignav.task import DIFFICULTIES, PATH_TYPES

    eps = []
    for seed in (200000, 200001):
        scene = make_scene(seed)
        quotas = {(p, d): 2 for p in PATH_TYPES for d in DIFFICULTIES}
        eps += sample_episodes(scene, NavGrid(scene), quotas, seed=seed)
    return eps


@pytest.fixture(scope="module")
def episodes_file(test_episodes, tmp_path_factory):
    from ignav.sim.episodes import save_episodes

    path = tmp_path_factory.mktemp("eps") / "test.json.gz"
    save_episodes(path, test_episodes)
    return path


def test_expert_succeeds_on_test_episodes(test_episodes):
    res = rollout(ExpertAgent(), test_episodes, make_env_factory(SIM_CFG), batch_size=8)
    assert len(res) == len(test_episodes) == 24
    assert np.mean([r.success for r in res]) >= 0.99
    assert np.mean([r.spl for r in res]) >= 0.9
    assert all(r.called_stop for r in res)


def test_metrics_agree_with_env_info(test_episodes):
    """Results carry the env's measures of each episode's last step (not of another step or env)."""
    base = make_env_factory(SIM_CFG)
    last_info = {}

    class Spy:
        def __init__(self):
            self.env = base()

        def __getattr__(self, name):
            return getattr(self.env, name)

        def reset(self, **kw):
            return self.env.reset(**kw)

        def step(self, a):
            out = self.env.step(a)
            last_info[self.env.episode.episode_id] = out[-1]
            return out

    eps = test_episodes[:12]
    for agent in (ExpertAgent(), RandomAgent()):
        for r in rollout(agent, eps, Spy, batch_size=4, seed=3):
            info = last_info[r.episode_id]
            assert r.success == float(info["success"]), r.episode_id
            assert (r.spl, r.soft_spl) == (info["spl"], info["soft_spl"])
            assert r.distance_to_goal == info["distance_to_goal"]
            assert r.path_length == info["path_length"]
            assert r.episode_length == info["num_steps"]


def test_random_agent_batch_size_independent(test_episodes):
    make = make_env_factory(SIM_CFG)

    def run(bs):
        return [(r.actions, r.spl) for r in rollout(RandomAgent(), test_episodes, make, bs, seed=5)]

    assert run(1) == run(7)


def _evaluate(tmp_path, *args, check=True):
    base = ["logger=none", "progress=false", "num_threads=1", f"paths.log_dir={tmp_path}"]
    proc = run_app("ignav.evaluate", *base, f"hydra.run.dir={tmp_path}/run", *args, cwd=ROOT)
    if check:
        assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def test_evaluate_cli_expert_and_random(tmp_path, episodes_file):
    proc = _evaluate(
        tmp_path,
        "agent=expert",
        "baselines=[random]",
        f"episodes={episodes_file}",
        "num_per_category=1",
        "eval.online.batch_size=4",
        "video.num_episodes=2",
    )
    run = tmp_path / "run"
    md = (run / "results.md").read_text()
    assert "| expert |" in md and "| random |" in md
    assert "| expert |" in proc.stdout  # printed at the end
    rows = (run / "results.csv").read_text().splitlines()
    lines = [json.loads(x) for x in (run / "episodes.jsonl").read_text().splitlines()]
    assert len(lines) == 2 * 6
    assert {"agent", "success", "spl", "soft_spl", "nrns_success", "failure"} <= set(lines[0])
    assert {"blank_goal", "min_distance_to_goal", "wall_collisions"} <= set(lines[0])
    # header + 2 agents x (6 categories + one row per goal view present + overall)
    views = len({x["blank_goal"] for x in lines})
    assert len(rows) == 1 + 2 * (6 + views + 1)
    assert sum(",goal_view," in r for r in rows) == 2 * views
    expert = [x for x in lines if x["agent"] == "expert"]
    assert np.mean([x["success"] for x in expert]) >= 0.99
    assert len(list((run / "videos").glob("*.gif"))) == 2 * 2
    assert len(list((run / "paths").glob("*.png"))) == 2 * 2


def test_evaluate_bad_input(tmp_path, episodes_file):
    proc = _evaluate(
        tmp_path, f"ckpt_path={tmp_path}/nope.ckpt", f"episodes={episodes_file}", check=False
    )
    assert proc.returncode == 2 and proc.stderr.startswith("error: checkpoint")
    assert "Traceback" not in proc.stderr
    proc = _evaluate(tmp_path, "agent=random", f"episodes={tmp_path}/none.json.gz", check=False)
    assert proc.returncode == 2 and "error: episode file" in proc.stderr
    gibson = tmp_path / "gibson.json.gz"  # episodes of another simulator
    write_gibson_episodes(gibson)
    proc = _evaluate(tmp_path, "agent=random", f"episodes={gibson}", check=False)
    assert proc.returncode == 2 and proc.stderr.startswith("error: ") and "gridhouse" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_evaluate_multirun_sweep_table(tmp_path, episodes_file):
    proc = run_app(
        "ignav.evaluate", "-m", "logger=none", "progress=false", "num_threads=1", "agent=random",
        f"episodes={episodes_file}", "video.num_episodes=0", "eval.online.seed=0,1",
        f"hydra.sweep.dir={tmp_path}/sweep", cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    sweep = (tmp_path / "sweep" / "sweep.md").read_text()
    assert "| eval.online.seed=0 | random |" in sweep and "| eval.online.seed=1 | random |" in sweep
    assert (tmp_path / "sweep" / "0" / "results.md").exists()


def test_ablate_topk_experiment_sweeps_k_in_evaluate(tmp_path, episodes_file):
    proc = run_app(
        "ignav.evaluate", "-m", "+experiment=ablate_topk", "logger=none", "progress=false",
        "num_threads=1", "agent=random", f"episodes={episodes_file}", "num_per_category=1",
        "video.num_episodes=0", f"hydra.sweep.dir={tmp_path}/sweep", cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    sweep = (tmp_path / "sweep" / "sweep.md").read_text()
    for k in (1, 2, 3, 4):
        assert f"| eval.sampling.k={k} | random |" in sweep, sweep


def test_evaluate_logs_to_wandb_offline(tmp_path, episodes_file):
    proc = run_app(
        "ignav.evaluate", "logger=wandb", "progress=false", "agent=random",
        f"episodes={episodes_file}", "video.num_episodes=0", f"hydra.run.dir={tmp_path}/run",
        cwd=ROOT, env={"WANDB_MODE": "offline", "WANDB_SILENT": "true"},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    runs = list((tmp_path / "run" / "wandb").glob("offline-run-*"))
    assert len(runs) == 1
    assert list(runs[0].glob("files/media/table/online/*.table.json"))
