"""Rollout videos during training: a few fixed episodes every n epochs, saved and logged to W&B.

Each frame is egocentric view | goal image | top-down map with the path so far (ignav.eval.video).
Runs on the global-zero process only: videos are pictures, not metrics, so nothing is reduced.
"""

from __future__ import annotations

from pathlib import Path

import lightning as L

from ignav.agent import Agent, check_stop_settings, eval_settings, settings_of
from ignav.eval.episodes import load_eval_episodes, picture_sample
from ignav.eval.rollout import make_env_factory, rollout
from ignav.eval.video import topdown_frame_fn, write_video


class RolloutVideoCallback(L.Callback):
    """Write `<output_dir>/videos/epoch_<e>_<episode>.gif` for a fixed episode sample.

    Args:
        episodes: Habitat json.gz of the episodes (typically `${data.dir}/val.json.gz`).
        output_dir: run directory; videos go to its `videos/` folder.
        num_episodes: episodes per video round (round-robin over categories, seeded).
        every_n_epochs: record after the validation of every n-th epoch (0: never).
        k: top-k sampling (1 = greedy; `eval.sampling.k`).
        temperature: sampling temperature (`eval.sampling.temperature`).
        stop: the stop rule (`eval.stop`; ignav.models.inference.STOP_RULES).
        stop_head: the head rule's settings (`eval.stop_head`: tau, n).
        stop_prob: the prob rule's STOP probability threshold (`eval.stop_prob`).
        stop_detector: the detector rule's settings (`eval.stop_detector`: path, threshold, n,
            scan_*).
        seed: episode choice and per-episode RNG seed (`eval.online.seed`).
        sim: the `sim` config.
        fmt: gif | mp4 | auto.
        fps: frames per second.

    The `eval` settings left None take the eval group's defaults (ignav.schema.eval).
    """

    def __init__(
        self,
        episodes: str,
        output_dir: str,
        num_episodes: int = 2,
        every_n_epochs: int = 5,
        k: int | None = None,
        temperature: float | None = None,
        stop: str | None = None,
        stop_head: dict | None = None,
        stop_prob: float | None = None,
        stop_detector: dict | None = None,
        seed: int | None = None,
        sim: dict | None = None,
        fmt: str = "gif",
        fps: int = 8,
    ):
        super().__init__()
        self.episodes_path, self.output_dir = episodes, Path(output_dir)
        self.num_episodes, self.every_n_epochs = num_episodes, int(every_n_epochs)
        # The `eval` settings given (None: the eval group's default), as the agent reads them.
        self.eval = eval_settings(
            k=k, temperature=temperature, stop=stop, stop_head=stop_head, stop_prob=stop_prob,
            stop_detector=stop_detector, seed=seed,
        )  # fmt: skip
        check_stop_settings(self.eval)  # bad settings or a missing detector fail before training
        self.seed = settings_of(self.eval).online.seed
        self.sim, self.fmt, self.fps = dict(sim or {}), fmt, fps
        self.written: list[Path] = []

    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module) -> None:
        epoch = trainer.current_epoch
        if trainer.sanity_checking or not trainer.is_global_zero:
            return
        # every_n_epochs <= 0 turns videos off.
        if self.every_n_epochs <= 0 or (epoch + 1) % self.every_n_epochs:
            return
        episodes = load_eval_episodes(self.episodes_path, sim=self.sim)
        ids = set(picture_sample(episodes, self.num_episodes, self.seed))
        chosen = [e for e in episodes if e.episode_id in ids]
        agent = Agent.from_config(self.eval, pl_module, name="video")
        results = rollout(
            agent,
            chosen,
            make_env_factory(self.sim),
            batch_size=len(chosen),
            seed=self.seed,
            record=ids,
            frame_fn=topdown_frame_fn(),
        )
        paths = []
        for r in results:
            stem = (
                self.output_dir / "videos" / f"epoch_{epoch:03d}_{r.episode_id}".replace("/", "_")
            )
            paths.append(write_video(stem, r.frames, self.fps, self.fmt))
        self.written += paths
        for logger in trainer.loggers:
            if type(logger).__name__ == "WandbLogger":
                import wandb

                logger.experiment.log(
                    {
                        f"video/{p.stem.split('_', 2)[-1]}": wandb.Video(
                            str(p), format=p.suffix[1:]
                        )
                        for p in paths
                    },
                    commit=False,
                )
