"""An expert (`data.expert`) rolled out on a fixed episode file: Success / SPL / path length per
category with 95% bootstrap CIs (ignav.eval.metrics.bootstrap_ci), failures included.

`ignav.evaluate agent=expert` rolls out the oracle only; this runs either expert of a collection
config (ignav.data.expert.run_expert, the env of ignav.collect) on exactly the episodes the learned
policies face:

    python experiments/explorer/expert_on_episodes.py $IGNAV_ROOT/data/study/test.json.gz \
        data=study data.expert.kind=explorer
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir

import ignav.schema  # noqa: F401  (the structured config groups, for compose)
from ignav.data.collection import job_spec
from ignav.data.expert import make_env, run_expert
from ignav.eval.metrics import bootstrap_ci
from ignav.sim.episodes import load_episodes
from ignav.task import DIFFICULTIES, PATH_TYPES

CONF = str(Path(__file__).resolve().parents[2] / "conf")


def main(episodes_file: str, overrides: list[str]) -> None:
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose("collect", overrides=overrides)
    spec = job_spec(cfg, "test")
    env = make_env(spec)
    rows = []
    for ep in load_episodes(episodes_file):
        rng = np.random.default_rng(0)
        frames, info, _ = run_expert(
            env, ep, 0.0, rng, spec["expert"]["stop_radius"], spec["expert"]
        )
        rows.append((ep.category, bool(info["success"]), float(info["spl"]),
                     float(info["path_length"]), len(frames["action"])))  # fmt: skip
    trigger = spec["expert"].get("explorer", {}).get("trigger")  # present when not the default
    name = spec["expert"]["kind"] + (f" (trigger {trigger})" if trigger else "")
    print(f"expert {name} on {episodes_file} ({len(rows)} episodes)\n")
    print(
        "| path type | difficulty | n | Success [95% CI] | SPL [95% CI] | path length (m) | steps |"
    )
    print("| --- | --- | ---: | --- | --- | ---: | ---: |")
    cats = [(p, d) for p in PATH_TYPES for d in DIFFICULTIES] + [("all", "all")]
    for p, d in cats:
        sel = [r for r in rows if (p, d) == ("all", "all") or r[0] == (p, d)]
        if not sel:
            continue
        s = np.array([r[1] for r in sel], float)
        spl = np.array([r[2] for r in sel])
        s_lo, s_hi = bootstrap_ci(s)
        p_lo, p_hi = bootstrap_ci(spl)
        print(
            f"| {p} | {d} | {len(sel)} | {100 * s.mean():.1f} [{100 * s_lo:.1f}, {100 * s_hi:.1f}]"
            f" | {100 * spl.mean():.1f} [{100 * p_lo:.1f}, {100 * p_hi:.1f}]"
            f" | {np.mean([r[3] for r in sel]):.2f} | {np.mean([r[4] for r in sel]):.1f} |"
        )


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
