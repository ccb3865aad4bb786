"""python -m ignav.analysis.lookalike: the tables, the runs' join, resuming and refusals."""

import csv
import json
import math

import pytest
from eval_fixtures import sample_few_episodes

from ignav.analysis.lookalike import (
    FACING_BANDS,
    band,
    main,
    precision_band,
    runs_table,
    summary_table,
)
from ignav.errors import IgnavError
from ignav.sim.episodes import save_episodes

QUICK = ["--spacing", "1.0", "--image-size", "32", "--side", "8", "--no-progress"]


def _row(eid, precision, ambiguous=False, blank=False, facing=2.0, path=("straight", "easy")):
    return {"episode_id": eid, "path_type": path[0], "difficulty": path[1], "blank": blank,
            "facing_m": facing, "match_precision": precision, "ambiguous": ambiguous,
            "far_typical": 3, "far_typical_same_room": 1}  # fmt: skip


def test_bands_are_half_open_and_the_top_one_closed():
    assert precision_band(0.0) == precision_band(0.0999) == "[0, 0.1)"
    assert precision_band(0.1) == "[0.1, 0.3)"
    assert precision_band(0.6) == precision_band(1.0) == "[0.6, 1]"
    assert precision_band(math.nan) == "no reference"
    assert band(0.74, FACING_BANDS, " m") == "[0, 0.75) m"
    assert band(0.75, FACING_BANDS, " m") == "[0.75, 1.5) m"
    assert band(7.0, FACING_BANDS, " m") == "≥ 3 m"


def test_runs_table_counts_outcomes_per_band(tmp_path):
    rows = [_row("a", 0.05, ambiguous=True, facing=0.5), _row("b", 0.05), _row("c", 0.9),
            _row("d", 0.9)]  # fmt: skip
    results = [
        {"episode_id": "a", "success": 0.0, "failure": "premature_stop_2_5m"},
        {"episode_id": "b", "success": 1.0, "failure": None},
        {"episode_id": "c", "success": 0.0, "failure": "missed_stop"},
        {"episode_id": "d", "success": 1.0, "failure": None},
    ]
    (tmp_path / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in results))
    lines = runs_table(rows, [tmp_path])
    assert lines[0] == "Pooled over 1 run(s), 4 episode results."
    assert "| match precision [0, 0.1) | 2 | 50.0 | 50.0 | 0.0 |" in lines
    assert "| match precision [0.6, 1] | 2 | 50.0 | 0.0 | 50.0 |" in lines
    assert "| ambiguous | 1 | 0.0 | 100.0 | 0.0 |" in lines
    assert "| all | 4 | 50.0 | 25.0 | 25.0 |" in lines
    assert "| facing [0, 0.75) m | 1 | 0.0 | 100.0 | 0.0 |" in lines
    assert "| facing [1.5, 3) m | 3 | 66.7 | 0.0 | 33.3 |" in lines
    (tmp_path / "episodes.jsonl").write_text(json.dumps({**results[0], "episode_id": "z"}) + "\n")
    with pytest.raises(IgnavError, match="holds episode z, which the measured episode file"):
        runs_table(rows, [tmp_path])
    with pytest.raises(IgnavError, match=r"is not an ignav\.evaluate folder"):
        runs_table(rows, [tmp_path / "nothing"])


def test_summary_table_splits_by_goal_image():
    rows = [_row("a", 0.2, ambiguous=True, blank=True, facing=0.3), _row("b", 0.8), _row("c", 0.6)]
    lines = summary_table(rows)
    assert "| all | 3 | 33.3 | 3.00 | 1.00 | 0.60 | 33.3 |" in lines
    assert "| blank goal image | 1 | 100.0 | 3.00 | 1.00 | 0.20 | 100.0 |" in lines
    assert "| facing [0, 0.75) m | 1 | 100.0 | 3.00 | 1.00 | 0.20 | 100.0 |" in lines
    assert "| facing [1.5, 3) m | 2 | 0.0 | 3.00 | 1.00 | 0.70 | 0.0 |" in lines
    assert "| straight / easy | 3 | 33.3 | 3.00 | 1.00 | 0.60 | 33.3 |" in lines
    assert not any(line.startswith("| curved") for line in lines)  # no episodes there


