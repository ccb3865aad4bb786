"""`python -m ignav.evaluate`: online rollouts and result tables (thin Hydra app over ignav.eval.online).

Agents, episodes and outputs: conf/evaluate.yaml; sampling, stop rule, seed, batch size, context
length and bootstrap: the `eval.*` settings (ignav/schema/eval.py), e.g.
`-m eval.sampling.k=1,2,3,4` or `-m eval.stop=sample,argmax`.
"""

from __future__ import annotations

from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from ignav.config_schema import validate_app
from ignav.errors import exit_on_error
from ignav.report.hint import report_command
from ignav.utils.run_dirs import discard_refused_run_dir, hydra_app  # (+ conf's resolvers)


@hydra_app("conf", "evaluate")
def main(cfg: DictConfig) -> float:
    """Evaluate the configured agents; return the first agent's overall success (for sweepers)."""
    with exit_on_error(discard_refused_run_dir):
        validate_app(cfg, "evaluate")
        # Deferred: torch takes seconds to import, and `--help` / `--cfg` need none of it.
        import torch

        from ignav.eval.checkpoints import follow_checkpoint_data, follow_checkpoint_eval
        from ignav.eval.online import evaluate
        from ignav.utils.publish import evaluate_config, print_and_log

        torch.manual_seed(int(cfg.eval.online.seed))
        if cfg.get("num_threads"):
            # Small models on few shared cores lose more to thread sync than they gain.
            torch.set_num_threads(int(cfg.num_threads))
        overrides = list(HydraConfig.get().overrides.task)
        follow_checkpoint_data(cfg, overrides)  # the checkpoint's dataset unless data= is given
        followed = follow_checkpoint_eval(cfg, overrides)  # its camera-only test, unless given
        if followed:
            print(f"evaluate: as the run was trained to be tested: {', '.join(followed)} "
                  "(camera only; set them on the command line to change them)")  # fmt: skip
        result = evaluate(cfg, cfg.paths.output_dir, overrides)
        print_and_log(result, cfg.get("logger"), cfg.paths.output_dir, job_type=cfg.task_name,
                      config=evaluate_config(cfg, result), verbose=bool(cfg.get("verbose")))  # fmt: skip
        print(report_command(cfg.paths.output_dir))
        first = next(iter(result["summaries"].values()))
        return float(first[-1]["success"])


if __name__ == "__main__":
    main()
