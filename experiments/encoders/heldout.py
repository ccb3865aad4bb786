"""Re-measure finished pretrainings on the held-out val scenes with the current `pair_metrics`
(its later keys: the "straight ahead" baseline, the side accuracy) from each out_dir's checkpoint.pt.

    python experiments/encoders/heldout.py <out.md> <pretrain out_dir> ...

The held-out banks are those `ignav.pretrain` evaluates on (conf/pretrain.yaml's pretrain.eval, at
each run's render size), built once per render size.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

import ignav.schema  # noqa: F401  (the structured config groups, for compose)
from ignav.data.pairs import build_bank
from ignav.models.encoder import FrozenEncoder
from ignav.models.pretrain import PairHead
from ignav.models.pretrainer import evaluate, pretrain_pair_config, scene_ranges

CONF = Path(__file__).parents[2] / "conf"
KEYS = (
    "bearing_err_visible_deg",
    "bearing_err_visible_median_deg",
    "bearing_err_visible_ahead_deg",
    "bearing_side_acc_visible",
    "stop_f1",
    "visible_f1",
    "retrieval_top1",
)


def main(out: str, *dirs: str) -> None:
    torch.set_num_threads(1)
    banks, rows = {}, []
    for d in map(Path, dirs):
        m = json.loads((d / "manifest.json").read_text())
        size = int(m["render_size"])
        if size not in banks:
            with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
                cfg = compose("pretrain", overrides=[f"pretrain.render_size={size}"])
            seeds = scene_ranges(cfg)[1]
            banks[size] = [
                build_bank(s, pretrain_pair_config(cfg), rng_seed=int(cfg.pretrain.eval.seed))
                for s in seeds
            ]
        state = torch.load(d / "checkpoint.pt", weights_only=False)
        e = m["encoder"]
        enc = FrozenEncoder(
            e["name"], e["hf_config"], False, None, e["recipe"], m["image_size"], "fp32"
        )
        enc.model.load_state_dict(state["encoder"])
        head = PairHead(enc.dim)
        head.load_state_dict(state["head"])
        head.eval()
        metrics = evaluate(enc, head, banks[size])
        rows.append({"name": d.name, "steps": m["steps"], **{k: metrics[k] for k in KEYS}})
        print(rows[-1], flush=True)
    head_cells = ["recipe", "steps", *KEYS]
    lines = ["| " + " | ".join(head_cells) + " |", "|" + "---|" * len(head_cells)]
    for r in rows:
        lines.append(
            "| "
            + " | ".join(
                [r["name"], str(r["steps"])]
                + [
                    f"{r[k]:.3f}" if k.endswith(("f1", "top1", "acc_visible")) else f"{r[k]:.1f}"
                    for k in KEYS
                ]
            )
            + " |"
        )
    Path(out).write_text("\n".join(lines) + "\n")
    with open(Path(out).with_suffix(".csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


if __name__ == "__main__":
    main(*sys.argv[1:])
