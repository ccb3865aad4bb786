"""GCBCModule: the LightningModule that trains a policy by goal-conditioned behaviour cloning.

It owns the encoder (built from its config; used when a batch carries images instead of cached
features, and by online rollouts via `encode`), the policy (built from its config with the
encoder's feature width), masked cross-entropy, and accuracy overall and per path type x difficulty.
All constructor arguments are plain config dicts saved as hyperparameters, so
`GCBCModule.load_from_checkpoint(path)` rebuilds the whole model by itself.

`inputs` (`model.inputs`) names per-step extra policy inputs (ignav.task.STEP_INPUTS: the
privileged `goal_pose`, the `collided` bump sensor); the policy is then built with their width and
reads `batch["step_inputs"]`. `episode_state` (`model.episode_state`, recurrent policies only) makes
rollouts carry the policy's hidden state over whole episodes. Both are hyper-parameters, so the
checkpoint records them and `ignav.evaluate` rebuilds the same inputs and memory.

Checkpoints carry no frozen-encoder weights: a frozen encoder drops them from its state_dict and
refills them from the rebuilt encoder on load (random-weight encoders are seeded, pretrained ones load
from their path), so checkpoints stay small and loading stays strict for everything else.

End to end (`encoder.trainable=true`, batches of images): the encoder trains with the policy (one
optimiser, the same weight-decay rule), training batches pass through the encoder's augmentation
(drawn from a generator seeded by the augmentation seed and the global step), and checkpoints hold
the encoder's weights, so evaluating one uses the trained encoder. A goal-fused encoder encodes each
observation with its episode's goal image and the goal token as (goal, goal).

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
from ignav.sim.step_inputs import CAMERA_INPUTS, check_step_inputs, step_input_dim
from ignav.task import DIFFICULTIES, GROUPS


def _plain(cfg):
    return OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else cfg


def trainable_source_error() -> str:
    """The one message for a trainable encoder fed cached features."""
    return (
        "encoder.trainable=true trains the encoder from images, but datamodule.source=features "
        "serves cached features; add datamodule.source=images (or set encoder.trainable=false)"
    )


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
        inputs: per-step extra policy inputs (names of ignav.task.STEP_INPUTS; [] = the paper's model).
        episode_state: at rollout, carry a recurrent policy's hidden state over whole episodes.
        distance_weight: weight of the goal-distance loss; > 0 adds the head, 0 is the paper's model.
        localizer: the goal localiser (ignav.localize name) behind a camera input
            (`goal_estimate`, `goal_tracked`), in training and online alike (None: none).
        localizer_key: its settings' cache key (ignav.localize.cache.settings_key), recorded by
            ignav.training so that a rollout with other settings is refused (None: unrecorded).
    """

    def __init__(
        self,
        encoder: dict,
        policy: dict,
        optimizer: dict,
        scheduler: dict | None = None,
        context_length: int = 8,
        inputs: list | tuple | None = (),
        episode_state: bool = False,
        distance_weight: float = 0.0,
        localizer: str | None = None,
        localizer_key: str | None = None,
    ):
        super().__init__()
        inputs = check_step_inputs(_plain(inputs))
        camera = [n for n in inputs if n in CAMERA_INPUTS]
        if camera and not localizer:
            raise IgnavError(
                f"model.inputs=[{camera[0]}] needs a goal localiser: set model.localizer=geometric "
                "(or learned)"
            )
        encoder, policy, optimizer, scheduler = map(_plain, (encoder, policy, optimizer, scheduler))
        self.save_hyperparameters(
            {
                "encoder": encoder,
                "policy": policy,
                "optimizer": optimizer,
                "scheduler": scheduler,
                "context_length": context_length,
                "inputs": inputs,
                "episode_state": bool(episode_state),
                "distance_weight": float(distance_weight),
                "localizer": None if localizer is None else str(localizer),
                "localizer_key": localizer_key,
            }
        )
        if not float(distance_weight) >= 0:
            raise IgnavError(f"model.distance_weight={distance_weight} must be >= 0 (0: no head)")
        self.distance_weight = float(distance_weight)
        head = {"distance_head": True} if self.distance_weight > 0 else {}
        self.encoder = build_encoder(encoder)  # unwraps the IgnavError Hydra would wrap
        self.encoder_trainable = bool(getattr(self.encoder, "trainable", False))
        self.goal_fused = bool(getattr(self.encoder, "goal_fused", False))
        if not self.encoder_trainable:
            self.encoder.requires_grad_(False)
        extra = {"step_inputs_dim": step_input_dim(inputs)} if inputs else {}
        self.policy = instantiate(
            policy,
            feature_dim=self.encoder.dim,
            context_length=context_length,
            **extra,
            **head,
        )
        self.context_length = context_length
        self.inputs = inputs
        self.localizer = None if localizer is None else str(localizer)
        self.episode_state = bool(episode_state)
        if self.episode_state and not callable(getattr(self.policy, "step", None)):
            raise IgnavError(
                f"model.episode_state=true needs a recurrent policy (model=gru); "
                f"{type(self.policy).__name__} decodes T-step windows"
            )
        self.train_acc = GroupAccuracy(len(GROUPS))
        self.val_acc = GroupAccuracy(len(GROUPS))
        self.test_acc = GroupAccuracy(len(GROUPS))
        self._resume_rng: dict | None = None

    # --- model -------------------------------------------------------------------------------------

    @torch.no_grad()
    def encode(self, images: torch.Tensor, goals: torch.Tensor | None = None) -> torch.Tensor:
        """Encoder features [B, D] float32 of uint8 images [B,H,W,3] (no gradients).

        A goal-fused encoder needs each image's goal image `goals` [B,H,W,3]; a per-image encoder
        ignores it."""
        return self._encode(images, goals)

    def _encode(self, images: torch.Tensor, goals: torch.Tensor | None = None) -> torch.Tensor:
        if self.goal_fused:
            if goals is None:
                raise ValueError(f"encoder {self.encoder.name} is goal-fused: pass the goals")
            return self.encoder.features(images.to(self.device), goals.to(self.device))
        return self.encoder.features(images.to(self.device))

    def _inputs(self, batch: dict) -> tuple[torch.Tensor, torch.Tensor]:
        if "goal" in batch:
            if self.encoder_trainable:
                raise IgnavError(trainable_source_error())
            return batch["goal"].float(), batch["obs"].float()
        obs_rgb, goal_rgb = batch["obs_rgb"], batch["goal_rgb"]  # [B,T,H,W,3], [B,H,W,3] uint8
        B, T = obs_rgb.shape[:2]
        obs_rgb = obs_rgb.flatten(0, 1)
        augment = getattr(self.encoder, "augment", None)
        if self.training and augment is not None and augment.enabled:
            gen = augment.generator(self.global_step)
            obs_rgb, goal_rgb = augment(obs_rgb, gen), augment(goal_rgb, gen)
        with torch.set_grad_enabled(self.encoder_trainable and torch.is_grad_enabled()):
            goals = goal_rgb.repeat_interleave(T, dim=0) if self.goal_fused else None
            obs = self._encode(obs_rgb, goals).view(B, T, -1)
            return self._encode(goal_rgb, goal_rgb), obs

    def forward(self, batch: dict) -> torch.Tensor:
        """Logits [B, T, 4] for a batch of windows."""
        return self.policy(*self._policy_inputs(batch))

    def _policy_inputs(self, batch: dict) -> tuple:
        """(goal, obs, prev_actions[, step_inputs]): the policy's arguments for a batch."""
        goal, obs = self._inputs(batch)
        if not self.inputs:
            return goal, obs, batch["prev_actions"]
        if "step_inputs" not in batch:
            raise IgnavError(
                f"the model takes model.inputs={self.inputs} but the batch has no step_inputs "
                "(build the datamodule with inputs=model.inputs)"
            )
        return goal, obs, batch["prev_actions"], batch["step_inputs"].float()

    def _step(self, batch: dict, stage: str):
        mask = batch["mask"]
        bs, sync = int(mask.shape[0]), stage != "train"
        if self.distance_weight > 0 and "goal_distance" not in batch:
            raise IgnavError(
                "model.distance_weight > 0 needs goal distances in the batches: "
                "datamodule.goal_distance=true (ignav.train sets it)"
            )
        if self.distance_weight > 0:
            logits, log_d = self.policy.heads(*self._policy_inputs(batch))  # [B,T,4], [B,T]
        else:  # a policy without the head need only have `forward` (the Policy protocol)
            logits, log_d = self(batch), None
        loss = F.cross_entropy(logits[mask], batch["target"][mask])
        distance = None  # [B, T] predicted metres, for the test callbacks
        if log_d is not None:
            true_d = batch["goal_distance"]
            real = mask & torch.isfinite(true_d)
            d_loss = F.smooth_l1_loss(log_d[real], distance_target(true_d[real]))
            distance = distance_from_log(log_d)
            mae = (distance[real] - true_d[real]).abs().mean()
            self.log(f"{stage}/distance_loss", d_loss, batch_size=bs, sync_dist=sync)
            self.log(f"{stage}/distance_mae", mae, batch_size=bs, sync_dist=sync)
            loss = loss + self.distance_weight * d_loss
        preds = logits.argmax(dim=-1)
        group = batch["path_type"] * len(DIFFICULTIES) + batch["difficulty"]
        metric = getattr(self, f"{stage}_acc")
        metric.update(preds, batch["target"], mask, group)
        self.log(f"{stage}/loss", loss, prog_bar=True, batch_size=bs, sync_dist=sync)
        return loss, preds, group, distance

    def training_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        loss, _, _, _ = self._step(batch, "train")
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
        _, preds, group, distance = self._step(batch, "test")
        # Returned for callbacks (per-window-index accuracy, confusion matrix, distance report).
        out = {"preds": preds, "group": group}
        if distance is not None:
            out["distance"] = distance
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
        if self.encoder_trainable:
            params += [p for p in self.encoder.parameters() if p.requires_grad]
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
        if self.encoder_trainable:
            n_enc = sum(p.numel() for p in self.encoder.parameters() if p.requires_grad)
            rank_zero_info(
                f"policy {type(self.policy).__name__}: {n:,} trainable parameters, encoder "
                f"{self.encoder.name} (trained end to end): {n_enc:,}"
            )
            n += n_enc
        else:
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
        # Belt and braces: a frozen encoder already drops its weights; nothing under encoder. may
        # leak. A trainable encoder's weights are part of the model and stay.
        sd = checkpoint["state_dict"]
        for key in [k for k in sd if k.startswith("encoder.") and not self.encoder_trainable]:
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
