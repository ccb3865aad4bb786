"""`python -m ignav.dagger`: DAgger rounds over an expert store (thin Hydra app over ignav.dagger.loop)."""

from __future__ import annotations

from omegaconf import DictConfig

from ignav.config_schema import validate_app
from ignav.dagger.loop import run
from ignav.errors import exit_on_error
from ignav.utils.run_dirs import discard_refused_run_dir, hydra_app  # (+ conf's resolvers)


@hydra_app("../conf", "dagger")
def main(cfg: DictConfig) -> None:
    """Hydra entry point."""
    with exit_on_error(discard_refused_run_dir):
        validate_app(cfg, "dagger")
        run(cfg)


if __name__ == "__main__":
    main()
