"""ignav.dagger: relabelling, β = 1 as the expert, resume after a kill, bad input, one tiny round."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

from ignav.dagger import loop
from ignav.dagger import rounds as R
from ignav.dagger.rollout import labelled_rollout
from ignav.data.expert import run_expert
from ignav.data.store import TrajectoryStore
from ignav.errors import IgnavError
from ignav.eval.checkpoints import load_checkpoint
from ignav.eval.checkpoints import resolve_checkpoint as resolve
from ignav.sim.agent import AgentState, heading_index
from ignav.sim.env import load_scene
from ignav.sim.episodes import load_episodes
from ignav.sim.explorer import relabel
from ignav.sim.nav import ShortestPathFollower
from ignav.sim.scenes import scene_config

ROOT = Path(__file__).parents[2]
CONF = str(ROOT / "conf")
SHORT = ["sim.step_limits.easy=25", "sim.step_limits.medium=30", "sim.step_limits.hard=30"]
LIMITS = {"step_limits": {"easy": 25, "medium": 30, "hard": 30}}
SAMPLING = {"k": 2, "temperature": 1.0, "stop": "sample", "context_length": None}


def _cfg(data_dir: Path, out: Path, *overrides):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose(
            "dagger",
            overrides=[
                "+experiment=dagger_smoke",
                "logger=none",
                f"data.dir={data_dir}",
                f"dagger.dir={out / 'dagger'}",
                *SHORT,
                *overrides,
            ],
        )
    # Set here, so no global HydraConfig is needed (it would leak into later tests).
    cfg.paths.output_dir = str(out / "hydra")
    return cfg


@pytest.fixture(scope="module")
def ckpt(tiny_data_dir, tmp_path_factory):
    """A one-epoch smoke policy trained on the smoke store (the round-0 checkpoint)."""
    from ignav.training import run

    out = tmp_path_factory.mktemp("round0")
    cfg = _cfg(tiny_data_dir, out)
    cfg = loop.train_config(cfg, out / "run", tiny_data_dir, None, 1)
    run(cfg)
    return out / "run"


def test_offline_accuracy_feeds_a_policy_its_step_inputs(tiny_data_dir, tmp_path):
    # A policy with per-step inputs (privileged goal pose + bump sensor) is scored offline on
    # windows that carry them, the same accuracy its own training validation measured.
    from ignav.training import run

    cfg = _cfg(tiny_data_dir, tmp_path, "model.inputs=[goal_pose,collided]")
    out = loop.train_config(cfg, tmp_path / "run", tiny_data_dir, None, 1)
    val_acc = run(out)["train_metrics"]["val/acc"]
    _, module = load_checkpoint(resolve(tmp_path / "run"))
    assert module.inputs == ["goal_pose", "collided"]
    acc = loop.offline_accuracy(cfg, str(resolve(tmp_path / "run")), tiny_data_dir, "val")
    assert acc == pytest.approx(val_acc, abs=1e-6)


def _val_episodes(data_dir: Path, n: int = 3):
    return load_episodes(data_dir / "val.json.gz")[:n]


def _rollout(ckpt, episodes, expert, beta, sim=None):
    _, module = load_checkpoint(ckpt)
    recorded = []
    results = labelled_rollout(
        module, episodes, sim, expert, beta, SAMPLING, 2, 0,
        lambda log, labels: recorded.append((log, labels)),
    )  # fmt: skip
    return results, {log["episode"].episode_id: (log, lab) for log, lab in recorded}


def test_every_visited_state_gets_the_oracles_action_from_that_state(
    ckpt, tiny_data_dir, one_torch_thread
):
    episodes = _val_episodes(tiny_data_dir)
    results, rec = _rollout(ckpt, episodes, {"kind": "oracle", "stop_radius": 0.25}, 0.0, LIMITS)
    checked = 0
    for ep in episodes:
        log, labels = rec[ep.episode_id]
        # β = 0: the policy acted at every step, and every state still has its label.
        assert not any(labels["by_expert"]) and len(labels["label"]) == len(log["action"])
        _, nav = load_scene(ep.scene_id, scene_config({}))
        for (x, y), h, label in zip(log["position"], log["heading"], labels["label"], strict=True):
            fresh = ShortestPathFollower(nav, ep.goal_position, ep.goal_heading, 0.25)
            assert label == fresh.next_action(AgentState(x, y, heading_index(h)))
            checked += 1
    assert checked == sum(r.episode_length for r in results) > len(episodes)


def test_explorer_labels_come_from_the_map_built_along_the_path(
    ckpt, tiny_data_dir, one_torch_thread
):
    episodes = _val_episodes(tiny_data_dir, 2)
    _, rec = _rollout(ckpt, episodes, {"kind": "explorer", "stop_radius": 0.25}, 0.0, LIMITS)
    for ep in episodes:
        log, labels = rec[ep.episode_id]
        scene, _ = load_scene(ep.scene_id, scene_config({}))
        states = list(zip(*np.array(log["position"]).T, log["heading"], strict=True))
        bumped = [False, *log["collided"][:-1]]  # the flag of the action before each state
        expected = relabel(scene, ep.goal_position, ep.goal_heading, states, bumped)
        assert labels["label"] == expected


def test_beta_one_reproduces_the_expert(ckpt, tiny_data_dir, one_torch_thread):
    from ignav.data.expert import make_env

    episodes = _val_episodes(tiny_data_dir)
    results, rec = _rollout(ckpt, episodes, {"kind": "oracle", "stop_radius": 0.25}, 1.0, {})
    env = make_env({"sim": {}, "image_size": 128})
    for ep, res in zip(episodes, results, strict=True):
        frames, info, _ = run_expert(env, ep, 0.0, np.random.default_rng(0))
        log, labels = rec[ep.episode_id]
        assert log["action"] == frames["action"] == labels["label"]
        assert all(labels["by_expert"]) and res.success == info["success"] == 1.0
        assert np.array_equal(np.stack(log["rgb"]), np.stack(frames["rgb"]))
        assert log["collided"] == frames["collided"]


@pytest.mark.slow
def test_a_killed_round_resumes_without_duplicating_or_losing_shards(
    tiny_data_dir, tmp_path, monkeypatch, one_torch_thread
):
    cfg = _cfg(tiny_data_dir, tmp_path, "dagger.eval_num_per_category=1")
    real, calls = loop.rollout_shard, []

    def killed_at_second_shard(task):
        calls.append(task["index"])
        if task["index"] == 1:
            raise KeyboardInterrupt  # the process dies while shard 1 is rolled out
        return real(task)

    monkeypatch.setattr(loop, "rollout_shard", killed_at_second_shard)
    with pytest.raises(KeyboardInterrupt):
        loop.run(cfg)
    root = tmp_path / "dagger"
    assert (root / "rounds/r000/round.json").is_file()  # round 0 trained and measured here
    assert R.shard_path(root, 1, 0, 2).is_dir() and not R.shard_path(root, 1, 1, 2).exists()

    calls.clear()
    monkeypatch.setattr(
        loop, "rollout_shard", lambda task: calls.append(task["index"]) or real(task)
    )
    result = loop.run(cfg)
    assert calls == [1]  # only the missing shard is rolled out again
    agg = TrajectoryStore.open(root / "data/train.zarr")
    base = TrajectoryStore.open(tiny_data_dir / "train.zarr")
    ids = agg.episodes["episode_id"].tolist()
    assert len(ids) == len(set(ids)) == base.num_episodes + 2 * 6  # 2 scenes x 6 categories
    assert sorted(p.name for p in (root / "data/train.zarr").iterdir()) == [
        "r000-expert.zarr", "r001-shard-00000-of-00002.zarr", "r001-shard-00001-of-00002.zarr",
    ]  # fmt: skip
    # The round's labels are the expert's, its prev-action inputs what was executed.
    one = TrajectoryStore.open(R.shard_path(root, 1, 0, 2))
    assert one.attrs["dagger"]["beta"] == 0.5 and one.attrs["dagger"]["expert_steps"] > 0
    assert one.num_frames == one.attrs["dagger"]["steps"]
    rows = result["rows"]
    assert [r["round"] for r in rows] == [0, 1] and rows[1]["total_frames"] == agg.num_frames
    new = [TrajectoryStore.open(R.shard_path(root, 1, i, 2)) for i in range(2)]
    blocked = sum(int(s.read_frames("collided", 0, s.num_frames).sum()) for s in new)
    assert rows[1]["collided_frames"] == blocked
    assert rows[0]["collided_frames"] == int(base.read_frames("collided", 0, base.num_frames).sum())
    assert 0 <= rows[1]["label_fit"] <= 1 and 0 <= rows[1]["agree_visited_val"] <= 1
    for name in ("dagger_rounds.csv", "dagger_rounds.md", "dagger_rounds.png"):
        assert (root / name).is_file()
    assert "| 1 | 0.5 |" in (root / "dagger_rounds.md").read_text()
    # A third run finds everything done and rolls nothing out; more rounds extend the run.
    calls.clear()
    loop.run(cfg)
    assert calls == []
    longer = _cfg(tiny_data_dir, tmp_path, "dagger.eval_num_per_category=1", "dagger.rounds=2")
    rows = loop.run(longer)["rows"]
    assert calls == [0, 1] and [r["round"] for r in rows] == [0, 1, 2]
    assert rows[2]["beta"] == 0.25 and rows[2]["total_frames"] > rows[1]["total_frames"]


def test_the_rollout_keeps_the_features_of_a_goal_fused_encoder_too():
    from types import SimpleNamespace

    from ignav.dagger.rollout import MixingAgent

    fused = lambda images, goals: images + goals  # noqa: E731  (two inputs, as a goal-fused encoder)
    learner = SimpleNamespace(encoder=fused)
    agent = MixingAgent(learner, 0.5, {"kind": "oracle"}, keep_features=True)
    out = learner.encoder(torch.ones(2, 3), torch.full((2, 3), 2.0))
    assert torch.equal(out, torch.full((2, 3), 3.0))  # the wrapped encoder still encodes ...
    assert agent._captured().tolist() == [[3.0] * 3] * 2  # ... and its features are kept
    per_image = SimpleNamespace(encoder=lambda images: images * 2)
    agent = MixingAgent(per_image, 0.5, {"kind": "oracle"}, keep_features=True)
    per_image.encoder(torch.ones(1, 2))
    assert agent._captured().tolist() == [[2.0, 2.0]]


def _submitit(tmp_path: Path):
    from omegaconf import OmegaConf

    return OmegaConf.create(
        {
            "cluster": "local", "folder": str(tmp_path / "jobs"), "timeout_min": 5,
            "cpus_per_task": 1, "mem_gb": 1, "partition": None, "slurm_additional": {},
        }
    )  # fmt: skip


def _fake_shard(task):
    if task.get("fail"):
        raise RuntimeError(f"shard {task['index']} could not load its scene")
    return {"index": task["index"], "pid": os.getpid()}


@pytest.mark.slow
def test_shards_run_as_submitit_jobs_and_a_failed_job_is_one_clear_error(tmp_path, monkeypatch):
    import cloudpickle

    # The jobs are other processes (submitit's local cluster, as slurm's would be): they get the
    # fake shard function by value, this test module being no importable module there.
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    monkeypatch.setattr(loop, "rollout_shard", _fake_shard)
    try:
        out = loop._submit_shards(_submitit(tmp_path), [{"index": 0}, {"index": 1}])
        assert [o["index"] for o in out] == [0, 1]  # in task order, each its own job's result
        assert os.getpid() not in {o["pid"] for o in out}
        assert list((tmp_path / "jobs").iterdir())  # the jobs' logs are kept there
        tasks = [{"index": 0}, {"index": 1, "fail": True}]
        with pytest.raises(IgnavError, match=r"shard job failed .*could not load.*rerun the same"):
            loop._submit_shards(_submitit(tmp_path), tasks)
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])


def test_the_submitit_launcher_without_submitit_names_the_install(
    tiny_data_dir, tmp_path, monkeypatch
):
    monkeypatch.setitem(sys.modules, "submitit", None)  # as if it were not installed
    with pytest.raises(IgnavError, match=r'pip install -e "\.\[slurm\]"'):
        loop._submit_shards(_submitit(tmp_path), [{"index": 0}])
    assert not (tmp_path / "jobs").exists()
    # A run is refused before round 0 writes anything.
    cfg = _cfg(tiny_data_dir, tmp_path, "dagger.launcher=submitit")
    with pytest.raises(IgnavError, match=r'pip install -e "\.\[slurm\]"'):
        loop.run(cfg)
    assert _nothing_written(tmp_path / "dagger")


def test_the_submitit_launcher_settings_do_not_change_the_run_fingerprint(tiny_data_dir, tmp_path):
    plain = R.run_spec(_cfg(tiny_data_dir, tmp_path), [], None)
    cluster = _cfg(tiny_data_dir, tmp_path, "dagger.launcher=submitit", "dagger.submitit.mem_gb=64")
    assert R.run_spec(cluster, [], None) == plain  # a run moved to a cluster resumes there


@pytest.mark.slow
def test_a_round_trains_an_end_to_end_encoder_from_the_frames(
    tiny_data_dir, tmp_path, one_torch_thread
):
    e2e = [
        "encoder=fused_cnn", "encoder.trainable=true", "encoder.image_size=32",
        "datamodule.source=images", "datamodule.image_size=32", "dagger.num_shards=1",
        "dagger.eval_num_per_category=1",
    ]  # fmt: skip
    rows = loop.run(_cfg(tiny_data_dir, tmp_path, *e2e))["rows"]
    assert [r["round"] for r in rows] == [0, 1] and rows[1]["total_frames"] > rows[0][
        "total_frames"
    ]
    shard = R.shard_path(tmp_path / "dagger", 1, 0, 1)
    assert not (shard / "features").exists()  # its encoder changes every round: frames only
    ckpt = json.loads((tmp_path / "dagger/rounds/r001/round.json").read_text())["ckpt"]
    _, module = load_checkpoint(resolve(ckpt), "cpu")
    _, first = load_checkpoint(resolve(rows[0]["ckpt"]), "cpu")
    w1, w0 = module.encoder.model[0].weight, first.encoder.model[0].weight
    assert module.encoder.trainable and not torch.equal(w1, w0)  # the encoder trained in round 1
    assert 0 <= rows[1]["label_fit"] <= 1 and 0 <= rows[1]["acc_expert_val"] <= 1


def _nothing_written(path: Path) -> bool:
    return not path.exists()


def test_a_checkpoint_of_another_encoder_is_refused(ckpt, tiny_data_dir, tmp_path):
    data = torch.load(ckpt / "checkpoints/last.ckpt", weights_only=False)
    data["hyper_parameters"]["encoder"]["seed"] = 1  # other random weights: another feature key
    other = tmp_path / "other.ckpt"
    torch.save(data, other)
    cfg = _cfg(tiny_data_dir, tmp_path, f"dagger.round0_ckpt={other}")
    with pytest.raises(IgnavError, match=r"was trained on features 'tiny\.rand-s1"):
        loop.run(cfg)
    assert _nothing_written(tmp_path / "dagger")


def test_a_round0_checkpoint_of_another_model_is_refused_before_any_rollout(
    ckpt, tiny_data_dir, tmp_path
):
    # The smoke policy has no per-step inputs; a run configured with the bump sensor would only
    # find out when round 1 fine-tunes it, after rolling the round out.
    cfg = _cfg(tiny_data_dir, tmp_path, f"dagger.round0_ckpt={ckpt}", "model.inputs=[collided]")
    with pytest.raises(IgnavError, match=r"round0_ckpt=.* does not fit the configured model.*"
                       r"model\.\* settings of its run"):  # fmt: skip
        loop.run(cfg)
    assert _nothing_written(tmp_path / "dagger")
    scratch = _cfg(
        tiny_data_dir, tmp_path, f"dagger.round0_ckpt={ckpt}", "model.inputs=[collided]",
        "dagger.train_mode=scratch",
    )  # fmt: skip
    assert loop._plan(scratch)["ckpt"] is not None  # from scratch, round 1 trains its own model


def test_a_run_folder_of_another_configuration_is_refused(ckpt, tiny_data_dir, tmp_path):
    first = loop._plan(_cfg(tiny_data_dir, tmp_path, f"dagger.round0_ckpt={ckpt}"))
    R.write_marker(first["root"], first["spec"])
    before = sorted(p.name for p in first["root"].rglob("*"))
    cfg = _cfg(tiny_data_dir, tmp_path, f"dagger.round0_ckpt={ckpt}", "dagger.beta.decay=0.25")
    with pytest.raises(
        IgnavError, match=r"different configuration.*dagger\.beta\.decay: 0\.5 there"
    ):
        loop.run(cfg)
    assert sorted(p.name for p in first["root"].rglob("*")) == before


def test_a_longer_beta_schedule_extends_a_run_and_a_changed_one_is_refused(
    ckpt, tiny_data_dir, tmp_path
):
    def plan(schedule, rounds):
        return loop._plan(
            _cfg(
                tiny_data_dir, tmp_path, f"dagger.round0_ckpt={ckpt}",
                f"dagger.beta.schedule={schedule}", f"dagger.rounds={rounds}",
            )
        )  # fmt: skip

    first = plan("[0.5,0.25]", 2)
    assert not first["resume"]
    R.write_marker(first["root"], first["spec"])
    longer = plan("[0.5,0.25,0]", 3)  # the rounds run so far keep their β: resumed
    assert longer["resume"] and longer["betas"] == [0.5, 0.25, 0.0]
    assert R.schedule_change(R.saved_spec(first["root"]), longer["spec"]) == "longer"
    assert plan("[0.5]", 1)["resume"]  # a prefix of the saved schedule
    with pytest.raises(IgnavError, match=r"different configuration.*dagger\.beta\.schedule"):
        plan("[0.5,0.3,0]", 3)  # round 2 would change its β
    with pytest.raises(IgnavError, match=r"dagger\.beta\.schedule.*dagger\.num_shards: 2 there"):
        loop._plan(
            _cfg(
                tiny_data_dir, tmp_path, f"dagger.round0_ckpt={ckpt}",
                "dagger.beta.schedule=[0.5,0.25,0]", "dagger.rounds=3", "dagger.num_shards=1",
            )
        )  # fmt: skip


def test_beta_schedule_outside_zero_one_is_refused():
    from omegaconf import OmegaConf

    assert R.beta_schedule(OmegaConf.create({"start": 1.0, "decay": 0.5}), 3) == [0.5, 0.25, 0.125]
    with pytest.raises(IgnavError, match=r"β_2=1\.2 outside"):
        R.beta_schedule(OmegaConf.create({"schedule": [0.5, 1.2]}), 2)


def test_bad_beta_is_one_error_line_and_writes_nothing(tmp_path):
    from ignav.config_schema import validate_app

    with pytest.raises(IgnavError, match=r"dagger.beta.start=1.5 is not valid"):
        validate_app(_cfg(tmp_path, tmp_path, "dagger.beta.start=1.5"), "dagger")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = tmp_path / "d"
    proc = subprocess.run(
        [sys.executable, "-m", "ignav.dagger", "dagger.beta.schedule=[0.5,2]",
         f"dagger.dir={out}", f"hydra.run.dir={tmp_path / 'h'}"],
        capture_output=True, text=True, cwd=ROOT, env=env, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert lines[-1].startswith("error: dagger.beta.schedule=") and "Traceback" not in proc.stderr
    assert "[0, 1]" in lines[-1] and not out.exists()


def test_round_shards_open_beside_the_expert_store_as_one_dataset(tiny_data_dir, tmp_path):
    """Each shard group is checked on its own: a missing shard of a round is named."""
    agg = tmp_path / "train.zarr"
    R.link(tiny_data_dir / "train.zarr", agg / "r000-expert.zarr")
    TrajectoryStore.open(agg)  # the expert store alone
    meta = json.loads((tiny_data_dir / "train.zarr/zarr.json").read_text())
    fake = agg / "r001-shard-00001-of-00002.zarr"
    import shutil

    shutil.copytree(tiny_data_dir / "train.zarr", fake)
    meta["attributes"]["shard"] = {"index": 1, "count": 2, "group": "dagger-r001"}
    (fake / "zarr.json").write_text(json.dumps(meta))
    with pytest.raises(IgnavError, match=r"has shards \[1\] of 2; missing \[0\]"):
        TrajectoryStore.open(agg)


def test_init_weights_fine_tunes_from_a_checkpoint_and_refuses_another_model(ckpt, tmp_path):
    from ignav.training import init_weights
    from ignav.utils.instantiate import instantiate

    cfg = _cfg(tmp_path, tmp_path)
    model = instantiate(cfg.model)
    init_weights(model, ckpt)
    saved = torch.load(ckpt / "checkpoints/last.ckpt", weights_only=False)["state_dict"]
    best = torch.load(resolve(ckpt), weights_only=False)["state_dict"]
    assert all(torch.equal(model.state_dict()[k], best[k]) for k in saved)
    other = instantiate(_cfg(tmp_path, tmp_path, "model=transformer_small").model)
    with pytest.raises(IgnavError, match="does not fit the configured model"):
        init_weights(other, ckpt)


def test_every_round_is_tested_at_each_k_and_a_rerun_rolls_nothing_out(
    ckpt, tiny_data_dir, tmp_path, monkeypatch, one_torch_thread
):
    def cfg(*more):
        return _cfg(tiny_data_dir, tmp_path, f"dagger.round0_ckpt={ckpt}", *more)

    assert loop._plan(cfg("dagger.rounds=2", "dagger.test_rounds=all"))["test_rounds"] == [0, 1, 2]
    assert loop._plan(cfg("dagger.rounds=2", "dagger.test_rounds=last"))["test_rounds"] == [2]
    assert loop._plan(cfg("dagger.rounds=2"))["test_rounds"] == []  # off by default
    assert loop._plan(cfg("eval.sampling.k=3", "dagger.test_rounds=all"))["test_ks"] == [3]

    from ignav.eval import online

    real, real_eval, calls = loop.labelled_rollout, online.evaluate, []

    def counted(module, episodes, sim, expert, beta, sampling, *rest, **kw):
        calls.append(("val", len(episodes), sampling["k"]))
        return real(module, episodes, sim, expert, beta, sampling, *rest, **kw)

    def evaluated(test_cfg, out):
        calls.append(("test", test_cfg.episodes, test_cfg.eval.sampling.k))
        return real_eval(test_cfg, out)

    monkeypatch.setattr(loop, "labelled_rollout", counted)
    monkeypatch.setattr(online, "evaluate", evaluated)
    run = cfg("dagger.rounds=0", "dagger.test_rounds=all", "dagger.test_ks=[1,2]")
    result = loop.run(run)
    tests = load_episodes(tiny_data_dir / "test.json.gz")
    val = load_episodes(tiny_data_dir / "val.json.gz")
    test_file = str(tiny_data_dir / "test.json.gz")
    # val (labelled by the expert), then ignav.evaluate's rollouts on test at k = 1, 2
    assert calls == [("val", len(val), 2), ("test", test_file, 1), ("test", test_file, 2)]
    root = tmp_path / "dagger"
    for k in (1, 2):
        summary = json.loads((root / f"rounds/r000/test_k{k}/dagger_test.json").read_text())
        assert summary["k"] == k and summary["n"] == len(tests) and summary["round"] == 0
        written = json.loads((root / f"rounds/r000/test_k{k}/summary.json").read_text())
        assert written["sampling"]["k"] == k and written["episodes_file"].endswith("test.json.gz")
    assert [(t["round"], t["k"]) for t in result["test"]] == [(0, 1), (0, 2)]
    table = (root / "dagger_test_rounds.md").read_text()
    assert "| 0 | 1 | " in table and "| 0 | 2 | " in table
    assert (root / "dagger_test_rounds.png").is_file()
    with open(root / "dagger_test_rounds.csv") as f:
        assert len(f.read().splitlines()) == 3  # header + (round 0, k 1) + (round 0, k 2)
    calls.clear()
    loop.run(run)  # everything done: nothing rolled out again, the table rewritten the same
    assert calls == [] and (root / "dagger_test_rounds.md").read_text() == table


def test_testing_without_test_episodes_is_refused_before_anything_is_written(
    ckpt, tiny_data_dir, tmp_path
):
    from ignav.config_schema import validate_app

    missing = tmp_path / "nowhere/test.json.gz"
    cfg = _cfg(
        tiny_data_dir, tmp_path, f"dagger.round0_ckpt={ckpt}", "dagger.test_rounds=all",
        f"dagger.test_episodes={missing}",
    )  # fmt: skip
    with pytest.raises(IgnavError, match=r"dagger.test_rounds=all: no test episodes at .*nowhere"):
        loop.run(cfg)
    assert _nothing_written(tmp_path / "dagger")
    for bad, match in (
        ("dagger.test_ks=[0,2]", r"dagger.test_ks=\[0, 2\] is not valid.*integers >= 1"),
        ("dagger.test_rounds=first", r"dagger.test_rounds=first is not valid.*none \| last \| all"),
    ):
        with pytest.raises(IgnavError, match=match):
            validate_app(_cfg(tmp_path, tmp_path, bad), "dagger")
