"""DAgger for the stop alone: fine-tune the stop detector on the states the policy itself visits.

    python experiments/ladder/stop_detector_onpolicy.py collect RUN_DIR EPISODES OUT.npz RULE [N]
    python experiments/ladder/stop_detector_onpolicy.py finetune DETECTOR_DIR OUT_DIR A.npz [B.npz ...]

`collect` rolls the policy of RUN_DIR out on N (default 384) of EPISODES (train-split episodes
only: their labels come from the simulator) with the stop rule RULE (`oracle_view`: episodes go on
until the STOP region; `detector=<dir>@<threshold>`: the detector's own stops, so its false alarms
are among the states) and keeps every visited view within 3 m of the goal and every 4th one
further away, labelled with the STOP region (within 0.75 m, facing within 30 degrees of the goal
heading). `finetune` continues the detector at DETECTOR_DIR on half batches of those views and half
of fresh pairs around goal poses (as `python -m ignav.stop_detector` draws them), and writes a
detector directory that `eval.stop=detector eval.stop_detector.path=OUT_DIR` reads.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from ignav.agent import Agent
from ignav.dagger.rollout import RecordingEnv
from ignav.data.stop_pairs import StopPairConfig
from ignav.eval.checkpoints import load_learned_module
from ignav.eval.rollout import make_env_factory, rollout
from ignav.models.stop_detector import load_detector, save_detector
from ignav.models.stop_trainer import ChunkedPairs
from ignav.results import run_config
from ignav.sim.env import load_scene
from ignav.sim.episodes import load_episodes
from ignav.sim.experts import StopRegion, in_stop_region

NEAR_M, FAR_EVERY = 3.0, 4


def collect(run_dir: str, episodes: str, out: str, rule: str, n: int = 384) -> None:
    torch.set_num_threads(1)
    module = load_learned_module(run_dir)
    eps = load_episodes(episodes)
    eps = [eps[i] for i in np.random.default_rng(0).permutation(len(eps))[:n]]
    settings: dict = {"sampling": {"k": 2}, "stop": "oracle_view"}
    if rule != "oracle_view":
        path, threshold = rule.removeprefix("detector=").rsplit("@", 1)
        settings.update(
            stop="detector", stop_detector={"path": path, "threshold": float(threshold)}
        )
    agent = Agent.from_config(settings, module)
    make = make_env_factory(run_config(run_dir).sim)  # the training run's simulator
    region, kept = StopRegion(), {"obs": [], "goal_index": [], "label": [], "distance": []}
    goals: list[np.ndarray] = []

    def on_done(log):
        ep = log["episode"]
        _, nav = load_scene(ep.scene_id)
        field = nav.distance_field(ep.goal_position)
        g = len(goals)
        goals.append(log["goal_rgb"])
        for i, (rgb, (x, y), h) in enumerate(
            zip(log["rgb"], log["position"], log["heading"], strict=True)
        ):
            d = field.distance(x, y)
            if d < NEAR_M or i % FAR_EVERY == 0:
                kept["obs"].append(rgb)
                kept["goal_index"].append(g)
                kept["distance"].append(d)
                kept["label"].append(in_stop_region(d, h, ep.goal_heading, region))

    t = time.perf_counter()
    envs: list[RecordingEnv] = []

    def make_recording():
        envs.append(RecordingEnv(make(), on_done))
        return envs[-1]

    results = rollout(agent, eps, make_recording, batch_size=16, seed=0)
    for env in envs:  # the episodes still held (an env hands one over when it starts the next)
        env.flush()
    print(f"{len(results)} episodes, success {np.mean([r.success for r in results]):.3f}, "
          f"{len(kept['obs'])} views kept, {sum(kept['label'])} inside the region, "
          f"{time.perf_counter() - t:.0f} s")  # fmt: skip
    np.savez(
        out, obs=np.stack(kept["obs"]), goals=np.stack(goals),
        goal_index=np.array(kept["goal_index"]), label=np.array(kept["label"]),
        distance=np.array(kept["distance"], np.float32),
    )  # fmt: skip


def finetune(det_dir: str, out_dir: str, *npz: str, steps: int = 2000, batch: int = 64) -> None:
    torch.set_num_threads(1)
    torch.manual_seed(0)
    detector, manifest = load_detector(det_dir)
    detector.requires_grad_(True)
    detector.train()
    parts = [np.load(p) for p in npz]
    obs = np.concatenate([p["obs"] for p in parts])
    offsets = np.cumsum([0] + [len(p["goals"]) for p in parts[:-1]])
    goals = np.concatenate([p["goals"] for p in parts])
    gidx = np.concatenate([p["goal_index"] + o for p, o in zip(parts, offsets, strict=True)])
    label = np.concatenate([p["label"] for p in parts]).astype(np.float32)
    # Whole episodes' views held out by goal (the last tenth of the goals), the rest trained on.
    held = gidx >= int(0.9 * len(goals))
    train_idx, held_idx = np.flatnonzero(~held), np.flatnonzero(held)
    p = manifest["pairs"]
    pairs = StopPairConfig(
        goals_per_scene=p["goals_per_scene"], near=p["near"], far=p["far"],
        near_radius=p["near_radius"], behind=p.get("behind", 0), room=p.get("room", 0),
        behind_range=tuple(p.get("behind_range", (0.5, 5.0))), image_size=p["image_size"],
    )  # fmt: skip
    chunks = ChunkedPairs(pairs, manifest["scenes"]["train_range"], 16, batch // 2, seed=1)
    opt = torch.optim.AdamW(
        [{"params": detector.head.parameters(), "lr": 3e-4},
         {"params": detector.encoder.model.parameters(), "lr": 2e-4}], weight_decay=0.05,
    )  # fmt: skip
    rng = np.random.default_rng(0)
    region = StopRegion()
    t, losses = time.perf_counter(), []
    for step in range(steps):
        i = rng.choice(train_idx, batch // 2)
        o2, g2, y2 = chunks.batch(step, region)
        x = torch.cat([torch.from_numpy(obs[i]), o2])
        g = torch.cat([torch.from_numpy(goals[gidx[i]]), g2])
        y = torch.cat([torch.from_numpy(label[i]), y2])
        loss = F.binary_cross_entropy_with_logits(detector(x, g), y)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(detector.parameters(), 1.0)
        opt.step()
        losses.append(loss.item())
        if (step + 1) % 250 == 0:
            print(
                f"step {step + 1}: loss {np.mean(losses[-250:]):.3f} ({time.perf_counter() - t:.0f} s)",
                flush=True,
            )
    prob = detector.prob(
        torch.from_numpy(obs[held_idx]), torch.from_numpy(goals[gidx[held_idx]])
    ).numpy()
    y = label[held_idx] > 0.5
    figures = {"held_out_views": len(y), "inside": int(y.sum())}
    for thr in (0.5, 0.7):
        fire = prob >= thr
        figures[f"precision@{thr}"] = float((fire & y).sum() / max(fire.sum(), 1))
        figures[f"recall@{thr}"] = float((fire & y).sum() / max(y.sum(), 1))
        far = np.concatenate([p["distance"] for p in parts])[held_idx] >= 3.0
        figures[f"far_false_alarm@{thr}"] = float((fire & far).sum() / max(far.sum(), 1))
    print(json.dumps(figures))
    detector.requires_grad_(False)
    save_detector(detector.eval(), Path(out_dir), {
        **{k: v for k, v in manifest.items() if k != "arch"},
        "objective": manifest["objective"] + "; then fine-tuned on the policy's own visited views",
        "onpolicy": {"from": det_dir, "views": list(npz), "steps": steps, "batch": batch,
                     "held_out_on_policy": figures, "command": " ".join(sys.argv)},
    })  # fmt: skip


if __name__ == "__main__":
    cmd, args = sys.argv[1], sys.argv[2:]
    if cmd == "collect":
        collect(*args[:4], *(int(a) for a in args[4:5]))
    elif cmd == "finetune":
        finetune(*args)
    else:
        sys.exit(__doc__)