def test_the_app_writes_its_tables_resumes_and_refuses_other_settings(tmp_path, capsys):
    episodes = tmp_path / "eps.json.gz"
    save_episodes(episodes, sample_few_episodes())
    out = tmp_path / "la"
    main([str(episodes), "--out", str(out), *QUICK])
    rows = (out / "lookalike.csv").read_text().splitlines()
    assert len(rows) == 5 and rows[0].startswith("episode_id,scene_id,path_type")
    assert "| all | 4 |" in (out / "lookalike.md").read_text()
    table = list(csv.DictReader(rows))
    examples = [r for r in table if r["ambiguous"] == "True" or int(r["far_typical"]) > 0]
    assert (out / "lookalike.png").exists() == bool(examples)  # drawn where there is an example
    part = out / "scenes" / "gridhouse_200000.json"
    assert len(json.loads(part.read_text())) == 4
    # a rerun reads the finished scene instead of rendering it again
    part.write_text(json.dumps([{**r, "far_typical": 77} for r in json.loads(part.read_text())]))
    main([str(episodes), "--out", str(out), *QUICK])
    assert ",77," in (out / "lookalike.csv").read_text()
    # other settings: one error line, and nothing in the folder changes
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    capsys.readouterr()
    with pytest.raises(SystemExit) as info:
        main([str(episodes), "--out", str(out), *QUICK[:-1], "--far", "3", "--no-progress"])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "pass another --out or delete that folder" in err
    assert "\n" not in err
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    # runs that cannot be joined: refused before any table is (re)written
    stranger = tmp_path / "stranger"
    stranger.mkdir()
    (stranger / "episodes.jsonl").write_text(json.dumps({"episode_id": "nope", "success": 0}))
    for runs, message in (([tmp_path / "nothing"], "is not an ignav.evaluate folder"),
                          ([stranger], "holds episode nope")):  # fmt: skip
        with pytest.raises(SystemExit):
            main([str(episodes), "--out", str(out), *QUICK, "--runs", *map(str, runs)])
        assert message in capsys.readouterr().err
        assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    with pytest.raises(SystemExit):
        main([str(episodes), "--out", str(tmp_path / "new"), *QUICK, "--runs", str(tmp_path)])
    assert not (tmp_path / "new").exists()
    with pytest.raises(SystemExit):
        main([str(episodes), "--out", str(tmp_path / "new"), *QUICK, "--examples", "-1"])
    assert "--examples=-1: give 0 or more" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()


def test_a_moved_folder_and_episode_file_resume_and_old_settings_still_match(tmp_path, monkeypatch):
    import shutil

    import ignav.analysis.lookalike as lookalike

    (tmp_path / "a").mkdir()
    episodes = tmp_path / "a" / "eps.json.gz"
    save_episodes(episodes, sample_few_episodes())
    main([str(episodes), "--out", str(tmp_path / "a" / "la"), *QUICK])
    shutil.move(tmp_path / "a", tmp_path / "b")
    out = tmp_path / "b" / "la"
    parts = {p: p.read_bytes() for p in (out / "scenes").iterdir()}
    monkeypatch.setattr(lookalike, "scene_rows", lambda *a: pytest.fail("measured again"))
    main([str(tmp_path / "b" / "eps.json.gz"), "--out", str(out), *QUICK])  # resumed: no refusal
    assert {p: p.read_bytes() for p in (out / "scenes").iterdir()} == parts
    # settings.json as written before (the episode file's path) still matches where it is
    saved = json.loads((out / "settings.json").read_text())
    saved["episodes"] = str((tmp_path / "b" / "eps.json.gz").resolve())
    (out / "settings.json").write_text(json.dumps(saved))
    main([str(tmp_path / "b" / "eps.json.gz"), "--out", str(out), *QUICK])
