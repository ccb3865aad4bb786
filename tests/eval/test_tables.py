"""Summaries, the Table 2 Markdown, CSV, JSON lines and the multirun sweep table."""

from __future__ import annotations

import csv
import json

import pytest

from ignav.eval.tables import (
    csv_columns,
    read_jsonl,
    summarize,
    swept_number,
    table2_markdown,
    write_results,
    write_sweep,
)


def _ep(i, path_type, difficulty, succ, failure=None):
    return {
        "episode_id": f"e{i}",
        "path_type": path_type,
        "difficulty": difficulty,
        "success": float(succ),
        "spl": 0.5 * succ,
        "soft_spl": 0.6,
        "nrns_success": 1.0,
        "distance_to_goal": 0.0 if succ else 2.0,
        "collisions": 2,
        "wall_collisions": 2,
        "furniture_collisions": 0,
        "episode_length": 10,
        "failure": failure,
    }


@pytest.fixture
def results():
    return [
        _ep(0, "straight", "easy", 1),
        _ep(1, "straight", "easy", 0, "premature_stop_2_5m"),
        _ep(2, "curved", "hard", 0, "stuck"),
        _ep(3, "curved", "hard", 1),
        _ep(4, "curved", "hard", 1),
    ]


def test_summary_rows(results):
    rows = summarize(results, num_resamples=200)
    assert [(r["path_type"], r["difficulty"], r["n"]) for r in rows] == [
        ("straight", "easy", 2),
        ("curved", "hard", 3),
        ("overall", "overall", 5),
    ]
    easy, hard, overall = rows
    assert (
        easy["success"] == 0.5 and easy["fail_premature_stop_2_5m"] == 1 and easy["fail_stuck"] == 0
    )
    assert hard["success"] == pytest.approx(2 / 3) and hard["fail_stuck"] == 1
    assert overall["success"] == pytest.approx(0.6) and overall["spl"] == pytest.approx(0.3)
    assert overall["success_ci_low"] <= 0.6 <= overall["success_ci_high"]
    assert overall["collisions"] == 2.0
    assert (overall["wall_collisions"], overall["furniture_collisions"]) == (2.0, 0.0)
    assert all(overall[f"fail_{m}"] == 0 for m in ("missed_stop", "premature_stop_under_2m"))


def test_rows_split_by_blank_goal_views(results):
    flagged = [{**r, "blank_goal": i == 1} for i, r in enumerate(results)]
    rows = summarize(flagged, num_resamples=50)
    assert [(r["path_type"], r["difficulty"], r["n"]) for r in rows][2:] == [
        ("goal_view", "blank", 1),
        ("goal_view", "textured", 4),
        ("overall", "overall", 5),
    ]
    blank, textured = rows[2], rows[3]
    assert blank["success"] == 0.0 and blank["fail_premature_stop_2_5m"] == 1
    assert textured["success"] == 0.75
    md = table2_markdown({"ours": rows})  # the Table 2 layout ignores the split rows
    assert md == table2_markdown({"ours": summarize(results, num_resamples=50)})


def test_table2_layout(results):
    md = table2_markdown({"ours": summarize(results), "random": summarize(results[:1])})
    lines = md.splitlines()
    assert lines[0].startswith("| Method | Straight Easy |")
    assert "Curved Hard" in lines[0] and "Overall" in lines[0]
    assert len(lines) == 3 + 2  # header, rule, Succ/SPL header, two agents
    ours = lines[3].split(" | ")
    assert ours[0] == "| ours" and ours[1:3] == ["50.0", "25.0"]  # straight easy Succ, SPL
    assert ours[3] == "–"  # no straight medium episodes
    assert lines[4].startswith("| random | 100.0 | 50.0 |")


def test_written_files(tmp_path, results):
    summaries = {"ours": summarize(results), "expert": summarize(results[:2])}
    records = [{"agent": a, **r} for a in summaries for r in results]
    paths = write_results(tmp_path, summaries, records, extra={"overrides": ["sampling.k=2"]})
    assert all(p.exists() for p in paths.values())
    with open(paths["csv"]) as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == csv_columns()
    assert [(r["agent"], r["path_type"]) for r in rows] == [
        ("ours", "straight"),
        ("ours", "curved"),
        ("ours", "overall"),
        ("expert", "straight"),
        ("expert", "overall"),
    ]
    assert len(read_jsonl(paths["episodes"])) == 2 * len(results)
    md = paths["markdown"].read_text()
    assert "| ours |" in md and "fail: stuck" in md and "fail: premature_stop_over_5m" in md
    assert "furniture coll/ep" in md
    assert json.loads(paths["summary"].read_text())["overrides"] == ["sampling.k=2"]


def test_sweep_table(tmp_path, results):
    for job, k in enumerate((1, 2)):
        write_results(
            tmp_path / str(job),
            {"ours": summarize(results[: 3 + job])},
            [],
            extra={"overrides": [f"sampling.k={k}"]},
        )
    md = write_sweep(tmp_path).read_text()
    rows = [line for line in md.splitlines() if line.startswith("| sampling.k=")]
    assert [r.split(" | ")[0] for r in rows] == ["| sampling.k=1", "| sampling.k=2"]
    # The stop failure rates of each job, in %: one premature stop in 3 and in 4 episodes.
    assert "| premature stop | missed stop |" in md
    assert [r.split(" | ")[-2:] for r in rows] == [["33.3", "0.0 |"], ["25.0", "0.0 |"]]
    assert (tmp_path / "sweep.csv").exists()
    # One number swept: the stop failure rates against it (e.g. eval.stop_head.tau).
    assert (tmp_path / "sweep_stops.png").stat().st_size > 1000
    assert write_sweep(tmp_path / "empty") is None


def test_swept_number_picks_the_numeric_setting_and_groups_by_the_others():
    def rows(*jobs):
        return [{"job": j} for j in jobs]

    tau = rows("eval.stop_head.tau=0.5", "eval.stop_head.tau=1.5")
    assert swept_number(tau) == ("eval.stop_head.tau", [0.5, 1.5], ["", ""])
    grid = rows(
        "n=1 tau=0.5", "n=1 tau=1.0", "n=1 tau=1.5", "n=2 tau=0.5", "n=2 tau=1.0", "n=2 tau=1.5"
    )
    key, values, groups = swept_number(grid)
    assert key == "tau" and values == [0.5, 1.0, 1.5] * 2 and groups == ["n=1"] * 3 + ["n=2"] * 3
    assert swept_number(rows("eval.stop=sample", "eval.stop=argmax")) is None
    assert swept_number(rows("a=1", "b=2")) is None  # not the same settings
    assert swept_number(rows("a=1", "a=1")) is None  # nothing varies
