"""`python -m ignav.bench tracking`: what the goal localiser costs a batched rollout.

32 GridHouse envs step together, as `bench rollout` measures them (the `tiny` encoder, the paper's
decoder, random weights, one CPU thread, best of a few repeats), once with the policy's own STOP and
once with `eval.stop=tracking`: the `geometric` localiser runs on every (goal image, view) pair of
every step and a `GoalTracker` keeps each slot's goal. `ratio` is the second's steps/s over the
first's (issue 33's target: >= 0.5). The tiny encoder is the cheapest policy, so the localiser's
share is the largest here; a ViT's rollout loses less.
"""

from __future__ import annotations

import torch

from ignav.bench.rollout import _episodes, _measure, _module

BATCH = 32
SETTINGS = {
    "without": {"sampling": {"k": 2}},
    "with": {"sampling": {"k": 2}, "stop": "tracking"},
}


def run(quick: bool = False, batch: int = BATCH) -> dict:
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        device = "cuda" if torch.cuda.is_available() else "cpu"
        module = _module(["encoder=tiny"], device)
        pool = _episodes(2 * batch)
        steps = 3 if quick else 6
        repeats = 2 if quick else 3
        sps = {}
        for name, ev in SETTINGS.items():
            _measure(module, pool, batch, 2, 25, eval_cfg=ev)  # warm-up: numba JIT, kernels
            runs = [_measure(module, pool, batch, steps, 25, eval_cfg=ev) for _ in range(repeats)]
            best = max(runs, key=lambda r: r["steps_per_s"])
            sps[name] = best["steps_per_s"]
        return {
            "batch": batch,
            "steps_per_s_without_localizer": sps["without"],
            "steps_per_s_with_localizer": sps["with"],
            "ratio": sps["with"] / sps["without"],
            "device": device,
            "torch_threads": 1,
        }
    finally:
        torch.set_num_threads(threads)
