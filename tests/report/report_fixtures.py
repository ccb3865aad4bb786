"""Writers of fake train / evaluate runs and sweeps for the report tests (imported by name)."""

from __future__ import annotations

import csv
import io
import random
from pathlib import Path

import yaml

from ignav.eval.tables import DIFFICULTIES, PATH_TYPES, summarize, write_results

FAILS = ("premature_stop_2_5m", "timeout", "stuck")


def _yaml(path: Path, data) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(data, sort_keys=False))


def _hydra(run_dir: Path, overrides: list[str], sweep_dir: Path | None, num: int = 0) -> None:
    mode = "MULTIRUN" if sweep_dir else "RUN"
    _yaml(run_dir / ".hydra" / "overrides.yaml", overrides)
    _yaml(
        run_dir / ".hydra" / "hydra.yaml",
        {"hydra": {"mode": mode, "sweep": {"dir": str(sweep_dir or "")},
                   "job": {"num": num}, "overrides": {"task": overrides}}},
    )  # fmt: skip


def write_train_run(run_dir: Path, dataset="smoke", T=8, overrides=(), sweep_dir=None, num=0,
                    complete=True, seed=0) -> Path:  # fmt: skip
    """A train run: resolved config.yaml, .hydra files, and (complete) the offline test tables."""
    cfg = {
        "task_name": "train",
        "experiment_name": "smoke",
        "seed": seed,
        "paths": {"output_dir": str(run_dir)},
        "data": {"name": dataset, "context_length": T},
        "encoder": {"name": "tiny", "pretrained": False},
        "model": {"context_length": T, "policy": {"n_layers": 2, "d_model": 32}},
    }
    _yaml(run_dir / "config.yaml", cfg)
    _yaml(run_dir / ".hydra" / "config.yaml", {**cfg, "paths": {"output_dir": "${hydra:x}"}})
    _hydra(run_dir, list(overrides), sweep_dir, num)
    if not complete:
        return run_dir
    rng = random.Random(T * 10 + seed)
    with open(run_dir / "test_accuracy.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["path_type", "difficulty", "accuracy", "steps"])
        for p in PATH_TYPES:
            for d in DIFFICULTIES:
                w.writerow([p, d, f"{rng.uniform(0.4, 0.9):.6f}", 30])
        w.writerow(["all", "all", f"{0.5 + T / 100:.6f}", 180])
    with open(run_dir / "test_window_accuracy.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["path_type", "difficulty", "window_index", "mean", "std", "trajectories"])
        for p in PATH_TYPES:
            for d in DIFFICULTIES:
                for i in range(4):
                    w.writerow([p, d, i, f"{rng.uniform(0.3, 1):.6f}", "0.1", 2])
    (run_dir / "test_confusion.md").write_text("| a | b |\n|---|---|\n| 1 | 2 |\n")
    return run_dir


def _gif() -> bytes:
    from PIL import Image

    frames = [Image.new("RGB", (16, 16), (40 * i, 90, 200)) for i in range(3)]
    buf = io.BytesIO()
    frames[0].save(buf, format="GIF", save_all=True, append_images=frames[1:], duration=100)
    return buf.getvalue()


def write_eval_run(run_dir: Path, k=2, key="sampling.k", dataset="smoke", sweep_dir=None, num=0,
                   extra_overrides=(), complete=True, ckpt=None) -> Path:  # fmt: skip
    """An evaluate run: .hydra files, and (complete) ignav.eval.tables.write_results + media."""
    cfg = {"task_name": "evaluate", "experiment_name": "evaluate", "data": {"name": dataset},
           "eval": {"sampling": {"k": 2}}, "sampling": {"k": k}}  # fmt: skip
    if key == "eval.sampling.k":  # the new layout: no top-level alias
        cfg = {**cfg, "eval": {"sampling": {"k": k}}}
        del cfg["sampling"]
    overrides = [f"{key}={k}", *extra_overrides]
    _yaml(run_dir / ".hydra" / "config.yaml", cfg)
    _hydra(run_dir, overrides, sweep_dir, num)
    if not complete:
        return run_dir
    rng = random.Random(k)
    summaries, records = {}, []
    for agent in ("ours", "expert"):
        results = []
        for p in PATH_TYPES:
            for d in DIFFICULTIES:
                for i in range(2):
                    ok = agent == "expert" or rng.random() < 0.2 * k
                    results.append(
                        {"path_type": p, "difficulty": d, "success": float(ok),
                         "spl": 0.9 * ok, "soft_spl": 0.5, "nrns_success": float(ok),
                         "distance_to_goal": 0.5, "collisions": 1, "wall_collisions": 1,
                         "furniture_collisions": 0, "episode_length": 10 + i,
                         "failure": None if ok else FAILS[(i + len(d)) % 3]}
                    )  # fmt: skip
        summaries[agent] = summarize(results, 50, 0)
        records += [{"agent": agent, **r} for r in results]
    spec = [{"label": "ours", "kind": "learned", "checkpoint": ckpt},
            {"label": "expert", "kind": "expert", "checkpoint": None}]  # fmt: skip
    write_results(run_dir, summaries, records, {"overrides": overrides, "agents_spec": spec,
                                                "sampling": {"k": k, "temperature": 1.0}})  # fmt: skip
    (run_dir / "videos").mkdir()
    (run_dir / "videos" / "ours_ep-1.gif").write_bytes(_gif())
    (run_dir / "paths").mkdir()
    from PIL import Image

    Image.new("RGB", (20, 10), (10, 200, 10)).save(run_dir / "paths" / "ours_ep-1.png")
    return run_dir


def write_sweep(sweep_dir: Path, key: str, ks=(1, 2, 3), extra=()) -> Path:
    """A Hydra multirun of evaluate jobs over `key` (multirun.yaml + one job dir per value)."""
    sweep_dir.mkdir(parents=True, exist_ok=True)
    (sweep_dir / "multirun.yaml").write_text("hydra: {mode: MULTIRUN}\n")
    for num, k in enumerate(ks):
        write_eval_run(sweep_dir / str(num), k=k, key=key, sweep_dir=sweep_dir, num=num,
                       extra_overrides=extra)  # fmt: skip
    return sweep_dir
