"""The DAgger loop: check everything, then per round roll out, label, cache features, train, measure.

Round 0 is the expert store: with `dagger.round0_ckpt` its policy is that checkpoint, otherwise
round 0 trains one on the store with ignav.train's machinery (`ignav.training.run`, as every round
does). Round r >= 1 rolls out round r-1's policy on fresh train-scene episodes (ignav.dagger.rollout;
its shards in parallel with joblib, or as submitit jobs on a cluster with `dagger.launcher=submitit`;
each shard caches the learner's own features of its new frames, the configured encoder's, and
ignav.features completes any shard that lacks them; an end-to-end encoder,
`datamodule.source=images`, trains from the frames and caches none), trains on the aggregate
(`dagger.train_mode`: `finetune` from round r-1's checkpoint for `dagger.epochs_per_round` epochs,
or `scratch` for trainer.max_epochs), and measures the round's policy: online on the val split
with the expert labelling the states it visits, offline on the val expert states and on the
round's own labels. Each finished round writes its row
(`round.json`, last) and the table is rewritten (ignav.dagger.table). After the rounds,
`dagger.test_rounds` (none | last | all) rolls those rounds' policies out on the test episodes at
each of `dagger.test_ks`, into `rounds/rNNN/test_kK/` and `dagger_test_rounds.{csv,md,png}`.

Resume: rerunning the same command continues where a killed run stopped: finished rounds are
skipped, finished shards of the current round are kept (each is written atomically and carries the
run's fingerprint), features resume per shard, and an interrupted training of a round restarts.
Everything that can be wrong with the input is checked before anything is written.
"""

from __future__ import annotations

import copy
import json
import logging
import math
import shutil
import time
from pathlib import Path

from omegaconf import DictConfig, OmegaConf, open_dict

from ignav.dagger import rounds as R
from ignav.dagger.rollout import Tally, labelled_rollout, rollout_shard, shard_done, shard_seed
from ignav.dagger.table import failure_counts, read_rows, write_table, write_test_table
from ignav.data.features_cache import feature_keys, features_command
from ignav.data.store import TrajectoryStore
from ignav.errors import IgnavError
from ignav.io import atomic_file

log = logging.getLogger(__name__)


