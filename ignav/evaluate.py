"""`python -m ignav.evaluate`: online rollouts and result tables (thin Hydra app over ignav.eval.online)."""

from __future__ import annotations

import hydra
import torch
from omegaconf import DictConfig

from ignav.errors import exit_on_error
from ignav.report.hint import report_command


@hydra.main(version_base="1.3", config_path="../conf", config_name="evaluate")
def main(cfg: DictConfig) -> float:
    """Evaluate the configured agents; return the first agent's overall success (for sweepers)."""
    from hydra.core.hydra_config import HydraConfig

    from ignav.eval.online import evaluate, print_and_log

    with exit_on_error():
        torch.manual_seed(int(cfg.seed))
        if cfg.get("num_threads"):
            # Small models on few shared cores lose more to thread sync than they gain.
            torch.set_num_threads(int(cfg.num_threads))
        overrides = list(HydraConfig.get().overrides.task)
        result = evaluate(cfg, cfg.paths.output_dir, overrides)
        print_and_log(result, cfg.get("logger"))
        print(report_command(cfg.paths.output_dir))
        first = next(iter(result["summaries"].values()))
        return float(first[-1]["success"])


if __name__ == "__main__":
    main()
