"""`python -m ignav.pretrain`: pretrain an encoder in GridHouse (ignav.models.pretrainer)."""

from __future__ import annotations

import shlex
import sys

from omegaconf import DictConfig

from ignav.config_schema import validate_app
from ignav.errors import exit_on_error
from ignav.utils.run_dirs import discard_refused_run_dir, hydra_app  # (+ conf's resolvers)

_ARGV = list(sys.argv[1:])


def command_line() -> str:
    """The exact command this process was started with (as a `python -m ignav.pretrain` line)."""
    return shlex.join(["python", "-m", "ignav.pretrain", *_ARGV])


@hydra_app("conf", "pretrain")
def main(cfg: DictConfig) -> None:
    """Hydra entry point."""
    with exit_on_error(discard_refused_run_dir):
        if cfg.pretrain.get("objective") == "localizer":  # ColumnNet for localizer=learned
            validate_app(cfg, "pretrain_localizer")
            from ignav.localize.trainer import report, train_localizer

            report(cfg, train_localizer(cfg, command_line()))
            return
        validate_app(cfg, "pretrain")
        from ignav.models.pretrainer import pretrain

        manifest = pretrain(cfg, command_line())
        if manifest is None:
            return  # already finished: pretrain said so
        m = manifest["heldout_metrics"]
        print(f"\nignav.pretrain finished: {cfg.pretrain.out_dir}")
        retrieval = (
            f", place retrieval top-1 {m['retrieval_top1']:.3f}" if "retrieval_top1" in m else ""
        )
        print(
            f"  held-out: bearing error to a visible goal {m['bearing_err_visible_deg']:.1f} deg "
            f"(always straight ahead: {m['bearing_err_visible_ahead_deg']:.1f}), "
            f"STOP F1 {m['stop_f1']:.3f}{retrieval}"
        )
        print(f"  use it: encoder.weights={cfg.pretrain.out_dir} encoder.pretrained=true")


if __name__ == "__main__":
    main()