# ---------------------------------------------------------------------------- checks
def _plan(cfg: DictConfig) -> dict:
    """Every input checked, nothing written: the plan the loop runs (IgnavError on bad input)."""
    from ignav.eval.checkpoints import load_checkpoint, resolve_checkpoint
    from ignav.utils.instantiate import instantiate

    d = cfg.dagger
    rounds = int(d.rounds)
    betas = R.beta_schedule(d.beta, rounds)
    if d.train_mode not in ("finetune", "scratch"):
        raise IgnavError(f"dagger.train_mode={d.train_mode!r}: choose finetune or scratch")
    if d.get("launcher", "joblib") == "submitit":
        _submitit()  # refused here, before round 0 writes anything, when it is not installed
    base_dir = Path(cfg.data.dir)
    store_path = Path(d.store) if d.get("store") else base_dir / "train.zarr"
    store = TrajectoryStore.open(store_path, image_size=cfg.data.image_size)
    if store.attrs.get("split", "train") != "train":
        raise IgnavError(
            f"dagger.store={store_path} is a {store.attrs['split']} store; give the train split"
        )
    for split in ("val",):
        if not (base_dir / f"{split}.zarr").exists():
            raise IgnavError(
                f"no {split} store at {base_dir / f'{split}.zarr'}; DAgger trains with it and "
                f"evaluates on {split}.json.gz: build it with `python -m ignav.collect "
                f"data={cfg.data.name} split={split}`"
            )
    episodes_file = Path(d.eval_episodes) if d.get("eval_episodes") else base_dir / "val.json.gz"
    if not episodes_file.is_file():
        raise IgnavError(
            f"no val episodes at {episodes_file}; build the val split with ignav.collect"
        )
    test_rounds = _test_rounds(d.get("test_rounds", "none"), rounds)
    test_file = Path(d.test_episodes) if d.get("test_episodes") else base_dir / "test.json.gz"
    if test_rounds and not test_file.is_file():
        raise IgnavError(
            f"dagger.test_rounds={d.test_rounds}: no test episodes at {test_file}; build the test "
            f"split with `python -m ignav.collect data={cfg.data.name} split=test` or set "
            "dagger.test_episodes"
        )
    encoder = instantiate(cfg.encoder)
    # An end-to-end encoder (datamodule.source=images) trains from the stores' frames: no cached
    # features are needed, and none are cached for the rounds' shards.
    images = cfg.datamodule.get("source", "features") == "images"
    have = feature_keys(store)
    ckpt = d.get("round0_ckpt")
    ckpt_file = None
    if ckpt:
        ckpt_file = resolve_checkpoint(ckpt)
        _, module = load_checkpoint(ckpt_file, "cpu")
        key = module.encoder.key
        if key not in have and not images:
            raise IgnavError(
                f"dagger.round0_ckpt={ckpt} was trained on features {key!r} but the store "
                f"{store_path} holds {have or 'none'}; use a checkpoint trained on this store's "
                "features, or cache them with "
                f"`{features_command(store, key)}` (plus that checkpoint's encoder.* settings)"
            )
        if key != encoder.key:
            raise IgnavError(
                f"dagger.round0_ckpt={ckpt} was trained on features {key!r} but the configured "
                f"encoder gives {encoder.key!r}; set the checkpoint's encoder (its run's "
                "config.yaml) or another dagger.round0_ckpt"
            )
        if rounds and d.train_mode == "finetune":  # round 1 fine-tunes these weights
            _check_fits(cfg.model, ckpt)
    elif encoder.key not in have and not images:
        raise IgnavError(
            f"features {encoder.key!r} are not cached in {store_path} (cached: {have or 'none'}); "
            f"build them with `{features_command(store, encoder.key)}`"
        )
    # Training validates on val's features; the offline test (if asked for) reads test's.
    for split in () if images else ("val", "test") if d.get("offline_test") else ("val",):
        p = base_dir / f"{split}.zarr"
        if p.exists() and encoder.key not in feature_keys(TrajectoryStore.open(p)):
            raise IgnavError(
                f"features {encoder.key!r} are not cached in {p}; build them with "
                f"`python -m ignav.features data={cfg.data.name} split={split}`"
            )
    sim, stored = OmegaConf.to_container(cfg.sim, resolve=True), store.attrs.get("sim") or {}
    differ = sorted(k for k in set(sim) | set(stored) if k in stored and sim.get(k) != stored[k])
    if differ:
        # Allowed (e.g. other step limits for the learner), but the rounds then differ from round 0.
        log.warning(
            "sim settings differ from the expert store's (%s): the rounds' rollouts use the "
            "configured ones",
            ", ".join(f"sim.{k}={sim.get(k)!r} (store: {stored[k]!r})" for k in differ),
        )
    expert = dict(store.attrs.get("expert") or {"kind": "oracle", "stop_radius": 0.25})
    if d.get("expert"):
        from ignav.sim.experts import expert_spec

        expert = expert_spec({**expert, **OmegaConf.to_container(d.expert, resolve=True)})
    scenes = cfg.data.scenes.train
    seeds = [int(scenes.seed_start) + i for i in range(int(scenes.count))]
    if d.get("num_scenes"):
        seeds = seeds[: int(d.num_scenes)]
    quota = int(d.episodes_per_category or cfg.data.episodes_per_category.train)
    shards = int(d.num_shards)
    if not 1 <= shards <= len(seeds):
        raise IgnavError(
            f"dagger.num_shards={shards}: need 1..{len(seeds)} (one shard holds whole scenes)"
        )
    specs = [
        R.run_spec(cfg, R.base_fingerprints(store), str(ckpt_file) if ckpt_file else None, legacy)
        for legacy in (False, True)
    ]
    for spec in specs:
        # Not the β list itself: it grows with dagger.rounds (its settings are in spec["dagger"]).
        spec["rollout"] = {"scene_seeds": seeds, "quota": quota, "expert": expert}
    root = Path(d.dir)
    kept = R.check_marker(root, *specs)
    resume, spec = kept is not None, kept or specs[0]
    return {
        "root": root, "rounds": rounds, "betas": betas, "base_dir": base_dir,
        "store_path": store_path, "store": store, "encoder": encoder, "ckpt": ckpt_file,
        "images": images,
        "expert": expert, "seeds": seeds, "quota": quota, "shards": shards, "spec": spec,
        "fingerprint": R.fingerprint_of(spec), "resume": resume, "episodes_file": episodes_file,
        "test_rounds": test_rounds, "test_file": test_file, "test_ks": _test_ks(cfg),
    }  # fmt: skip


