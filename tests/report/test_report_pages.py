"""ignav.report: discovery by file markers in any layout, old and new key spellings, bad input, the page."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from report_fixtures import write_eval_run, write_sweep, write_train_run

from ignav.errors import IgnavError
from ignav.report.__main__ import main
from ignav.report.hint import report_command
from ignav.report.page import build_html, sweep_groups
from ignav.report.runs import axis_label, discover, swept_keys

ROOT = Path(__file__).resolve().parents[2]


def test_runs_are_found_by_markers_in_any_layout(results_tree):
    found = discover([results_tree])
    kinds = sorted((r.kind, r.name) for r in found.runs)
    assert ("train", "train/deep/nested/run_a") in kinds and ("train", "train/run_b") in kinds
    assert ("evaluate", "evaluate/single") in kinds
    assert sum(k == "evaluate" for k, _ in kinds) == 1 + 3 + 3
    # The interrupted run is one clear line; the finished ones are all reported.
    assert [s for s in found.skipped if "run_interrupted" in s] == [
        f"{results_tree / 'train/run_interrupted'}: interrupted or still running: no test results "
        "yet (test_accuracy.csv)"
    ]
    assert found.dataset == "smoke"


@pytest.mark.parametrize("layout", ["old_layout_sweep", "new_layout_sweep"])
def test_the_swept_key_is_found_under_old_and_new_spellings(results_tree, layout):
    found = discover([results_tree / layout])
    assert {r.group for r in found.runs} == {str(results_tree / layout)}
    keys = swept_keys(found.runs)
    assert keys == ["eval.sampling.k"] and axis_label(keys[0]) == "k (top-k)"
    (_title, members, gkeys), *rest = sweep_groups(found.runs)
    assert not rest and len(members) == 3 and gkeys == ["eval.sampling.k"]
    assert sorted(r.config["eval.sampling.k"] for r in found.runs) == [1, 2, 3]


def test_train_runs_differing_in_context_length_make_a_sweep(results_tree):
    found = discover([results_tree / "train"])
    assert swept_keys(found.runs) == ["datamodule.context_length"]
    assert axis_label("datamodule.context_length") == "T (context length)"


def test_a_decoder_sweep_has_depth_on_x_and_a_line_per_width(tmp_path):
    from ignav.report.plots import sweep_figure

    for num, (layers, width) in enumerate([(3, 192), (6, 192), (3, 384), (6, 384)]):
        over = [f"model.policy.n_layers={layers}", f"model.policy.d_model={width}"]
        write_train_run(tmp_path / str(num), overrides=over, sweep_dir=tmp_path, num=num)
    (tmp_path / "multirun.yaml").write_text("hydra: {}\n")
    ((_, members, keys),) = sweep_groups(discover([tmp_path]).runs)
    assert keys == ["model.policy.n_layers", "model.policy.d_model"]
    assert [axis_label(k) for k in keys] == ["decoder layers", "decoder width"]
    (ax,) = sweep_figure(members, keys, "decoder").axes
    lines = {line.get_label(): list(line.get_xdata()) for line in ax.get_lines()}
    assert lines == {"model.policy.d_model=192": [3, 6], "model.policy.d_model=384": [3, 6]}
    assert ax.get_xlabel() == "decoder layers"


def test_evaluate_rows_carry_the_training_run_config(results_tree):
    found = discover([results_tree])
    single = next(r for r in found.runs if r.name == "evaluate/single")
    assert single.agent_config["ours"]["datamodule.context_length"] == 8
    assert single.encoder("ours") == "tiny (random weights)" and single.encoder("expert") == "–"


def test_mixed_datasets_report_one_and_say_what_was_skipped(tmp_path):
    write_train_run(tmp_path / "a", dataset="smoke")
    write_train_run(tmp_path / "b", dataset="smoke", T=4)
    write_train_run(tmp_path / "c", dataset="quickstart")
    found = discover([tmp_path])
    assert [r.name for r in found.runs] == ["a", "b"]
    assert found.skipped == [
        f"{tmp_path / 'c'}: dataset 'quickstart' differs from 'smoke' (one report compares runs of "
        "one dataset; pick another with --dataset quickstart)"
    ]
    assert [r.name for r in discover([tmp_path], dataset="quickstart").runs] == ["c"]
    with pytest.raises(IgnavError, match="--dataset paper: no run of that dataset"):
        discover([tmp_path], dataset="paper")


def test_cli_skips_what_it_cannot_read_and_builds_the_rest(results_tree, tmp_path, capsys):
    out = tmp_path / "r.html"
    main(
        [
            str(results_tree / "empty"),
            str(results_tree / "train"),
            str(tmp_path / "nope"),
            "-o",
            str(out),
        ]
    )
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"skipped: {results_tree / 'empty'}: no runs found")
    assert any(line.startswith("skipped: ") and "run_interrupted" in line for line in lines)
    assert f"skipped: {tmp_path / 'nope'}: no such file or directory" in lines
    assert lines[-1] == f"report: {out} (2 results, 3 skipped)"
    page = out.read_text()
    assert "run_interrupted" in page and "no runs found" in page  # the page says so too


def test_cli_with_nothing_to_report_is_one_error_line_and_writes_nothing(tmp_path):
    (tmp_path / "empty").mkdir()
    write_train_run(tmp_path / "interrupted", complete=False)
    out = tmp_path / "r.html"
    proc = subprocess.run(
        [sys.executable, "-m", "ignav.report", str(tmp_path), "-o", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: no complete runs to report (")
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert "interrupted or still running" in proc.stderr
    assert not out.exists() and not list(tmp_path.glob(".r.html*"))


def test_the_page_is_self_contained_and_shows_every_section(results_tree):
    found = discover([results_tree])
    page = build_html(found, [str(results_tree)])
    # Nothing is fetched: every src/href is inline data or an in-page anchor; no CDN.
    refs = re.findall(r'(?:src|href)="([^"]*)"', page)
    assert refs and all(r.startswith(("data:", "#")) for r in refs), {
        r[:40] for r in refs if not r.startswith(("data:", "#"))
    }
    assert "http://" not in page and "https://" not in page
    assert '<table id="runs-table">' in page
    for anchor in ("runs", "table2", "sweeps", "windows", "taxonomy", "confusion", "media"):
        assert f'id="{anchor}"' in page, anchor
    assert page.count('src="data:image/png;base64,') >= 5  # sweeps, windows, taxonomy, path maps
    assert 'src="data:image/gif;base64,' in page  # the rollout video
    # The table's config columns show what differs: T of the train runs, k of the sweeps.
    head = page[page.index('<table id="runs-table">') : page.index("</thead>")]
    assert "<th>datamodule.context_length</th>" in head and "<th>eval.sampling.k</th>" in head
    assert "[" in page and '<span class="ci">' in page  # CIs
    assert "run_interrupted" in page


def test_the_study_folder_is_read_from_its_csv_layouts():
    found = discover([ROOT / "experiments" / "study1"])
    names = {r.name for r in found.runs}
    assert {"table2_results", "table3_ctx_0", "fig5_window_accuracy_gru"} <= names
    assert "topk_sweep [sampling.k=1]" in names
    groups = {title: keys for title, _, keys in sweep_groups(found.runs)}
    assert groups["topk_sweep"] == ["eval.sampling.k"]
    assert groups["temperature_sweep"] == ["eval.sampling.temperature"]


def test_a_run_with_only_hydra_files_and_unresolvable_interpolations_is_read(tmp_path):
    run = write_eval_run(tmp_path / "e", k=3, key="eval.sampling.k")
    (run / ".hydra" / "config.yaml").write_text(
        "task_name: evaluate\npaths:\n  output_dir: ${hydra:runtime.output_dir}\n"
        "  data_dir: ${oc.env:IGNAV_TEST_UNSET_ROOT,/r}/data\n"
        "data:\n  name: smoke\n  dir: ${paths.data_dir}/${data.name}\n"
        "eval:\n  sampling:\n    k: 3\nrun_dir: ${ignav_run_dir:${ckpt_path},x}\nckpt_path: null\n"
    )
    (found,) = discover([run]).runs
    assert found.dataset == "smoke" and found.config["eval.sampling.k"] == 3
    # What resolves through the environment or paths.* would resolve in the report's own (its
    # IGNAV_ROOT, its hydra state), not the run's: left out rather than guessed.
    assert "data.dir" not in found.config and "paths.output_dir" not in found.config


def test_a_train_run_without_the_offline_test_says_so(tmp_path):
    run = write_train_run(tmp_path / "t", complete=False)
    (run / "config.yaml").write_text((run / "config.yaml").read_text() + "test: false\n")
    write_train_run(tmp_path / "ok")
    assert discover([tmp_path]).skipped == [
        f"{run}: trained without the offline test (test=false): no test results"
    ]


def test_report_command_outside_a_multirun():
    assert report_command("/x/y z") == "report: python -m ignav.report '/x/y z'"


def test_write_sweep_old_layout_fixture_is_a_real_multirun_dir(tmp_path):
    # Guard for the fixture itself: the job dirs must be found through the sweep dir's marker.
    sweep = write_sweep(tmp_path / "s", "sampling.k", ks=(1, 2))
    write_eval_run(tmp_path / "s" / "not_a_job", k=9, complete=False)
    found = discover([sweep])
    assert len(found.runs) == 2 and len(found.skipped) == 1
