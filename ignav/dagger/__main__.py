"""`python -m ignav.dagger`: DAgger rounds over an expert store (thin Hydra app over ignav.dagger.loop)."""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from ignav.config_schema import validate_app
from ignav.dagger.loop import run
from ignav.errors import exit_on_error
from ignav.utils.run_dirs import discard_refused_run_dir  # (and registers conf/hydra's resolvers)


@hydra.main(version_base="1.3", config_path="../conf", config_name="dagger")
def main(cfg: DictConfig) -> None:
    """Hydra entry point."""
    with exit_on_error(discard_refused_run_dir):
        validate_app(cfg, "dagger")
        run(cfg)


if __name__ == "__main__":
    main()