def _check_fits(model_cfg: DictConfig, ckpt: str) -> None:
    """Refuse a round-0 checkpoint that the configured model cannot load (other model.* settings,
    e.g. model.inputs), before round 1 has rolled anything out."""
    from ignav.training import init_weights
    from ignav.utils.instantiate import instantiate

    fix = "the rounds fine-tune it: give the model.* settings of its run (its config.yaml)"
    init_weights(instantiate(model_cfg), ckpt, key="dagger.round0_ckpt", fix=fix)


def _test_rounds(which: str, rounds: int) -> list[int]:
    """The rounds whose policies are also rolled out on the test episodes (the schema checks
    `which`: none | last | all)."""
    return {"none": [], "last": [rounds], "all": list(range(rounds + 1))}[which]


def _test_ks(cfg: DictConfig) -> list[int]:
    """The top-k values of the test rollouts (null: eval.sampling.k)."""
    ks = cfg.dagger.get("test_ks")
    return [int(cfg.eval.sampling.k)] if ks is None else [int(k) for k in ks]


# ---------------------------------------------------------------------------- the loop
def run(cfg: DictConfig) -> dict:
    """Run (or resume) the configured DAgger rounds; returns the rows and the table files."""
    plan = _plan(cfg)
    root = plan["root"]
    if plan["resume"]:
        print(f"ignav.dagger: resuming {root}")
        if R.schedule_change(R.saved_spec(root), plan["spec"]) == "longer":
            R.write_marker(root, plan["spec"])  # the extended β schedule
    else:
        R.write_marker(root, plan["spec"])
    R.link_base(root, plan["base_dir"], plan["store_path"])
    prev_ckpt = None
    files = {}
    for r in range(plan["rounds"] + 1):
        done = R.round_dir(root, r) / "round.json"
        if done.is_file():
            prev_ckpt = R.moved_path(root, json.loads(done.read_text())["ckpt"])
            if r == 0 and plan["ckpt"]:
                prev_ckpt = str(plan["ckpt"])  # as configured (the fingerprint checked it)
            continue
        row = _round(cfg, plan, r, prev_ckpt)
        with atomic_file(done) as tmp:
            tmp.write_text(json.dumps(row, indent=1))
        prev_ckpt = row["ckpt"]
        files = write_table(root, read_rows(R.layout(root)["rounds"]))
        print(_row_line(row))
    rows = read_rows(R.layout(root)["rounds"])
    files = write_table(root, rows)
    result = {"rows": rows, "files": files, "dir": root}
    if plan["test_rounds"]:
        ckpts = {r["round"]: R.moved_path(root, r["ckpt"]) for r in rows}
        if plan["ckpt"]:
            ckpts[0] = str(plan["ckpt"])
        tests = _test(cfg, plan, ckpts)
        result["test"] = tests
        result["files"].update(write_test_table(root, tests))
    print(f"ignav.dagger: table {files.get('md')}")
    return result


def _row_line(row: dict) -> str:
    def pct(x):
        return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.1f}%"

    return (
        f"round {row['round']} (β={row['beta']:.3g}, {row['total_frames']} frames): val Success "
        f"{pct(row['val_success'])}, SPL {pct(row['val_spl'])}, agreement on visited "
        f"{pct(row['agree_visited_val'])} vs expert states {pct(row['acc_expert_val'])}, label "
        f"fit {pct(row['label_fit'])}; {row['round_s']:.0f} s"
    )


