"""`python -m ignav.collect`: run the GridHouse expert over a split's scenes and write a trajectory store.

Thin Hydra app over `ignav.data.collection.collect_split`: the expert runner is
ignav.data.expert, the work files ignav.data.packing, the Table-1 summary ignav.data.summary.
"""

from __future__ import annotations

import time

from omegaconf import DictConfig

from ignav.config_schema import validate_app
from ignav.data.collection import collect_split
from ignav.errors import exit_on_error
from ignav.utils.run_dirs import discard_refused_run_dir, hydra_app  # (+ conf's resolvers)


@hydra_app("conf", "collect")
def main(cfg: DictConfig) -> None:
    """Hydra entry point."""
    with exit_on_error(discard_refused_run_dir):
        validate_app(cfg, "collect")
        start = time.time()
        path = collect_split(cfg, cfg.split)
        print(f"collected {path} in {time.time() - start:.1f} s")


if __name__ == "__main__":
    main()
