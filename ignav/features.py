"""`python -m ignav.features`: cache frozen-encoder features for every frame and goal of a store.

Thin Hydra app over `ignav.training.feature_job` (the encoder built from `encoder.*`) and
`ignav.data.featurize.build_features` (the resumable, chunked feature cache of one store).
"""

from __future__ import annotations

from omegaconf import DictConfig

from ignav.config_schema import validate_app
from ignav.errors import exit_on_error
from ignav.training import feature_job
from ignav.utils.run_dirs import discard_refused_run_dir, hydra_app  # (+ conf's resolvers)


@hydra_app("conf", "features")
def main(cfg: DictConfig) -> None:
    """Hydra entry point."""
    with exit_on_error(discard_refused_run_dir):
        validate_app(cfg, "features")
        feature_job(cfg)


if __name__ == "__main__":
    main()