def _round(cfg, plan, r: int, prev_ckpt: str | None) -> dict:
    root = plan["root"]
    t0 = time.perf_counter()
    row: dict = {"round": r, "beta": 1.0 if r == 0 else plan["betas"][r - 1]}
    stats = []
    if r > 0:
        t = time.perf_counter()
        stats = _roll_round(cfg, plan, r, prev_ckpt)
        row["rollout_s"] = time.perf_counter() - t
        t = time.perf_counter()
        if not plan["images"]:
            _cache_features(plan, r)
        row["features_s"] = time.perf_counter() - t
    view = R.link_round_view(root, r)
    t = time.perf_counter()
    if r == 0 and plan["ckpt"]:
        ckpt = str(plan["ckpt"])
    else:
        init = prev_ckpt if (r > 0 and cfg.dagger.train_mode == "finetune") else None
        epochs = int(cfg.dagger.epochs_per_round) if init else int(cfg.trainer.max_epochs)
        ckpt = _train(cfg, root, r, init, epochs)
    row["train_s"] = time.perf_counter() - t
    row["ckpt"] = ckpt
    train = TrajectoryStore.open(R.layout(root)["train"])
    own = TrajectoryStore.open(view / "train.zarr")
    row["episodes"] = own.num_episodes
    row["frames"] = own.num_frames
    # Blocked moves among the round's own frames (the expert store's: none for the oracle).
    row["collided_frames"] = int(own.read_frames("collided", 0, own.num_frames).sum())
    row["total_frames"] = train.num_frames
    if stats:
        steps = sum(s["steps"] for s in stats)
        row["expert_share"] = sum(s["expert_steps"] for s in stats) / max(steps, 1)
        row["agree_rollout"] = sum(s["agree"] for s in stats) / max(steps, 1)
        row["rollout_success"] = sum(s["successes"] for s in stats) / max(row["episodes"], 1)
    t = time.perf_counter()
    row["label_fit"] = offline_accuracy(cfg, ckpt, view, "train")
    row["acc_expert_val"] = offline_accuracy(cfg, ckpt, view, "val")
    row.update(_evaluate(cfg, plan, ckpt, plan["episodes_file"], R.round_dir(root, r) / "eval"))
    row["eval_s"] = time.perf_counter() - t
    row["round_s"] = time.perf_counter() - t0
    return row


def _roll_round(cfg, plan, r: int, ckpt: str) -> list[dict]:
    """Round r's shards: those not yet written are rolled out (in parallel with joblib)."""
    root, count = plan["root"], plan["shards"]
    attrs = {
        "data_name": str(cfg.data.name),
        "split": "train",
        "command": f"python -m ignav.dagger dagger.dir={root} (round {r})",
        "fingerprint": f"{plan['fingerprint']}-r{r}",
        "seed": int(cfg.data.seed),
        "sim": OmegaConf.to_container(cfg.sim, resolve=True),
        "expert": plan["expert"],
    }
    sampling = {
        "k": int(cfg.eval.sampling.k),
        "temperature": float(cfg.eval.sampling.temperature),
        "stop": str(cfg.eval.stop),
        "context_length": cfg.eval.online.get("context_length"),
    }
    tasks, stats = [], []
    for i, seeds in enumerate(R.shard_scenes(plan["seeds"], count)):
        out = R.shard_path(root, r, i, count)
        if shard_done(out, attrs["fingerprint"]):
            stats.append(dict(TrajectoryStore.open(out).attrs["dagger"]))
            continue
        tasks.append(
            {
                "round": r, "beta": plan["betas"][r - 1], "index": i, "count": count,
                "scene_seeds": seeds, "quota": plan["quota"], "data_seed": int(cfg.data.seed),
                "image_size": int(cfg.data.image_size), "sim": attrs["sim"],
                "expert": plan["expert"], "sampling": sampling,
                "batch_size": int(cfg.dagger.batch_size), "seed": shard_seed(int(cfg.seed), r),
                "ckpt": ckpt, "out": str(out), "attrs": attrs,
                "torch_threads": int(cfg.get("torch_threads") or 1),
            }
        )  # fmt: skip
    if stats:
        print(f"round {r}: {len(stats)} of {count} shards already rolled out")
    if tasks and cfg.dagger.get("launcher", "joblib") == "submitit":
        return stats + _submit_shards(cfg.dagger.submitit, tasks)
    workers = min(int(cfg.dagger.workers), len(tasks)) if tasks else 1
    if workers <= 1:
        new = [rollout_shard(t) for t in tasks]
    else:
        from joblib import Parallel, delayed

        new = Parallel(n_jobs=workers, backend="loky")(delayed(rollout_shard)(t) for t in tasks)
    return stats + list(new)


def _submitit():
    """The submitit module, or the IgnavError that says how to install it."""
    try:
        import submitit
    except ImportError:
        raise IgnavError(
            'dagger.launcher=submitit needs submitit: pip install -e ".[slurm]" (or use '
            "dagger.launcher=joblib)"
        ) from None
    return submitit


