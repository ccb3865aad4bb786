"""`python -m ignav.train`: fit a GCBC policy (cached features, or end to end), then test it offline.

Thin Hydra app over `ignav.training.run`. With no arguments it is the quickstart: missing
stores/features of the configured dataset are built first (collect + features), then it trains,
tests, and prints where the run directory, checkpoint, tables and plots are, with the test accuracy
next to that of a constant predictor (the train split's most frequent expert action).

Resume: `ckpt_path=<run>/checkpoints/last.ckpt` reloads that run's own resolved config (command-line
`key=value` overrides still apply, config-group changes are refused), writes into the same run
directory, continues the same W&B run (id in `<run>/wandb_id.txt`) and the same epoch count.
"""

from __future__ import annotations

from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from ignav.config_schema import validate_app
from ignav.errors import exit_on_error
from ignav.training import resume_config, run
from ignav.utils.run_dirs import discard_refused_run_dir, hydra_app  # (+ conf's resolvers)


@hydra_app("conf", "train")
def main(cfg: DictConfig) -> float | None:
    """Hydra entry point."""
    with exit_on_error(discard_refused_run_dir):
        validate_app(cfg, "train")
        if cfg.get("ckpt_path"):
            cfg = resume_config(cfg, list(HydraConfig.get().overrides.task))
        result = run(cfg)
        return result.get("test_acc")


if __name__ == "__main__":
    main()
