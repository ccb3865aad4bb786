"""`python -m ignav.report <dirs...>`: one self-contained HTML report of train/evaluate runs, sweeps, studies.

    python -m ignav.report outputs/train/runs/2026-01-01_10-00-00
    python -m ignav.report outputs/evaluate/multiruns/<sweep> -o k_sweep.html
    python -m ignav.report experiments/ outputs/study --dataset study

Prints one `skipped:` line per input or run it could not use (no runs, interrupted, other dataset)
and the path of the page; `error:` and exit 2 when nothing at all could be reported.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ignav.errors import IgnavError, exit_on_error


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m ignav.report", description=__doc__.splitlines()[0])
    p.add_argument("inputs", nargs="+", help="run dirs, multirun sweep dirs, study folders or CSVs")
    p.add_argument("-o", "--output", help="HTML file (default: <input>/report.html for one input "
                   "directory, else ./report.html)")  # fmt: skip
    p.add_argument("--dataset", help="report runs of this data.name (default: the most common)")
    p.add_argument("--title", default="ignav report")
    p.add_argument("--max-media", type=int, default=2, help="videos and path maps per agent")
    p.add_argument("--max-media-mb", type=float, default=8.0, help="largest media file embedded")
    return p.parse_args(argv)


def main(argv=None) -> Path:
    """Discover, build, write; return the written file."""
    args = parse_args(argv)
    with exit_on_error():
        from ignav.report.page import write_report
        from ignav.report.runs import discover

        found = discover(args.inputs, args.dataset)
        for line in found.skipped:
            print(f"skipped: {line}")
        if args.output:
            out = Path(args.output)
        elif len(args.inputs) == 1 and Path(args.inputs[0]).is_dir():
            out = Path(args.inputs[0]) / "report.html"
        else:
            out = Path("report.html")
        if out.is_dir():
            raise IgnavError(f"--output {out} is a directory; give a file name (report.html)")
        under_file = next(
            (p for p in out.absolute().parents if p.exists() and not p.is_dir()), None
        )
        if under_file is not None:
            raise IgnavError(
                f"--output {out}: {under_file} is a file, not a folder; give a path in a folder"
            )
        path = write_report(
            found, args.inputs, out, title=args.title, max_media=args.max_media,
            max_media_mb=args.max_media_mb,
        )  # fmt: skip
        n = len(found.runs)
        print(f"report: {path} ({n} result{'s' * (n != 1)}, {len(found.skipped)} skipped)")
        return path


if __name__ == "__main__":
    main(sys.argv[1:])