def _submit_shards(scfg, tasks: list[dict]) -> list[dict]:
    """One submitit job per shard (slurm on a cluster); waits for all and returns their stats.

    A shard's store is written atomically by its job, so a failed or cancelled job leaves nothing
    half-written: rerunning the command submits only the shards that are still missing.
    """
    submitit = _submitit()
    params = {"timeout_min": int(scfg.timeout_min), "cpus_per_task": int(scfg.cpus_per_task)}
    params["mem_gb"] = int(scfg.mem_gb)
    if scfg.get("partition"):
        params["slurm_partition"] = str(scfg.partition)
    for key, value in (scfg.get("slurm_additional") or {}).items():
        params[f"slurm_{key}"] = value
    executor = submitit.AutoExecutor(folder=str(scfg.folder), cluster=scfg.get("cluster"))
    executor.update_parameters(name="ignav-dagger-shard", **params)
    jobs = [executor.submit(rollout_shard, task) for task in tasks]
    print(f"submitted {len(jobs)} shard jobs ({executor.cluster}): {[j.job_id for j in jobs]}")
    try:
        return [job.result() for job in jobs]
    except Exception as err:  # a job's own exception comes back wrapped by submitit
        # Its message holds the job's traceback: name the job's own error (the last "...: ..."
        # line of the traceback that is not a log-file line).
        lines = [ln.strip() for ln in str(err).splitlines() if ln.strip()]
        cause = [ln for ln in lines if ("Error" in ln or "Exception" in ln) and ": " in ln]
        raise IgnavError(
            f"a DAgger shard job failed ({cause[-1] if cause else type(err).__name__}); its log is "
            f"under {scfg.folder}; rerun the same command to resubmit the missing shards"
        ) from None


def _cache_features(plan, r: int) -> None:
    """The configured encoder's features for round r's new shards (resumable per shard)."""
    from ignav.data.featurize import build_features

    root = plan["root"]
    for i in range(plan["shards"]):
        build_features(R.shard_path(root, r, i, plan["shards"]), plan["encoder"], progress=False)


def train_config(cfg, out_dir: Path, data_dir: Path, init: str | None, epochs: int) -> DictConfig:
    """The ignav.train config of one round: the DAgger config's groups on the aggregate."""
    tcfg = copy.deepcopy(cfg)
    with open_dict(tcfg):
        tcfg.paths.output_dir = str(out_dir)
        tcfg.datamodule.dir = str(data_dir)
        tcfg.build_data = False
        tcfg.test = bool(cfg.dagger.get("offline_test", False))
        tcfg.train = True
        tcfg.ckpt_path = None
        tcfg.resume_ckpt = None
        tcfg.init_weights = init
        tcfg.trainer.max_epochs = int(epochs)
        tcfg.task_name = "dagger"
    return tcfg


def _train(cfg, root: Path, r: int, init: str | None, epochs: int) -> str:
    """Train round r's policy with ignav.training.run; returns its checkpoint (best val/acc, else last)."""
    from ignav.eval.checkpoints import resolve_checkpoint
    from ignav.training import run as train_run

    out = R.round_dir(root, r) / "train"
    marker = out / "done.json"
    if marker.is_file():
        return R.moved_path(root, json.loads(marker.read_text())["ckpt"])
    if out.exists():
        shutil.rmtree(out)  # an interrupted training of this round restarts
    result = train_run(train_config(cfg, out, R.layout(root)["data"], init, epochs))
    ckpt = str(resolve_checkpoint(out))
    metrics = {k: v for k, v in (result.get("train_metrics") or {}).items()}
    with atomic_file(marker) as tmp:
        tmp.write_text(json.dumps({"ckpt": ckpt, "init": init, "epochs": epochs, **metrics}))
    return ckpt


# ---------------------------------------------------------------------------- measures
def offline_accuracy(cfg, ckpt: str, data_dir: Path, split: str) -> float:
    """Arg-max accuracy of a checkpoint on a split's labels (non-overlapping windows)."""
    from ignav.eval.checkpoints import load_checkpoint, module_datamodule
    from ignav.eval.predictions import split_predictions

    _, module = load_checkpoint(ckpt, "cpu")
    ds, _, preds = split_predictions(module, module_datamodule(module, data_dir), split)
    covered = preds >= 0
    if not covered.any():
        return float("nan")
    return float((preds[covered] == ds.labels.numpy()[covered]).mean())


def _sampling(cfg) -> dict:
    return {
        "k": int(cfg.eval.sampling.k),
        "temperature": float(cfg.eval.sampling.temperature),
        "stop": str(cfg.eval.stop),
        "context_length": cfg.eval.online.get("context_length"),
    }


