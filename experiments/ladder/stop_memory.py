"""A stop that remembers the path: a GRU over the detector's per-step features, replayed offline.

    python experiments/ladder/stop_memory.py collect RUN_DIR DETECTOR_DIR EPISODES OUT.npz [N[@K]]
    python experiments/ladder/stop_memory.py fit TRAIN.npz[,MORE.npz] VAL.npz OUT_PREFIX [TEST.npz]

`collect` rolls the policy of RUN_DIR out on N (default all; N@K: the K-th block of N) of EPISODES
with the privileged `oracle_view` stop: an episode goes on until the agent stands in the goal's
STOP region (within 0.75 m, facing within 30 degrees of the goal heading) or its step limit. At
every step it keeps
what a camera-only stop could read: the stop detector's fused features of (view, goal image) and
its probability, the previous action, the policy's own STOP probability and the policy's own
reading of its context (the decoder's output at the step's token, which its actor reads); and the
simulator's label, whether a STOP there would succeed (within 1 m, any heading).

Until a camera-only stop fires, the policy's moves do not depend on the stop rule (every rule
samples top-k among the moves with the episode's own generator), so replaying a rule along these
trajectories is exact up to its first firing: success if a STOP there succeeds, a premature stop
otherwise. A rule that has not fired when the trajectory ends is counted as a failure, so the
replayed success is a lower bound of the rollout's (`unresolved` says how often that happened).

`fit` trains a GRU (128 hidden units) on the label at every step of the training episodes. Its
inputs per step are the previous action and the policy's STOP probability, plus, by
STOP_MEMORY_FEATURES: `1` (the default) the detector's features and logit, `0` the detector's
logit only, `policy` the policy's decoder output instead of anything of the detector's (a stop head
on the Transformer's own context). It
compares, by replay on the val episodes at several thresholds, the single-view detector against
the GRU. With TEST.npz it also replays the thresholds chosen on val there. Tables: OUT_PREFIX.md,
OUT_PREFIX.csv.
"""

from __future__ import annotations

import csv
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ignav.agent import Agent
from ignav.eval.checkpoints import load_learned_module
from ignav.eval.rollout import make_env_factory, rollout
from ignav.io import atomic_file
from ignav.models.stop_detector import load_detector
from ignav.results import run_config
from ignav.sim.episodes import load_episodes
from ignav.task import NUM_ACTIONS, STOP

THRESHOLDS = (0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)


class _Recorder:
    """Wraps an Agent: records the detector's reading of every step before the agent acts, and the
    label (the env's `stop_would_succeed` sensor, asked for beside the agent's own sensors)."""

    def __init__(self, agent: Agent, detector, episodes):
        self.agent, self.detector, self.name = agent, detector, agent.name
        self.sensors = {**agent.sensors, "stop_would_succeed": ("stop_would_succeed", {})}
        self.env_members = agent.env_members
        self.index = {ep.episode_id: i for i, ep in enumerate(episodes)}
        self.episode: dict[int, int] = {}  # slot -> episode index in the input list
        self.goal: dict[int, torch.Tensor] = {}
        self.prev: dict[int, int] = {}
        self.rows: dict[str, list] = {
            k: [] for k in ("ep", "feat", "logit", "prev", "p_stop", "hid", "label")
        }
        # The policy's decoder output at each row's newest token: the actor's input, caught on its
        # way in (policy.act pads the rows to one length and reads each at its own last step).
        policy = agent.policy
        self._h, self._lengths, act = None, None, policy.act
        policy.actor.register_forward_hook(lambda m, inp, out: setattr(self, "_h", inp[0]))

        def act_seen(goal, obs, prev_actions, lengths=None, **kw):
            self._lengths = lengths
            return act(goal, obs, prev_actions, lengths, **kw)

        policy.act = act_seen

    def reset(self, batch) -> None:
        for s, ep, goal in zip(batch["slot"], batch["episode"], batch["goal_rgb"], strict=True):
            self.episode[s] = self.index[ep.episode_id]
            self.goal[s] = torch.from_numpy(goal)
            self.prev[s] = STOP  # no previous action yet (STOP never precedes a step)
        self.agent.reset(batch)

    @torch.no_grad()
    def select_action(self, batch):
        slots = batch["slot"]
        views = torch.from_numpy(np.stack(batch["rgb"]))
        goals = torch.stack([self.goal[s] for s in slots])
        feat = self.detector.encoder.features(views, goals)
        logit = self.detector.head(feat).squeeze(-1)
        actions = self.agent.select_action(batch)
        p_stop = torch.softmax(self.agent.inference.last_logits.float(), -1)[:, STOP]
        h = self._h
        last = self._lengths - 1 if self._lengths is not None else torch.full((len(h),), -1)
        hid = h[torch.arange(len(h)), last.to(h.device)].float().cpu()  # [n, d]
        for i, s in enumerate(slots):
            self.rows["ep"].append(self.episode[s])
            self.rows["feat"].append(feat[i].numpy().astype(np.float16))
            self.rows["logit"].append(float(logit[i]))
            self.rows["prev"].append(self.prev[s])
            self.rows["p_stop"].append(float(p_stop[i]))
            self.rows["hid"].append(hid[i].numpy().astype(np.float16))
            self.rows["label"].append(bool(batch["stop_would_succeed"][i]))
            self.prev[s] = int(actions[i])
        return actions


