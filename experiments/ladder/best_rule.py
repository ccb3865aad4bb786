"""Print the stop rule with the highest overall val success among <run>/val16_<rule>/results.csv.

Ties go to the first rule named (name the paper's `sample` first).
"""

import csv
import sys
from pathlib import Path


def overall_success(results: Path) -> float:
    with results.open() as f:
        return next(float(r["success"]) for r in csv.DictReader(f) if r["path_type"] == "overall")


run, rules = Path(sys.argv[1]), sys.argv[2:]
scores = {r: overall_success(run / f"val16_{r}" / "results.csv") for r in rules}
print(max(rules, key=lambda r: scores[r]), file=sys.stdout)
print(" ".join(f"{r}={100 * s:.1f}%" for r, s in scores.items()), file=sys.stderr)
