"""`python -m ignav <command> [arguments]`: the one front door to every ignav command.

Each command is a module that also runs on its own (`python -m <module> [arguments]`); the front
door runs it as `python -m` would, with the same arguments and the same `error:` refusals. The
pipeline's apps and `localize` take Hydra overrides (`key=value`), the other analysis tools and
the report take argparse arguments (paths, `--flags`), as each did before.

    python -m ignav                      # the commands
    python -m ignav train +experiment=smoke
    python -m ignav lookalike EPISODES.json.gz --out DIR
"""

from __future__ import annotations

import runpy
import sys

from ignav.errors import IgnavError, exit_on_error

# command -> (module, what it does): the pipeline, then the tools beside it, then the analysis wing.
COMMANDS = {
    "collect": ("ignav.collect", "expert trajectories of one split into a store"),
    "features": ("ignav.features", "a frozen encoder's features of a store"),
    "train": ("ignav.train", "fit + offline test of a policy"),
    "evaluate": ("ignav.evaluate", "online rollouts: Success / SPL tables"),
    "report": ("ignav.report", "one HTML page of runs and studies"),
    "dagger": ("ignav.dagger", "DAgger rounds"),
    "pretrain": ("ignav.pretrain", "pretrain an encoder on GridHouse view pairs"),
    "stop_detector": ("ignav.stop_detector", "train a camera-only stop detector"),
    "bench": ("ignav.bench", "performance figures"),
    "localize": ("ignav.analysis.localize", "score a goal localiser on held-out pairs"),
    "localize_weights": ("ignav.analysis.localize_weights", "refit the geometric in-view weights"),
    "in_view_probe": ("ignav.analysis.in_view_probe", "fit a goal-in-view probe"),
    "lookalike": ("ignav.analysis.lookalike", "look-alikes of each goal image"),
    "predictability": ("ignav.analysis.predictability", "a policy's accuracy on its own labels"),
    "measure": ("ignav.analysis.measure", "the experts' Success / SPL"),
    "demo": ("ignav.analysis.demo", "GridHouse frames and a top-down map"),
}


def usage() -> str:
    width = max(map(len, COMMANDS))
    rows = [
        f"  {name:<{width}}  {what}  (python -m {mod})" for name, (mod, what) in COMMANDS.items()
    ]
    return "usage: python -m ignav <command> [arguments]\n\ncommands:\n" + "\n".join(rows)


def resolve(command: str) -> str:
    """The module of a command; IgnavError naming the commands for an unknown one."""
    if command not in COMMANDS:
        raise IgnavError(f"unknown command {command!r}; choose one of {', '.join(COMMANDS)}")
    return COMMANDS[command][0]


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return
    with exit_on_error():
        module = resolve(argv[0])
    sys.argv = [f"python -m {module}", *argv[1:]]
    runpy.run_module(module, run_name="__main__", alter_sys=True)


if __name__ == "__main__":
    main()
