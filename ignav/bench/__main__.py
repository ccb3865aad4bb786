"""`python -m ignav.bench <name> [--json] [--quick]`: run one benchmark and print its figures.

`python -m ignav.bench all [--json] [--out FILE] [--tiny] [--stages a,b]` runs the GPU set of
benchmarks under time budgets into one JSON file (see `ignav.bench.suite`)."""

from __future__ import annotations

import argparse
import importlib
import json
import shlex
import sys

from ignav.errors import IgnavError, exit_on_error

NAMES = ("sim", "features", "train", "rollout", "pretrain", "localize", "tracking", "all")
CONTEXT_BENCHES = ("train", "rollout")  # the benchmarks with a --context option


def _print_table(name: str, result: dict) -> None:
    print(f"ignav.bench {name}")
    for key, value in result.items():
        if isinstance(value, dict):
            for sub, v in value.items():
                print(f"  {key}[{sub}]: {_fmt(v)}")
        else:
            print(f"  {key}: {_fmt(value)}")


def _fmt(value) -> str:
    return f"{value:,.3f}" if isinstance(value, float) else str(value)


def main(argv: list[str] | None = None) -> int:
    """Parse the arguments, run the named benchmark, print JSON or a short table."""
    parser = argparse.ArgumentParser(prog="python -m ignav.bench", description=__doc__)
    parser.add_argument("name", choices=NAMES)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quick", action="store_true", help="shorter run (less stable figures)")
    parser.add_argument(
        "--context",
        default=None,
        help="train / rollout: also report speed per context length T, e.g. --context 8,16,32,64",
    )
    parser.add_argument(
        "--localizer", default=None, help="localize: the localiser (default geometric; learned)"
    )
    parser.add_argument(
        "--batch", type=int, default=None, help="localize: pairs per call (default 32)"
    )
    parser.add_argument(
        "--threads",
        type=int,
        default=None,
        help="localize --localizer learned: threads for its network and fit (default 1)",
    )
    parser.add_argument("--out", default=None, help="all: the JSON file (default $OUT/...)")
    parser.add_argument("--tiny", action="store_true", help="all: smoke-test sizes, seconds on CPU")
    parser.add_argument("--stages", default=None, help="all: comma-separated subset of stages")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if args.name == "all":
        return _all(args, sys.argv[1:] if argv is None else argv)
    if args.out is not None or args.tiny or args.stages is not None:
        parser.error("--out, --tiny and --stages apply to `all` only")
    localize = {"batch": args.batch, "threads": args.threads}
    localize = {k: v for k, v in localize.items() if v is not None}
    if (args.localizer is not None or localize) and args.name != "localize":
        parser.error("--localizer, --batch and --threads apply to localize only")
    module = importlib.import_module(f"ignav.bench.{args.name}")
    if args.localizer is not None or localize:
        with exit_on_error():
            result = module.run(quick=args.quick, name=args.localizer or "geometric", **localize)
    elif args.context is None:
        result = module.run(quick=args.quick)
    else:
        if args.name not in CONTEXT_BENCHES:
            parser.error(f"--context applies to {' and '.join(CONTEXT_BENCHES)} only")
        try:
            lengths = [int(t) for t in args.context.split(",")]
        except ValueError:
            lengths = []
        if not lengths or min(lengths) < 1:
            parser.error(f"--context must be comma-separated integers >= 1, got {args.context!r}")
        result = module.run(quick=args.quick, context=lengths)
    if args.json:
        print(json.dumps(result))
    else:
        _print_table(args.name, result)
    return 0


def _all(args, argv: list[str]) -> int:
    from ignav.bench import suite

    with exit_on_error():
        if args.quick or args.context is not None:
            raise IgnavError("`all` takes --tiny, not --quick or --context")
        stages = suite.select(args.stages)
        out = suite.out_path(args.out)
    command = shlex.join(["python", "-m", "ignav.bench", *argv])
    report = suite.run_all(stages, tiny=args.tiny, out=out, command=command)
    if args.json:
        print(json.dumps(report))
    else:
        for name, record in report["stages"].items():
            print(f"{name}: {record['status']}")
        for key, value in report["summary"].items():
            print(f"  {key}: {_fmt(value)}")
        if out is not None:
            print(f"written: {out}")
    return 1 if suite.failed(report) else 0


if __name__ == "__main__":
    sys.exit(main())
