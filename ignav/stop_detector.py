"""`python -m ignav.stop_detector`: train a camera-only stop detector (ignav.models.stop_trainer)."""

from __future__ import annotations

import shlex
import sys

from omegaconf import DictConfig

from ignav.config_schema import validate_app
from ignav.errors import exit_on_error
from ignav.utils.run_dirs import discard_refused_run_dir, hydra_app  # (+ conf's resolvers)

_ARGV = list(sys.argv[1:])


@hydra_app("conf", "stop_detector")
def main(cfg: DictConfig) -> None:
    """Hydra entry point."""
    with exit_on_error(discard_refused_run_dir):
        validate_app(cfg, "stop_detector")
        from ignav.models.stop_trainer import train_detector

        command = shlex.join(["python", "-m", "ignav.stop_detector", *_ARGV])
        manifest = train_detector(cfg, command)
        if manifest is None:
            return  # already trained: train_detector said so
        m = manifest["heldout_metrics"]
        print(f"\nignav.stop_detector finished: {cfg.detector.out_dir}")
        print(
            f"  held-out ({int(m['pairs'])} pairs, {int(m['positives'])} inside the region): "
            f"precision {m['precision@0.5']:.3f}, recall {m['recall@0.5']:.3f} at 0.5; "
            f"average precision {m['average_precision']:.3f}"
        )
        print(f"  use it: eval.stop=detector eval.stop_detector.path={cfg.detector.out_dir}")


if __name__ == "__main__":
    main()
