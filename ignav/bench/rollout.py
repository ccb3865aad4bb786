"""`python -m ignav.bench rollout`: batched online-rollout throughput and where its time goes.

Runs the real rollout loop (ignav.eval.rollout) with a learned agent (the paper's decoder, L=12,
d=384, random weights) over GridHouse test-scene episodes for 1, 8 and 32 parallel environments,
with two encoders: `tiny` and ViT-S (dinov2_vits14_reg, random weights, bf16), on the goal image
alone (`goal=image`; `python -m ignav.bench tracking` adds the localiser and tracker). The headline
keys (steps_per_s, encoder_share, batch_speedup) are ViT-S's; the tiny encoder's figures and the share of
time in simulation / encoding / decoding per encoder at each batch size are reported beside them.
A step is one agent step (one env step). Figures are steady state: an episode ends at STOP or a short
step limit and its slot is refilled at once, so every measured batched step has all slots busy. Each
figure is the best of a few repeats, since other jobs on shared cores only ever slow a run down.

With `--context 8,16,32,64` the tiny-encoder agent is also timed per context length T (the policy
built with T positions) at 8 parallel envs, after T warm-up steps so that contexts are full and
with a step limit of 2T: `steps_per_s_per_T` and `decode_share_per_T`.

`run(encoders=...)` measures other encoders (name -> train-config overrides); the last one gives
the headline keys. `tiny=True` is a smoke test of seconds (1 and 2 envs, a small decoder, a few
steps; figures meaningless); `budget` (an `ignav.bench.budget.Budget`) stops before the next
(encoder, batch size) once spent, after the first (`stopped_early` says where; figures not
measured are absent and the headline keys are null).
"""

from __future__ import annotations

import time

import torch

import ignav.schema  # noqa: F401  (the structured config groups, for compose)
from ignav.task import DIFFICULTIES, PATH_TYPES

BATCH_SIZES = (1, 8, 32)
ENCODERS = {
    "tiny": ["encoder=tiny"],
    "vits": ["encoder=dinov2_vits14_reg", "encoder.pretrained=false", "encoder.dtype=bf16"],
}


CONTEXT_BATCH = 8  # parallel envs of the per-T figures
TINY_BATCH_SIZES = (1, 2)
TINY_POLICY = [
    "model.policy.n_layers=1",
    "model.policy.d_model=32",
    "model.policy.n_heads=2",
    "model.policy.d_ff=64",
    "model.policy.feature_hidden=64",
]


def _module(overrides: list[str], device: str):
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    from ignav import CONF_DIR

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(
            "train", overrides=["logger=none", "model=transformer", "goal=image", *overrides]
        )
    torch.manual_seed(0)
    return instantiate(cfg.model).to(device).eval()


def _episodes(n: int) -> list:
    from ignav.sim.episodes import sample_episodes
    from ignav.sim.nav import NavGrid
    from ignav.sim.scenes import make_scene

    eps: list = []
    seed = 200000
    while len(eps) < n:
        scene = make_scene(seed)
        quotas = {(p, d): 4 for p in PATH_TYPES for d in DIFFICULTIES}
        eps += sample_episodes(scene, NavGrid(scene), quotas, seed=seed)
        seed += 1
    return eps[:n]


