"""Compact tables of an `ignav.evaluate -m` sweep folder: one row per (job, agent) with Success and
SPL [95% bootstrap CI], success relative to the agent's expert on the same episodes, the failure
taxonomy (overall row of each summary.json).

    python experiments/explorer/tables.py SWEEP_DIR oracle=1.0 explorer=0.975 > table.md

`<prefix>=<success>`: the expert success of agents whose label starts with `<prefix>` (a fraction).
"""

from __future__ import annotations

import sys
from pathlib import Path

from ignav.eval.metrics import FAILURE_MODES as FAILS  # the taxonomy's names, defined once
from ignav.results import load_eval_run


def main(sweep: str, experts: dict[str, float]) -> None:
    print("| k | agent | n | Success [95% CI] | SPL [95% CI] | vs expert | steps | failures |")
    print("|---|---|---|---|---|---|---|---|")
    for job in sorted(Path(sweep).glob("*/summary.json"), key=lambda p: int(p.parent.name)):
        run = load_eval_run(job.parent)
        for agent in run.agents:
            r = run.overall(agent)
            ref = next((v for k, v in experts.items() if agent.startswith(k)), None)
            rel = f"{100 * r['success'] / ref:.1f}% of {100 * ref:.1f}" if ref else "-"
            fails = ", ".join(f"{f} {r['fail_' + f]}" for f in FAILS if r.get("fail_" + f))
            print(
                f"| {run.settings['sampling']['k']} | {agent} | {r['n']} "
                f"| {100 * r['success']:.1f} [{100 * r['success_ci_low']:.1f}, "
                f"{100 * r['success_ci_high']:.1f}] "
                f"| {100 * r['spl']:.1f} [{100 * r['spl_ci_low']:.1f}, {100 * r['spl_ci_high']:.1f}] "
                f"| {rel} | {r['episode_length']:.0f} | {fails} |"
            )


if __name__ == "__main__":
    pairs = dict(a.split("=", 1) for a in sys.argv[2:])
    main(sys.argv[1], {k: float(v) for k, v in pairs.items()})
