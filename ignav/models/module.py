"""GCBCModule: the LightningModule that trains a policy by goal-conditioned behaviour cloning.

It owns the frozen encoder (built from its config; used when a batch carries images instead of
cached features, and by online rollouts via `encode`), the policy (built from its config with the
encoder's feature width), masked cross-entropy, and accuracy overall and per path type x difficulty.
All constructor arguments are plain config dicts saved as hyperparameters, so
`GCBCModule.load_from_checkpoint(path)` rebuilds the whole model by itself.

Checkpoints carry no encoder weights: FrozenEncoder drops them from its state_dict and refills them
from the rebuilt encoder on load (random-weight encoders are seeded, pretrained ones load from their
path), so checkpoints stay small and loading stays strict for everything else.

A resumed run must end with the same weights as an uninterrupted one: the sampler seeds each epoch
itself, and the global RNG state (dropout) is saved in every checkpoint and restored when training
resumes (not when a checkpoint is merely loaded for evaluation).

With `distance_weight > 0` the policy gets a goal-distance head (ignav.models.policy), trained
jointly: loss = cross-entropy + distance_weight * smooth-L1 between the predicted and the true
log1p geodesic distance (the batches' `goal_distance`, metres) over the real steps; `{stage}/
distance_mae` logs the error in metres. 0 (the default) is the paper's model, without the head, and
checkpoints saved before the setting existed load as that.
"""

from __future__ import annotations

import random
import warnings

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from hydra.utils import instantiate
from lightning.pytorch.utilities import rank_zero_info
from omegaconf import DictConfig, OmegaConf

from ignav.errors import IgnavError
from ignav.models.encoder import build_encoder
from ignav.models.metrics import GroupAccuracy
from ignav.models.policy import distance_from_log, distance_target
from ignav.task import DIFFICULTIES, GROUPS


def _plain(cfg):
    return OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else cfg


def _numpy_state() -> tuple:
    kind, key, pos, has_gauss, gauss = np.random.get_state()
    return (kind, key.tolist(), int(pos), int(has_gauss), float(gauss))


