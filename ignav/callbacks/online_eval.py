"""Periodic online evaluation during training: a small fixed, seeded episode list every n epochs.

It runs the same path as `python -m ignav.evaluate`: an ignav.agent.Agent (the module's encoder, then
ignav.models.inference.PolicyInference) in ignav.eval.rollout, whose results carry the env's measures.

Logs `val/online_success` and `val/online_spl` (and SoftSPL) at the end of validation, so a
`ModelCheckpoint(monitor="val/online_success", mode="max")` can select checkpoints on online
success (conf/callbacks/online_eval.yaml does so). On epochs without a rollout the last figures are
logged again: ModelCheckpoint needs its monitor every validation, and an unchanged value never beats
the best one, so no checkpoint is saved for a stale figure. Under DDP each process rolls out its share
of the episodes and the sums are reduced, so every process logs the same figures.
"""

from __future__ import annotations

import lightning as L
import torch

from ignav.agent import Agent, check_stop_settings, eval_settings, settings_of
from ignav.eval.episodes import load_eval_episodes
from ignav.eval.rollout import make_env_factory, rollout


class OnlineEvalCallback(L.Callback):
    """Roll out the policy on a fixed episode sample every `every_n_epochs` and log Success/SPL.

    Args:
        episodes: Habitat json.gz of the episodes (typically `${data.dir}/val.json.gz`).
        num_per_category: seeded sample size per path type x difficulty (None: every episode).
        every_n_epochs: roll out after the validation of every n-th epoch (and the first).
        batch_size: environments stepping together (`eval.online.batch_size`).
        k: top-k sampling (1 = greedy; `eval.sampling.k`).
        temperature: sampling temperature (`eval.sampling.temperature`).
        stop: the stop rule (`eval.stop`; ignav.models.inference.STOP_RULES).
        stop_head: the head rule's settings (`eval.stop_head`: tau, n).
        stop_prob: the prob rule's STOP probability threshold (`eval.stop_prob`).
        stop_detector: the detector rule's settings (`eval.stop_detector`: path, threshold, n,
            scan_*).
        seed: episode sample and per-episode RNG seed (fixed: every evaluation sees the same list;
            `eval.online.seed`).
        sim: the `sim` config (image size, FOV, step limits, success distance).
        prefix: metric name prefix.

    The `eval` settings left None take the eval group's defaults (ignav.schema.eval).
    """

    def __init__(
        self,
        episodes: str,
        num_per_category: int | None = 2,
        every_n_epochs: int = 1,
        batch_size: int | None = None,
        k: int | None = None,
        temperature: float | None = None,
        stop: str | None = None,
        stop_head: dict | None = None,
        stop_prob: float | None = None,
        stop_detector: dict | None = None,
        seed: int | None = None,
        sim: dict | None = None,
        prefix: str = "val/online_",
    ):
        super().__init__()
        self.episodes_path, self.num_per_category = episodes, num_per_category
        self.every_n_epochs = max(1, int(every_n_epochs))
        # The `eval` settings given (None: the eval group's default), as the agent reads them.
        self.eval = eval_settings(
            k=k, temperature=temperature, stop=stop, stop_head=stop_head, stop_prob=stop_prob,
            stop_detector=stop_detector, batch_size=batch_size, seed=seed,
        )  # fmt: skip
        check_stop_settings(self.eval)  # bad settings or a missing detector fail before training
        online = settings_of(self.eval).online
        self.batch_size, self.seed = online.batch_size, online.seed
        self.sim = dict(sim or {})
        self.prefix = prefix
        self._episodes: list | None = None
        self.last: dict[str, float] | None = None
        self.history: list[dict] = []

    def episodes(self) -> list:
        """The fixed episode sample (loaded on first use: the data may be built after __init__)."""
        if self._episodes is None:
            self._episodes = load_eval_episodes(
                self.episodes_path, self.num_per_category, self.seed, self.sim
            )
        return self._episodes

    def _due(self, epoch: int) -> bool:
        return epoch == 0 or (epoch + 1) % self.every_n_epochs == 0

    def evaluate(self, trainer: L.Trainer, pl_module) -> dict[str, float]:
        """Roll out this process's share of the episodes; reduce sums over processes."""
        eps = self.episodes()[trainer.global_rank :: trainer.world_size]
        agent = Agent.from_config(self.eval, pl_module, name="online")
        results = rollout(
            agent,
            eps,
            make_env_factory(self.sim),
            batch_size=self.batch_size,
            seed=self.seed,
        )
        keys = ("success", "spl", "soft_spl")
        sums = torch.tensor(
            [[sum(getattr(r, m) for r in results) for m in keys] + [len(results)]],
            dtype=torch.float64,
            device=pl_module.device,
        )
        sums = trainer.strategy.reduce(sums, reduce_op="sum")
        n = float(sums[0, -1])
        return {m: float(sums[0, i]) / max(n, 1.0) for i, m in enumerate(keys)}

    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module) -> None:
        if trainer.sanity_checking:
            return
        epoch = trainer.current_epoch
        if self._due(epoch) or self.last is None:
            self.last = self.evaluate(trainer, pl_module)
            self.history.append({"epoch": epoch, **self.last})
        for m, v in self.last.items():
            pl_module.log(f"{self.prefix}{m}", v, prog_bar=(m == "success"), sync_dist=False)

    def state_dict(self) -> dict:
        return {"last": self.last, "history": self.history}

    def load_state_dict(self, state_dict: dict) -> None:
        self.last = state_dict.get("last")
        self.history = list(state_dict.get("history", []))
