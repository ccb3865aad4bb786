"""`python -m ignav.dagger`: DAgger rounds over an expert store (thin Hydra app over ignav.dagger.loop)."""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

import ignav.utils.run_dirs  # noqa: F401  (registers the run-directory resolvers of conf/hydra)
from ignav.config_schema import validate_app
from ignav.dagger.loop import run
from ignav.errors import exit_on_error


@hydra.main(version_base="1.3", config_path="../../conf", config_name="dagger")
def main(cfg: DictConfig) -> None:
    """Hydra entry point."""
    with exit_on_error():
        validate_app(cfg, "dagger")
        run(cfg)


if __name__ == "__main__":
    main()