def _online(cfg, plan, ckpt: str, episodes_file: Path, out: Path, num_per_category):
    """The val rollouts of a checkpoint, the expert labelling every visited state."""
    from ignav.eval.checkpoints import load_checkpoint
    from ignav.eval.episodes import load_eval_episodes
    from ignav.eval.tables import summarize, write_results

    seed = int(cfg.eval.online.seed)
    episodes = load_eval_episodes(episodes_file, num_per_category, seed, cfg.sim)
    _, module = load_checkpoint(ckpt, "cpu")
    tally = Tally()
    sampling = _sampling(cfg)
    t0 = time.perf_counter()
    results = labelled_rollout(
        module, episodes, cfg.sim, plan["expert"], 0.0, sampling,
        int(cfg.eval.online.batch_size), seed, lambda log, labels: tally.add(labels),
        keep_rgb=False,
    )  # fmt: skip
    label = f"dagger-{out.parent.name}" if out.name == "eval" else "dagger"
    rows = summarize(results, int(cfg.eval.online.bootstrap_resamples), seed)
    extra = {
        "agents_spec": [{"label": label, "kind": "learned", "checkpoint": ckpt}],
        "episodes_file": str(episodes_file),
        "num_episodes": len(episodes),
        "sampling": {"k": sampling["k"], "temperature": sampling["temperature"]},
        "stop": str(cfg.eval.stop),
        "seed": seed,
        "batch_size": int(cfg.eval.online.batch_size),
        "agent_wall_s": {label: time.perf_counter() - t0},
        "expert_agreement_on_visited": tally.agreement,
    }
    records = [{"agent": label, **r.to_json()} for r in results]
    write_results(out, {label: rows}, records, extra)
    return rows[-1], tally


def _evaluate(cfg, plan, ckpt: str, episodes_file: Path, out: Path) -> dict:
    overall, tally = _online(
        cfg, plan, ckpt, episodes_file, out, cfg.dagger.get("eval_num_per_category")
    )
    return {
        "val_success": overall["success"],
        "val_success_ci_low": overall["success_ci_low"],
        "val_success_ci_high": overall["success_ci_high"],
        "val_spl": overall["spl"],
        "val_episodes": overall["n"],
        **failure_counts(overall),
        "agree_visited_val": tally.agreement,
    }


def _test(cfg, plan, ckpts: dict[int, str]) -> list[dict]:
    """Each asked-for round's policy on the test episodes at each k, into rounds/rNNN/test_kK/
    (a finished one is read back, so an interrupted test phase resumes). The rollouts are
    `ignav.evaluate`'s (no expert labelling): the same numbers as evaluating the round's
    checkpoint there with `eval.sampling.k=K episodes=<test episodes>`."""
    from ignav.eval import online

    rows = []
    for r in plan["test_rounds"]:
        for k in plan["test_ks"]:
            out = R.round_dir(plan["root"], r) / f"test_k{k}"
            summary_file = out / "dagger_test.json"
            if not summary_file.is_file():
                test_cfg = copy.deepcopy(cfg)
                settings = {
                    "ckpts": {f"round{r}": ckpts[r]}, "baselines": [],
                    "episodes": str(plan["test_file"]), "num_per_category": None,
                    "video": {"num_episodes": 0}, "eval": {"sampling": {"k": k}},
                }  # fmt: skip
                with open_dict(test_cfg):
                    test_cfg.merge_with(settings)
                evaluated = online.evaluate(test_cfg, out)
                overall = evaluated["summaries"][f"round{r}"][-1]
                summary = {
                    **overall, "round": r, "k": k, "ckpt": ckpts[r],
                    "episodes_file": str(plan["test_file"]),
                }  # fmt: skip
                with atomic_file(summary_file) as tmp:
                    tmp.write_text(json.dumps(summary, indent=1, default=float))
            summary = json.loads(summary_file.read_text())
            rows.append(summary)
            print(
                f"round {r} on {summary['episodes_file']} at k = {k} ({summary['n']} episodes): "
                f"Success {100 * summary['success']:.1f}% [{100 * summary['success_ci_low']:.1f}, "
                f"{100 * summary['success_ci_high']:.1f}], SPL {100 * summary['spl']:.1f}%"
            )
    return rows


__all__ = ["offline_accuracy", "run", "train_config"]