def collect(run_dir: str, det_dir: str, episodes: str, out: str, n: str | None = None) -> None:
    """n: "N" (N episodes drawn with seed 0) or "N@K" (the K-th block of N of that draw)."""
    torch.set_num_threads(1)
    module = load_learned_module(run_dir)
    detector, _ = load_detector(det_dir)
    detector.eval()
    eps = load_episodes(episodes)
    if n is not None:
        size, _, block = n.partition("@")
        lo = int(size) * int(block or 0)
        draw = np.random.default_rng(0).permutation(len(eps))[lo : lo + int(size)]
        eps = [eps[i] for i in np.sort(draw)]
    agent = Agent.from_config({"sampling": {"k": 2}, "stop": "oracle_view"}, module)
    rec = _Recorder(agent, detector, eps)
    sim = run_config(run_dir).sim  # the training run's simulator
    t = time.perf_counter()
    results = rollout(rec, eps, make_env_factory(sim), batch_size=16, seed=0)
    r = rec.rows
    print(f"{len(results)} episodes, {len(r['ep'])} steps, {sum(r['label'])} where a STOP "
          f"succeeds, oracle_view success {np.mean([x.success for x in results]):.3f}, "
          f"{time.perf_counter() - t:.0f} s", flush=True)  # fmt: skip
    with atomic_file(Path(out)) as tmp, open(tmp, "wb") as f:
        np.savez(
            f, ep=np.array(r["ep"], np.int32), feat=np.stack(r["feat"]),
            logit=np.array(r["logit"], np.float32), prev=np.array(r["prev"], np.int8),
            p_stop=np.array(r["p_stop"], np.float32), hid=np.stack(r["hid"]),
            label=np.array(r["label"], bool),
        )  # fmt: skip


def _episodes(data) -> list[np.ndarray]:
    """Row indices of each episode, in step order (the rows of a slot are appended in order)."""
    ep = data["ep"]
    order = np.argsort(ep, kind="stable")
    bounds = np.flatnonzero(np.diff(ep[order])) + 1
    return np.split(order, bounds)


# What the GRU reads beside the previous action and p(STOP): 1 the detector's features and logit,
# 0 its logit only, policy the policy's decoder output (nothing of the detector's)
FEATURES = os.environ.get("STOP_MEMORY_FEATURES", "1")
if FEATURES not in ("0", "1", "policy"):
    sys.exit(f"error: STOP_MEMORY_FEATURES={FEATURES!r}: expected 1, 0 or policy")


def _inputs(data, rows: np.ndarray) -> torch.Tensor:
    """[t, D]: what FEATURES names, the previous action one-hot, the policy's p(STOP)."""
    prev = F.one_hot(torch.from_numpy(data["prev"][rows].astype(np.int64)), NUM_ACTIONS).float()
    if FEATURES == "policy":
        parts = [torch.from_numpy(data["hid"][rows].astype(np.float32))]
    else:
        parts = [torch.from_numpy(data["feat"][rows].astype(np.float32))] if FEATURES == "1" else []
        parts.append(torch.from_numpy(data["logit"][rows])[:, None] / 4)
    parts += [prev, torch.from_numpy(data["p_stop"][rows])[:, None]]
    return torch.cat(parts, dim=1)