class GCBCModule(L.LightningModule):
    """Goal-conditioned behaviour cloning of expert actions over windows of T steps.

    Args:
        encoder: FrozenEncoder config (with `_target_`).
        policy: policy config (with `_target_`); feature_dim and context_length are filled in.
        optimizer: optimizer config with `_partial_: true` (AdamW lr 1e-4, wd 0.01 by default).
        scheduler: epoch-wise LR scheduler config with `_partial_: true`, or None.
        context_length: window length T.
        distance_weight: weight of the goal-distance loss; > 0 adds the head, 0 is the paper's model.
    """

    def __init__(
        self,
        encoder: dict,
        policy: dict,
        optimizer: dict,
        scheduler: dict | None = None,
        context_length: int = 8,
        distance_weight: float = 0.0,
    ):
        super().__init__()
        encoder, policy, optimizer, scheduler = map(_plain, (encoder, policy, optimizer, scheduler))
        self.save_hyperparameters(
            {
                "encoder": encoder,
                "policy": policy,
                "optimizer": optimizer,
                "scheduler": scheduler,
                "context_length": context_length,
                "distance_weight": float(distance_weight),
            }
        )
        if not float(distance_weight) >= 0:
            raise IgnavError(f"model.distance_weight={distance_weight} must be >= 0 (0: no head)")
        self.distance_weight = float(distance_weight)
        head = {"distance_head": True} if self.distance_weight > 0 else {}
        self.encoder = build_encoder(encoder)  # unwraps the IgnavError Hydra would wrap
        self.encoder.requires_grad_(False)
        self.policy = instantiate(
            policy, feature_dim=self.encoder.dim, context_length=context_length, **head
        )
        self.context_length = context_length
        self.train_acc = GroupAccuracy(len(GROUPS))
        self.val_acc = GroupAccuracy(len(GROUPS))
        self.test_acc = GroupAccuracy(len(GROUPS))
        self._resume_rng: dict | None = None
        self._distance: torch.Tensor | None = None  # the last step's predicted distances [B, T]

    # --- model -------------------------------------------------------------------------------------

    @torch.no_grad()
    def encode(self, images: torch.Tensor) -> torch.Tensor:
        """Frozen-encoder features [B, D] float32 of uint8 images [B,H,W,3]."""
        return self.encoder(images.to(self.device))

    def _inputs(self, batch: dict) -> tuple[torch.Tensor, torch.Tensor]:
        if "goal" in batch:
            return batch["goal"].float(), batch["obs"].float()
        obs_rgb = batch["obs_rgb"]  # [B, T, H, W, 3] uint8
        B, T = obs_rgb.shape[:2]
        obs = self.encode(obs_rgb.flatten(0, 1)).view(B, T, -1)
        return self.encode(batch["goal_rgb"]), obs

    def forward(self, batch: dict) -> torch.Tensor:
        """Logits [B, T, 4] for a batch of windows."""
        goal, obs = self._inputs(batch)
        return self.policy(goal, obs, batch["prev_actions"])

    def _step(self, batch: dict, stage: str):
        mask = batch["mask"]
        distance = None
        if self.distance_weight > 0:
            if "goal_distance" not in batch:
                raise IgnavError(
                    "model.distance_weight > 0 needs goal distances in the batches: "
                    "datamodule.goal_distance=true (ignav.train sets it)"
                )
            goal, obs = self._inputs(batch)
            logits, log_d = self.policy.heads(goal, obs, batch["prev_actions"])
            true_d = batch["goal_distance"]
            real = mask & torch.isfinite(true_d)
            d_loss = F.smooth_l1_loss(log_d[real], distance_target(true_d[real]))
            distance = distance_from_log(log_d)  # [B, T] metres
            loss = F.cross_entropy(logits[mask], batch["target"][mask])
            bs = int(mask.shape[0])
            sync = stage != "train"
            mae = (distance[real] - true_d[real]).abs().mean()
            self.log(f"{stage}/distance_loss", d_loss, batch_size=bs, sync_dist=sync)
            self.log(f"{stage}/distance_mae", mae, batch_size=bs, sync_dist=sync)
            loss = loss + self.distance_weight * d_loss
        else:
            logits = self(batch)  # [B, T, 4]
            loss = F.cross_entropy(logits[mask], batch["target"][mask])
        self._distance = distance
        preds = logits.argmax(dim=-1)
        group = batch["path_type"] * len(DIFFICULTIES) + batch["difficulty"]
        metric = getattr(self, f"{stage}_acc")
        metric.update(preds, batch["target"], mask, group)
        bs = int(mask.shape[0])
        self.log(f"{stage}/loss", loss, prog_bar=True, batch_size=bs, sync_dist=stage != "train")
        return loss, preds, group

    def training_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        loss, _, _ = self._step(batch, "train")
        if not torch.isfinite(loss):
            # Stop before the step is applied, so the last checkpoint on disk is the last good one.
            raise IgnavError(
                f"training loss became {loss.item()} at epoch {self.current_epoch}, step "
                f"{self.global_step}; stopped. Last good checkpoint: {self._last_ckpt()} "
                "(try a lower model.optimizer.lr)"
            )
        return loss

    def _last_ckpt(self) -> str:
        for cb in getattr(self._trainer, "checkpoint_callbacks", []):
            if cb.monitor is None and cb.best_model_path:
                return cb.best_model_path  # the monitor-less checkpoint is the latest one
        return "none saved yet"

    def validation_step(self, batch: dict, batch_idx: int) -> None:
        self._step(batch, "val")

    def test_step(self, batch: dict, batch_idx: int) -> dict:
        _, preds, group = self._step(batch, "test")
        # Returned for callbacks (per-window-index accuracy, confusion matrix, distance report).
        out = {"preds": preds, "group": group}
        if self._distance is not None:
            out["distance"] = self._distance
        return out

    def _log_accuracy(self, stage: str, reset: bool = True) -> None:
        metric = getattr(self, f"{stage}_acc")
        if not metric.update_called:
            return
        result = metric.compute()  # synced across processes
        self.log(f"{stage}/acc", result["overall"].float(), prog_bar=True)
        if stage != "train":
            for name, acc, n in zip(GROUPS, result["groups"], result["total"]):
                if n > 0:
                    self.log(f"{stage}/acc/{name}", acc.float())
        if reset:
            metric.reset()

    def on_train_epoch_end(self) -> None:
        self._log_accuracy("train")

    def on_validation_epoch_end(self) -> None:
        self._log_accuracy("val")

    def on_test_epoch_start(self) -> None:
        self.test_acc.reset()

    def on_test_epoch_end(self) -> None:
        self._log_accuracy("test", reset=False)

    # --- optimisation ------------------------------------------------------------------------------

    def configure_optimizers(self):
        """AdamW (partial from config) on the policy; weight decay on matrices only (nanoGPT)."""
        params = [p for p in self.policy.parameters() if p.requires_grad]
        decay = [p for p in params if p.dim() >= 2]
        no_decay = [p for p in params if p.dim() < 2]
        opt_factory = instantiate(self.hparams.optimizer)
        wd = opt_factory.keywords.get("weight_decay", 0.0)
        optimizer = opt_factory(
            [{"params": decay, "weight_decay": wd}, {"params": no_decay, "weight_decay": 0.0}]
        )
        if not self.hparams.scheduler:
            return optimizer
        scheduler = instantiate(self.hparams.scheduler)(optimizer)
        return {
            "optimizer": optimizer,
            "lr_scheduler": {"scheduler": scheduler, "interval": "epoch"},
        }

    def on_fit_start(self) -> None:
        # The frozen encoder stays in eval mode on purpose; Lightning would warn about it.
        warnings.filterwarnings("ignore", message=r"Found \d+ module\(s\) in eval mode")
        n = self.policy.num_parameters()
        rank_zero_info(
            f"policy {type(self.policy).__name__}: {n:,} trainable parameters (encoder excluded)"
        )
        for logger in self.loggers:
            logger.log_hyperparams({"model/params_trainable": n})

    def on_train_epoch_start(self) -> None:
        lr = self.trainer.optimizers[0].param_groups[0]["lr"]
        self.log("train/lr", lr, on_step=False, on_epoch=True)

    # --- checkpoints -------------------------------------------------------------------------------

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        # Belt and braces: FrozenEncoder already drops its weights; nothing under encoder. may leak.
        sd = checkpoint["state_dict"]
        for key in [k for k in sd if k.startswith("encoder.")]:
            del sd[key]
        checkpoint["ignav_rng"] = {
            "torch": torch.get_rng_state(),
            # Plain types only, so checkpoints load with torch.load(weights_only=True).
            "numpy": _numpy_state(),
            "python": random.getstate(),
        }

    def on_load_checkpoint(self, checkpoint: dict) -> None:
        self._resume_rng = checkpoint.get("ignav_rng")
        # Check shapes here so a checkpoint of another model gives a clear message, not a traceback.
        own = self.state_dict()
        theirs = checkpoint["state_dict"]
        bad = [
            f"{k}: checkpoint {tuple(v.shape)} vs model {tuple(own[k].shape)}"
            for k, v in theirs.items()
            if k in own and tuple(v.shape) != tuple(own[k].shape)
        ]
        missing = sorted(set(own) - set(theirs))
        unexpected = sorted(set(theirs) - set(own))
        if bad or missing or unexpected:
            detail = "; ".join(bad[:3] + [f"missing {k}" for k in missing[:3]])
            detail += "".join(f"; unexpected {k}" for k in unexpected[:3])
            raise IgnavError(
                f"checkpoint does not match the configured model ({detail}); resume with the "
                "model config it was trained with (its run directory's config.yaml)"
            )

    def on_train_start(self) -> None:
        if self._resume_rng is not None:
            rng, self._resume_rng = self._resume_rng, None
            torch.set_rng_state(rng["torch"])
            kind, key, *rest = rng["numpy"]
            np.random.set_state((kind, np.asarray(key, dtype=np.uint32), *rest))
            random.setstate(rng["python"])