def _measure(
    module,
    episodes: list,
    batch: int,
    steps: int,
    step_limit: int,
    warm: int = 0,
    eval_cfg: dict | None = None,
) -> dict:
    """Steady-state throughput: `steps` batched steps with every slot busy (finished slots refill),
    timed after `warm` untimed steps; `eval_cfg`: the agent's `eval` settings (default k=2)."""
    from ignav.agent import Agent, eval_settings
    from ignav.eval.rollout import episode_seed, make_env_factory

    limits = dict.fromkeys(DIFFICULTIES, step_limit)
    make_env = make_env_factory({"step_limits": limits})
    envs = [make_env() for _ in range(batch)]
    agent = Agent.from_config(eval_cfg or eval_settings(k=2), module)
    # Enough episodes for the worst case, every slot ending its episode at every step (warm-up
    # steps included): the batch's first episodes plus one per slot and step.
    queue = iter(episodes * (1 + ((warm + steps + 1) * batch) // max(len(episodes), 1)))
    sim = 0.0

    def start(slots):
        nonlocal sim
        t = time.perf_counter()
        eps = [next(queue) for _ in slots]
        obs = [envs[s].reset(options={"episode": e})[0] for s, e in zip(slots, eps)]
        sim += time.perf_counter() - t
        seeds = [episode_seed(0, e.episode_id) for e in eps]
        agent.reset({"slot": slots, "seed": seeds, "goal_rgb": [o["goal_rgb"] for o in obs]})
        return obs

    slots = list(range(batch))
    obs = start(slots)
    sync = torch.cuda.synchronize if torch.cuda.is_available() else (lambda: None)
    sync()
    t0 = time.perf_counter()
    for i in range(warm + steps):
        if i == warm:
            sync()
            t0, sim = time.perf_counter(), 0.0
            agent.timings = dict.fromkeys(agent.timings, 0.0)
        actions = agent.select_action({"slot": slots, "rgb": [o["rgb"] for o in obs]})
        t = time.perf_counter()
        done = []
        for s, a in zip(slots, actions):
            o, _, term, trunc, _ = envs[s].step(a)
            obs[s] = o
            if term or trunc:
                done.append(s)
        sim += time.perf_counter() - t
        if done:
            for s, o in zip(done, start(done)):
                obs[s] = o
    sync()
    wall = time.perf_counter() - t0
    parts = {"sim": sim, **agent.timings}
    return {"steps_per_s": steps * batch / wall, "wall": wall, "parts": parts}


def run(
    quick: bool = False,
    context: list[int] | None = None,
    encoders: dict[str, list[str]] | None = None,
    budget=None,
    tiny: bool = False,
) -> dict:
    """Measure steps/s per batch size for both encoders; ViT-S figures are the headline keys
    (and, with `context`, the tiny agent's steps/s per context length T)."""
    device = "cuda" if torch.cuda.is_available() else "cpu"
    # One CPU thread: on shared cores multi-threaded small ops stall on thread sync (figures then
    # swing 10x between runs); one thread gives stable, per-core figures, like `bench sim`.
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        result = _run(quick, device, ENCODERS if encoders is None else encoders, budget, tiny)
        if context and "stopped_early" not in result:
            result.update(_per_context(quick, device, list(context)))
        return result
    finally:
        torch.set_num_threads(threads)


def _run(quick: bool, device: str, encoders: dict, budget, tiny: bool) -> dict:
    # Batched steps per measurement: about the same number of env steps at every batch size.
    env_steps = 4 if tiny else 24 if quick else 96
    repeats = 1 if tiny else 2 if quick else 3  # best of n: other jobs only ever slow a run down
    step_limit = 25  # episodes end at STOP or here; their slots refill at once
    sizes = TINY_BATCH_SIZES if tiny else BATCH_SIZES
    policy = TINY_POLICY if tiny else []
    over = budget.over if budget is not None else (lambda: False)
    pool = _episodes(2 * max(sizes))
    result: dict = {}
    per_encoder: dict[str, dict] = {}
    stopped = None

    def spent(where: str) -> bool:  # after the first measurement, once the budget is spent
        nonlocal stopped
        if per_encoder and over():
            stopped = f"budget spent before {where}"
        return stopped is not None

    for name, overrides in encoders.items():
        if spent(name):
            break
        module = _module([*overrides, *policy], device)
        sps, shares = {}, {}
        per_encoder[name] = {"steps_per_s": sps, "shares": shares}
        for b in sizes:
            if sps and spent(f"{name} at {b} envs"):
                break
            # Warm-up at this batch shape: numba JIT of the renderer, oneDNN/cuDNN kernel choice.
            _measure(module, pool, b, 2, step_limit)
            steps = max(3, env_steps // b)
            runs = [_measure(module, pool, b, steps, step_limit) for _ in range(repeats)]
            m = max(runs, key=lambda r: r["steps_per_s"])
            total = sum(m["parts"].values())
            sps[str(b)] = m["steps_per_s"]
            shares[b] = {k: v / total for k, v in m["parts"].items()}
        result[f"{name}_steps_per_s"] = sps
        result[f"{name}_batch_speedup"] = _speedup(sps, sizes)
        for b in shares:
            result[f"{name}_share_b{b}"] = shares[b]
        del module
    head = per_encoder.get(list(encoders)[-1], {"steps_per_s": {}, "shares": {}})
    largest = sizes[-1]
    return {
        "steps_per_s": head["steps_per_s"],
        "encoder_share": head["shares"][largest]["encode"] if largest in head["shares"] else None,
        "batch_speedup": _speedup(head["steps_per_s"], sizes),
        "batch_sizes": list(sizes),
        "headline_encoder": list(encoders)[-1],
        **result,
        "device": device,
        "torch_threads": torch.get_num_threads(),
        "env_steps_per_measurement": env_steps,
        "repeats": repeats,
        **({"stopped_early": stopped} if stopped else {}),
    }


def _speedup(sps: dict[str, float], sizes: tuple[int, ...]) -> float | None:
    """steps/s at the largest batch over steps/s at the smallest (None unless both measured)."""
    hi, lo = str(sizes[-1]), str(sizes[0])
    return sps[hi] / sps[lo] if hi in sps and lo in sps else None


def _per_context(quick: bool, device: str, lengths: list[int]) -> dict:
    """Tiny-encoder steps/s and decode share at CONTEXT_BATCH envs, per context length T."""
    pool = _episodes(2 * CONTEXT_BATCH)
    steps = 4 if quick else 12
    sps, decode = {}, {}
    for T in lengths:
        module = _module([*ENCODERS["tiny"], f"datamodule.context_length={T}"], device)
        limit = 2 * T + steps + 1  # episodes outlast the warm-up, so contexts hold T steps
        runs = [
            _measure(module, pool, CONTEXT_BATCH, steps, limit, warm=T)
            for _ in range(2 if quick else 3)
        ]
        m = max(runs, key=lambda r: r["steps_per_s"])
        sps[str(T)] = m["steps_per_s"]
        decode[str(T)] = m["parts"]["decode"] / sum(m["parts"].values())
        del module
    return {
        "steps_per_s_per_T": sps,
        "decode_share_per_T": decode,
        "context_batch": CONTEXT_BATCH,
    }