class MemoryStop(nn.Module):
    def __init__(self, d_in: int, hidden: int = 128):
        super().__init__()
        self.inp = nn.Sequential(nn.LayerNorm(d_in), nn.Linear(d_in, hidden), nn.GELU())
        self.gru = nn.GRU(hidden, hidden, batch_first=True)
        self.out = nn.Linear(2 * hidden, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # [B,t,D] -> logits [B,t]
        h = self.inp(x)
        m, _ = self.gru(h)
        return self.out(torch.cat([h, m], -1)).squeeze(-1)


def _batches(seqs, labels, size, rng):
    order = rng.permutation(len(seqs))
    for i in range(0, len(order), size):
        idx = order[i : i + size]
        x = nn.utils.rnn.pad_sequence([seqs[j] for j in idx], batch_first=True)
        y = nn.utils.rnn.pad_sequence([labels[j] for j in idx], batch_first=True)
        mask = nn.utils.rnn.pad_sequence(
            [torch.ones(len(labels[j])) for j in idx], batch_first=True
        )
        yield x, y, mask


def replay(probs: list[np.ndarray], labels: list[np.ndarray], threshold: float) -> dict:
    """Outcome of "STOP at the first step whose probability reaches the threshold" per episode."""
    succ = prem = unresolved = 0
    for p, y in zip(probs, labels, strict=True):
        fire = np.flatnonzero(p >= threshold)
        if not len(fire):
            unresolved += 1
        elif y[fire[0]]:
            succ += 1
        else:
            prem += 1
    n = len(probs)
    return {"success": succ / n, "premature": prem, "unresolved": unresolved, "episodes": n}


def _load(paths: str) -> list[dict]:
    return [dict(np.load(p)) for p in paths.split(",")]


def fit(train: str, val: str, out: str, test: str | None = None, epochs: int = 12) -> None:
    torch.set_num_threads(2)
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    seqs, labels = [], []
    for data in _load(train):
        for rows in _episodes(data):
            seqs.append(_inputs(data, rows))
            labels.append(torch.from_numpy(data["label"][rows].astype(np.float32)))
    pos = float(sum(y.sum() for y in labels)) / sum(len(y) for y in labels)
    print(f"train: {len(seqs)} episodes, {sum(len(y) for y in labels)} steps, {pos:.4f} positive")
    splits = {"val": _load(val)[0]}
    if test:
        splits["test"] = _load(test)[0]
    views = {}
    for name, data in splits.items():
        eps = _episodes(data)
        views[name] = ([_inputs(data, r) for r in eps], [data["label"][r] for r in eps],
                       [1 / (1 + np.exp(-data["logit"][r])) for r in eps])  # fmt: skip
    model = MemoryStop(seqs[0].shape[1])
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3, weight_decay=0.01)
    weight = torch.tensor(min(20.0, (1 - pos) / max(pos, 1e-6)) ** 0.5)  # a moderate pos. weight

    def probs_of(xs):
        model.eval()
        with torch.no_grad():
            return [torch.sigmoid(model(x[None]))[0].numpy() for x in xs]

    best = None
    for epoch in range(epochs):
        model.train()
        t, losses = time.perf_counter(), []
        for x, y, mask in _batches(seqs, labels, 16, rng):
            loss = F.binary_cross_entropy_with_logits(
                model(x), y, reduction="none", pos_weight=weight
            )
            loss = (loss * mask).sum() / mask.sum()
            opt.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(model.parameters(), 1.0)
            opt.step()
            losses.append(loss.item())
        xs, ys, _ = views["val"]
        p = probs_of(xs)
        score = max(replay(p, ys, th)["success"] for th in THRESHOLDS)
        print(f"epoch {epoch}: loss {np.mean(losses):.4f}, val replay best {score:.3f} "
              f"({time.perf_counter() - t:.0f} s)", flush=True)  # fmt: skip
        if best is None or score > best[0]:
            best = (score, epoch, {k: v.clone() for k, v in model.state_dict().items()})
    model.load_state_dict(best[2])
    rows = []
    chosen = {}
    for rule in ("detector (one view)", f"memory GRU (epoch {best[1]}, chosen on val)"):
        for name in splits:
            xs, ys, det = views[name]
            p = det if rule.startswith("detector") else probs_of(xs)
            ths = THRESHOLDS if name == "val" else [chosen[rule]]
            results = [(th, replay(p, ys, th)) for th in ths]
            if name == "val":
                chosen[rule] = max(results, key=lambda r: r[1]["success"])[0]
            for th, r in results:
                rows.append({"rule": rule, "split": name, "threshold": th,
                             "success": round(100 * r["success"], 1), "premature": r["premature"],
                             "unresolved": r["unresolved"], "episodes": r["episodes"]})  # fmt: skip
    with atomic_file(Path(out + ".csv")) as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    lines = ["| rule | split | threshold | replayed success | premature | unresolved | episodes |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    lines += [f"| {r['rule']} | {r['split']} | {r['threshold']} | {r['success']} | {r['premature']} "
              f"| {r['unresolved']} | {r['episodes']} |" for r in rows]  # fmt: skip
    with atomic_file(Path(out + ".md")) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] not in ("collect", "fit"):
        sys.exit(__doc__)
    if sys.argv[1] == "collect":
        a = sys.argv[2:]
        collect(*a[:4], a[4] if len(a) > 4 else None)
    else:
        fit(*sys.argv[2:])
