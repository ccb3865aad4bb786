"""Print the stop rule with the highest overall val success among <run>/val16_<rule>/ (evaluate runs).

    python experiments/ladder/best_rule.py RUN RULE [RULE ...]

Ties go to the first rule named (name the paper's `sample` first).
"""

import sys
from pathlib import Path

from ignav.results import load_eval_run


def main(run: Path, rules: list[str]) -> None:
    scores = {r: float(load_eval_run(run / f"val16_{r}").overall()["success"]) for r in rules}
    print(max(rules, key=lambda r: scores[r]), file=sys.stdout)
    print(" ".join(f"{r}={100 * s:.1f}%" for r, s in scores.items()), file=sys.stderr)


if __name__ == "__main__":
    main(Path(sys.argv[1]), sys.argv[2:])
