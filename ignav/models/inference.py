"""The paper's inference: a FIFO context of T steps per episode and a rule that picks each action.

`Policy` is the typed interface every policy satisfies (GCBCTransformer, BCGRU). `PolicyInference`
runs one policy for a batch of episodes, each in its own slot, in the spirit of lerobot's
`reset()` / `select_action()`:

    inference = PolicyInference(policy, rule=TopKSampling(k=2, temperature=1.0))
    inference.reset(slots, goal_features, seeds)           # new episodes in these slots
    actions = inference.select_action(slots, obs_features)  # one action per slot, recorded

It owns the context buffer: row i of a slot's context pairs observation o_i with the action taken
before it, a_{i-1}, and BOS before an episode's first observation; once T steps are held, the
oldest drops out and positions restart at 0, which is the window the policy was trained on. Slots
with contexts of different lengths (episodes started at different times) are decoded in one call by
right-padding and reading each row's logits at its own last step; policies are causal, so the
padding never reaches a real position.

The action rule is a separate small callable (`ActionRule`): logits of the slots' next actions and
their per-episode generators in, one action per slot out. `TopKSampling` is the paper's rule (k=1
is greedy); a rule that treats STOP differently wraps it. `action_rule(k, temperature, stop,
stop_head, stop_prob)` builds the rule of the `eval.stop` setting (`STOP_RULES`: `sample`, the paper's, where
STOP is one more token for top-k; `argmax`, `ArgmaxStop`; `prob`, `ProbStop`: STOP once the
policy's STOP probability reaches `eval.stop_prob`; `head`, `HeadStop`: STOP once the
policy's goal-distance head reads below tau for n consecutive steps, `eval.stop_head.{tau,n}`) and
is the one place that maps that setting to a rule, for ignav.evaluate and the training callbacks
alike (`oracle`, `oracle_view` and `oracle_seen`, `OracleStop`, privileged: STOP exactly when a
STOP would succeed, or only in the default `StopRegion` (within 0.75 m, facing the goal heading),
or only once the goal image's content has been in view this episode, which the
caller passes as `select_action(..., at_goal=...)`; `ignav.agent.Agent` does, so
every rollout (ignav.evaluate, the training callbacks, DAgger) can use them, and a caller that
passes nothing is refused in one line; `detector`, `DetectorStop`, the same with the word of a
learned camera-only stop detector, which the agent runs, ignav.agent.detector). A rule that needs more than the logits says so: `needs_distance = True` makes
PolicyInference decode with the policy's `heads` and pass the slots' predicted distances (m) and
slot ids as keywords (`rule(logits, generators, distance=..., slots=...)`), and a rule with
per-episode state has `reset(slots)`, which PolicyInference calls when episodes start. Every episode samples from
its own `torch.Generator`, seeded by the caller (ignav.eval.rollout derives the seed from
(seed, episode_id)), so an episode's actions never depend on which other episodes share the batch.

Per-step extra inputs (a policy built with `step_inputs_dim` = E > 0, e.g. `model.inputs=[goal_pose]`):
`select_action(slots, obs_features, step_inputs)` takes one [n, E] row per slot beside its
observation; the buffer keeps them in the same FIFO, so the policy sees exactly the window
`WindowDataset` serves in training. `episode_state=True` (a recurrent policy with a `step` method,
BCGRU) instead advances the policy one step per action from a hidden state carried over the whole
episode (reset with the episode), so its memory is not cut at T steps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np
import torch
import torch.nn.functional as F

from ignav.errors import IgnavError
from ignav.models.policy import distance_from_log, next_action_logits
from ignav.task import BOS, NUM_ACTIONS, STOP


@runtime_checkable
class Policy(Protocol):
    """A goal-conditioned policy over windows of (observation, previous action) steps (an nn.Module)."""

    context_length: int  # T: the most steps one call may see (the learnable positions)

    def forward(
        self,
        goal: torch.Tensor,
        obs: torch.Tensor,
        prev_actions: torch.Tensor,
        step_inputs: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Logits [B,t,NUM_ACTIONS] of the action at every step: goal [B,D], obs [B,t,D], prev [B,t],
        optional extra inputs [B,t,E] (required exactly when the policy has step_inputs_dim > 0)."""
        ...

    def act(
        self,
        goal: torch.Tensor,
        obs: torch.Tensor,
        prev_actions: torch.Tensor,
        lengths: torch.Tensor | None = None,
        step_inputs: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Logits [B,NUM_ACTIONS] of the next action: at step lengths-1 of each row (default: last)."""
        ...

    def num_parameters(self) -> int:
        """Trainable parameters (the encoder is not part of the policy)."""
        ...


class ActionRule(Protocol):
    """Picks one action per row of next-action logits, each row drawing from its own generator."""

    def __call__(self, logits: torch.Tensor, generators: Sequence[torch.Generator]) -> list[int]:
        """logits [n, NUM_ACTIONS], one generator per row -> n action ids."""
        ...


def _is_int(x) -> bool:
    return isinstance(x, int | np.integer) and not isinstance(x, bool)


def _is_number(x) -> bool:
    return isinstance(x, int | float | np.number) and not isinstance(x, bool) and math.isfinite(x)


class TopKSampling:
    """Top-k sampling with temperature: sample among the k most likely actions (k=1: argmax).

    Args:
        k: how many of the most likely actions may be drawn, 1..NUM_ACTIONS.
        temperature: softmax temperature over the top k logits, > 0.
    """

    def __init__(self, k: int = 2, temperature: float = 1.0):
        if not (_is_int(k) and 1 <= k <= NUM_ACTIONS):
            raise IgnavError(f"eval.sampling.k must be an integer in 1..{NUM_ACTIONS}, got {k!r}")
        if not (_is_number(temperature) and temperature > 0):
            raise IgnavError(f"eval.sampling.temperature must be a number > 0, got {temperature!r}")
        self.k, self.temperature = int(k), float(temperature)

    def sample(
        self, logits: torch.Tensor, generator: torch.Generator | None = None
    ) -> torch.Tensor:
        """Actions [B] for logits [B, A], all rows drawing from one generator."""
        top, idx = logits.topk(self.k, dim=-1)  # [B, k]
        if self.k == 1:
            return idx[:, 0]
        probs = F.softmax(top.float() / self.temperature, dim=-1)  # [B, k]
        choice = torch.multinomial(probs, 1, generator=generator)  # [B, 1], index into the top k
        return idx.gather(-1, choice).squeeze(-1)

    def __call__(self, logits: torch.Tensor, generators: Sequence[torch.Generator]) -> list[int]:
        """One action per row, row i drawing from generators[i]."""
        logits = logits.float().cpu()
        return [int(self.sample(logits[i : i + 1], g)[0]) for i, g in enumerate(generators)]


class MoveSampling:
    """Top-k sampling among the moves only (STOP masked out; k capped at the number of moves)."""

    def __init__(self, sampling: TopKSampling):
        self.rule = TopKSampling(min(sampling.k, NUM_ACTIONS - 1), sampling.temperature)
        self.ids = torch.tensor([a for a in range(NUM_ACTIONS) if a != STOP])

    def __call__(self, row: torch.Tensor, generator: torch.Generator) -> int:
        """One move for one row of logits [1, NUM_ACTIONS]."""
        return int(self.ids[int(self.rule.sample(row[:, self.ids], generator)[0])])


class ArgmaxStop:
    """STOP only when it is the arg-max of the logits; otherwise top-k sampling among the moves only.

    A row whose largest logit is STOP's (ties included: `argmax` returns the first, STOP's id 0)
    stops without drawing from its generator; any other row masks STOP out and samples with
    `sampling` among the other actions (k capped at their number).

    Args:
        sampling: the top-k rule used among the moves.
    """

    def __init__(self, sampling: TopKSampling):
        self.sampling = sampling
        self.moves = MoveSampling(sampling)

    def __call__(self, logits: torch.Tensor, generators: Sequence[torch.Generator]) -> list[int]:
        """One action per row, row i drawing from generators[i] (STOP rows draw nothing)."""
        logits = logits.float().cpu()
        out = []
        for i, g in enumerate(generators):
            row = logits[i : i + 1]
            out.append(STOP if int(row.argmax(dim=-1)[0]) == STOP else self.moves(row, g))
        return out


NO_HEAD_FIX = (
    "eval.stop=head needs a policy with a goal-distance head, and this one has none: train one "
    "with model.distance_weight > 0 (e.g. model.distance_weight=1.0), or use eval.stop=sample or "
    "eval.stop=argmax"
)


class HeadStop:
    """STOP once the goal-distance head reads below `tau` metres for `n` consecutive steps.

    The STOP logit is ignored: until then, top-k sampling among the moves only (as `ArgmaxStop`).
    Each slot counts its consecutive steps below tau; the count restarts at 0 on a step at or above
    tau and when a new episode starts in the slot (`reset`). The STOP step itself draws nothing from
    its generator.

    Args:
        sampling: the top-k rule used among the moves.
        tau: distance threshold in metres, > 0.
        n: consecutive steps below tau before STOP, >= 1.
    """

    needs_distance = True

    def __init__(self, sampling: TopKSampling, tau: float = 1.0, n: int = 1):
        if not (_is_number(tau) and tau > 0):
            raise IgnavError(
                f"eval.stop_head.tau must be a distance in metres > 0, got {tau!r} "
                "(e.g. eval.stop_head.tau=1.0)"
            )
        if not (_is_int(n) and n >= 1):
            raise IgnavError(
                f"eval.stop_head.n must be an integer >= 1 (consecutive steps), got {n!r} "
                "(e.g. eval.stop_head.n=1)"
            )
        self.sampling, self.tau, self.n = sampling, float(tau), int(n)
        self.moves = MoveSampling(sampling)
        self.below: dict[int, int] = {}  # slot -> consecutive steps with distance < tau

    def reset(self, slots: Sequence[int]) -> None:
        """New episodes in `slots`: their counts restart at 0."""
        for s in slots:
            self.below[int(s)] = 0

    def __call__(
        self,
        logits: torch.Tensor,
        generators: Sequence[torch.Generator],
        distance: torch.Tensor | None = None,
        slots: Sequence[int] | None = None,
    ) -> list[int]:
        """One action per row; `distance` [n] metres (the head's), `slots` the rows' episode slots."""
        if distance is None:
            raise IgnavError(NO_HEAD_FIX)
        logits, distance = logits.float().cpu(), distance.float().cpu()
        slots = range(len(generators)) if slots is None else slots
        out = []
        for i, (g, s) in enumerate(zip(generators, slots, strict=True)):
            s = int(s)
            count = self.below.get(s, 0) + 1 if float(distance[i]) < self.tau else 0
            self.below[s] = count
            out.append(STOP if count >= self.n else self.moves(logits[i : i + 1], g))
        return out


ORACLE_STOPS = ("oracle", "oracle_view", "oracle_seen")  # OracleStop's sources, privileged
ORACLE_STOP_FIX = (
    "eval.stop=oracle (and oracle_view, oracle_seen) reads the simulator at every step, which a "
    "rollout's ignav.agent.Agent passes (at_goal=); called without it, use eval.stop=sample, "
    "argmax or head"
)
DETECTOR_STOP_FIX = (
    "eval.stop=detector needs the stop detector's word at every step, which a rollout's "
    "ignav.agent.Agent passes (at_goal=) from eval.stop_detector.path; called without it, use "
    "eval.stop=sample, argmax or head"
)


class OracleStop:
    """STOP exactly when the caller says the agent is at the goal, otherwise top-k sampling among
    the moves; the policy's STOP logit is ignored. The caller (`ignav.agent.Agent`)
    reads `source` to know where the word comes from. Privileged, the simulator's: an upper bound,
    what a perfect stop detector would buy the policy's navigation. `where` (the source) is one of
    `ORACLE_STOPS`:
    - `oracle` (`eval.stop=oracle`): wherever a STOP would succeed (within the success distance,
      any heading);
    - `oracle_view` (`eval.stop=oracle_view`): only in the STOP region of
      `data.expert.stop_region=region` (`StopRegion`'s defaults: within 0.75 m, heading within 30
      degrees of the goal's), where the view shows what the goal image shows, so a camera could
      tell;
    - `oracle_seen` (`eval.stop=oracle_seen`): wherever a STOP would succeed, but only once the
      goal image's content has been in view at some step of the episode so far (the
      `goal_overlap` bit, `ignav.sim.visibility.overlap_seen`, at any range). It is what a camera
      stop could do that recognises the goal view once, knows from it where the goal stands, and
      then tracks it by perfect odometry.
    `DetectorStop` is the camera's version.

    Args:
        sampling: the top-k rule used among the moves.
        where: which of the three the caller tests.
    """

    needs_at_goal = True
    missing_fix = ORACLE_STOP_FIX

    def __init__(self, sampling: TopKSampling, where: str = "oracle"):
        if where not in ORACLE_STOPS:
            raise IgnavError(f"an oracle stop is one of {', '.join(ORACLE_STOPS)}, got {where!r}")
        self.sampling = sampling
        self.source = where
        self.moves = MoveSampling(sampling)

    def __call__(
        self,
        logits: torch.Tensor,
        generators: Sequence[torch.Generator],
        at_goal: Sequence[bool] | None = None,
    ) -> list[int]:
        """One action per row; `at_goal` [n]: whether to STOP in each row."""
        if at_goal is None:
            raise IgnavError(self.missing_fix)
        logits = logits.float().cpu()
        return [
            STOP if bool(a) else self.moves(logits[i : i + 1], g)
            for i, (g, a) in enumerate(zip(generators, at_goal, strict=True))
        ]


class DetectorStop(OracleStop):
    """Camera only (`eval.stop=detector`, source `detector`): STOP where a learned stop detector
    (ignav.models.stop_detector) says this view is inside the goal's STOP region; otherwise top-k
    among the moves. The caller runs the detector on each step's (observation, goal image) and
    passes its word as `at_goal`.

    Args:
        sampling: the top-k rule used among the moves.
    """

    missing_fix = DETECTOR_STOP_FIX

    def __init__(self, sampling: TopKSampling):
        super().__init__(sampling)
        self.source = "detector"


TRACKING_STOP_FIX = (
    "eval.stop=tracking needs the goal tracker's word at every step, which `ignav.agent.Agent` "
    "passes (at_goal=) from eval.tracking.localizer; called without it, use eval.stop=sample, "
    "argmax or head"
)


class TrackingStop(OracleStop):
    """Camera only (`eval.stop=tracking`, source `tracking`): STOP where a goal tracker
    (`ignav.localize.tracker`, fed by a goal localiser's confident fixes and the agent's own
    moves) holds the goal within reach, confirmed recently; otherwise top-k among the moves. The
    caller passes the tracker's word as `at_goal`."""

    missing_fix = TRACKING_STOP_FIX

    def __init__(self, sampling: TopKSampling):
        super().__init__(sampling)
        self.source = "tracking"


class ProbStop:
    """STOP once the policy's own STOP probability reaches `p`; otherwise top-k among the moves.

    The probability is the softmax of the raw logits over every action (no temperature, no top-k),
    so `p` reads the same whatever `eval.sampling` is. With the paper's `sample` rule STOP is taken
    only when it is among the k most likely actions and then drawn; this rule takes it whenever the
    policy gives it at least `p`, and never draws it (p = 0.5 is close to `argmax`, lower is more
    eager). The STOP step itself draws nothing from its generator.

    Args:
        sampling: the top-k rule used among the moves.
        p: the STOP probability threshold, in (0, 1).
    """

    def __init__(self, sampling: TopKSampling, p: float = 0.5):
        if not (_is_number(p) and 0 < p < 1):
            raise IgnavError(
                f"eval.stop_prob must be a probability strictly between 0 and 1, got {p!r} "
                "(e.g. eval.stop_prob=0.3)"
            )
        self.sampling, self.p = sampling, float(p)
        self.moves = MoveSampling(sampling)

    def __call__(self, logits: torch.Tensor, generators: Sequence[torch.Generator]) -> list[int]:
        """One action per row, row i drawing from generators[i] (STOP rows draw nothing)."""
        logits = logits.float().cpu()
        p_stop = F.softmax(logits, dim=-1)[:, STOP]  # [n]
        return [
            STOP if float(p_stop[i]) >= self.p else self.moves(logits[i : i + 1], g)
            for i, g in enumerate(generators)
        ]


# The `eval.stop` rules: name -> builder from the top-k sampling rule, `eval.stop_head` and
# `eval.stop_prob`.
STOP_RULES = {
    "sample": lambda sampling, head, p: sampling,
    "argmax": lambda sampling, head, p: ArgmaxStop(sampling),
    "prob": lambda sampling, head, p: ProbStop(sampling, p),
    "head": lambda sampling, head, p: HeadStop(sampling, **head),
    "oracle": lambda sampling, head, p: OracleStop(sampling),
    "oracle_view": lambda sampling, head, p: OracleStop(sampling, "oracle_view"),
    "oracle_seen": lambda sampling, head, p: OracleStop(sampling, "oracle_seen"),
    "detector": lambda sampling, head, p: DetectorStop(sampling),
    "tracking": lambda sampling, head, p: TrackingStop(sampling),
}
STOP_HEAD_KEYS = ("tau", "n")


def action_rule(
    k: int = 2,
    temperature: float = 1.0,
    stop: str = "sample",
    stop_head=None,
    stop_prob: float = 0.5,
) -> ActionRule:
    """The action rule of `eval.sampling`, `eval.stop`, `eval.stop_head` and `eval.stop_prob`;
    IgnavError for bad ones."""
    if stop not in STOP_RULES:
        raise IgnavError(f"eval.stop must be one of {', '.join(STOP_RULES)}, got {stop!r}")
    head = dict(stop_head or {})
    unknown = sorted(set(head) - set(STOP_HEAD_KEYS))
    if unknown:
        raise IgnavError(
            f"unknown eval.stop_head setting(s) {unknown}; known: {list(STOP_HEAD_KEYS)}"
        )
    return STOP_RULES[stop](TopKSampling(k, temperature), head, stop_prob)


class ContextBuffer:
    """FIFO of the last T observation features and previous actions for parallel episodes (slots).

    Row i of a slot's context is (o_i, a_{i-1}): the observation and the action taken before it,
    BOS before an episode's first observation. When full, the oldest step drops out. Slots beyond
    the current capacity are added on demand (`ensure`). With `extra_dim` = E > 0 each step also
    holds E extra input features (`push(..., step_inputs)`, `extra_context`).
    """

    def __init__(
        self,
        num_slots: int,
        context_length: int,
        dim: int,
        device="cpu",
        dtype=None,
        extra_dim: int = 0,
    ):
        if context_length < 1:
            raise IgnavError(f"context length must be >= 1, got {context_length}")
        self.T = context_length
        self.obs = torch.zeros(num_slots, context_length, dim, device=device, dtype=dtype)
        self.extra = (
            torch.zeros(num_slots, context_length, extra_dim, device=device) if extra_dim else None
        )
        self.prev = torch.full((num_slots, context_length), BOS, dtype=torch.long, device=device)
        self.length = torch.zeros(num_slots, dtype=torch.long)
        self.last_action = torch.full((num_slots,), BOS, dtype=torch.long)

    @property
    def num_slots(self) -> int:
        return int(self.length.shape[0])

    def ensure(self, num_slots: int) -> None:
        """Grow to at least `num_slots` slots (new slots start empty)."""
        extra = num_slots - self.num_slots
        if extra <= 0:
            return
        o, p = self.obs, self.prev
        self.obs = torch.cat((o, o.new_zeros(extra, *o.shape[1:])))
        if self.extra is not None:
            self.extra = torch.cat((self.extra, self.extra.new_zeros(extra, *self.extra.shape[1:])))
        self.prev = torch.cat((p, p.new_full((extra, self.T), BOS)))
        self.length = torch.cat((self.length, self.length.new_zeros(extra)))
        self.last_action = torch.cat((self.last_action, self.last_action.new_full((extra,), BOS)))

    def reset(self, slots: Sequence[int]) -> None:
        """Start new episodes in `slots`: empty context, previous action BOS."""
        s = torch.as_tensor(list(slots), dtype=torch.long)
        self.length[s] = 0
        self.last_action[s] = BOS
        self.prev[s.to(self.prev.device)] = BOS

    def push(
        self,
        slots: Sequence[int],
        features: torch.Tensor,
        step_inputs: torch.Tensor | None = None,
    ) -> None:
        """Append one new observation [n, D] per (distinct) slot, paired with its last action
        (and its extra inputs [n, E] when the buffer holds them)."""
        if (step_inputs is None) != (self.extra is None):
            want = "no step_inputs" if self.extra is None else "step_inputs [n, E]"
            raise IgnavError(f"this context buffer takes {want} with each observation")
        s = torch.as_tensor(list(slots), dtype=torch.long)
        dev = self.obs.device
        full = self.length[s] == self.T
        if bool(full.any()):
            # Shift full windows left by one step: the oldest (o, a) pair leaves the window.
            f = s[full].to(dev)
            self.obs[f] = torch.roll(self.obs[f], -1, dims=1)
            self.prev[f] = torch.roll(self.prev[f], -1, dims=1)
            if self.extra is not None:
                self.extra[f] = torch.roll(self.extra[f], -1, dims=1)
            self.length[s[full]] -= 1
        pos = self.length[s]
        self.obs[s.to(dev), pos.to(dev)] = features.to(self.obs.dtype)
        if self.extra is not None:
            self.extra[s.to(dev), pos.to(dev)] = step_inputs.to(self.extra)
        self.prev[s.to(dev), pos.to(dev)] = self.last_action[s].to(dev)
        self.length[s] += 1

    def record_action(self, slots: Sequence[int], actions: Sequence[int]) -> None:
        """Remember the actions just taken; they pair with the slots' next observations."""
        self.last_action[torch.as_tensor(list(slots), dtype=torch.long)] = torch.as_tensor(
            [int(a) for a in actions], dtype=torch.long
        )

    def context(self, slots: Sequence[int]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Right-padded obs [n,t,D], prev_actions [n,t] and lengths [n] (t = longest context)."""
        s = torch.as_tensor(list(slots), dtype=torch.long)
        lengths = self.length[s]
        t = int(lengths.max())
        dev = s.to(self.obs.device)
        return self.obs[dev, :t], self.prev[dev, :t], lengths

    def extra_context(self, slots: Sequence[int]) -> torch.Tensor | None:
        """Right-padded extra inputs [n,t,E] aligned with `context(slots)` (None without extras)."""
        if self.extra is None:
            return None
        s = torch.as_tensor(list(slots), dtype=torch.long)
        t = int(self.length[s].max())
        return self.extra[s.to(self.extra.device), :t]


class PolicyInference:
    """Run a policy for a batch of episodes: per-slot goal, FIFO context, RNG and action rule.

    Args:
        policy: a `Policy` (GCBCTransformer, BCGRU).
        rule: the action rule (default: the paper's top-k sampling, k=2, temperature 1).
        context_length: context steps T kept per episode (default: the policy's context_length;
            more than the policy's positions is an error).
        episode_state: carry a recurrent policy's hidden state over whole episodes (one
            `policy.step` per action) instead of decoding a T-step window; needs a `step` method.
    """

    def __init__(
        self,
        policy: Policy,
        rule: ActionRule | None = None,
        context_length: int | None = None,
        episode_state: bool = False,
    ):
        self.policy = policy
        self.step_inputs_dim = int(getattr(policy, "step_inputs_dim", 0) or 0)
        self.episode_state = bool(episode_state)
        if self.episode_state and not callable(getattr(policy, "step", None)):
            raise IgnavError(
                f"episode_state=true needs a recurrent policy with a step method (model=gru); "
                f"{type(policy).__name__} decodes T-step windows"
            )
        self.hidden: torch.Tensor | None = None  # [layers, slots, d] with episode_state
        self.rule: ActionRule = rule if rule is not None else TopKSampling()
        model_T = int(policy.context_length)
        self.T = int(context_length) if context_length else model_T
        if model_T < self.T:
            raise IgnavError(
                f"eval.online.context_length={self.T} is larger than the model's {model_T} "
                f"positions; use eval.online.context_length<={model_T} (or null: the model's)"
            )
        if self.T < 1:
            raise IgnavError(f"eval.online.context_length must be >= 1, got {self.T}")
        self.needs_distance = bool(getattr(self.rule, "needs_distance", False))
        if self.needs_distance and not getattr(policy, "has_distance_head", False):
            raise IgnavError(NO_HEAD_FIX)
        if self.needs_distance and self.episode_state:
            raise IgnavError(
                "eval.stop=head reads the distance head over T-step windows; a checkpoint with "
                "model.episode_state=true steps the GRU instead: use eval.stop=sample or argmax"
            )
        self.buffer: ContextBuffer | None = None
        self.goal: torch.Tensor | None = None
        self.generators: dict[int, torch.Generator] = {}
        self.last_logits: torch.Tensor | None = None  # [n, NUM_ACTIONS] of the last select_action
        self.last_distance: torch.Tensor | None = None  # [n] metres (rules that need the head)

    @property
    def device(self) -> torch.device:
        return next(self.policy.parameters()).device

    def reset(
        self, slots: Sequence[int], goal_features: torch.Tensor, seeds: Sequence[int]
    ) -> None:
        """Start new episodes in `slots`: goal features [n, D], one RNG seed per episode."""
        slots = [int(s) for s in slots]
        n, dim = max(slots) + 1, int(goal_features.shape[1])
        if self.buffer is None:
            self.buffer = ContextBuffer(
                n, self.T, dim, device=self.device, extra_dim=self.step_inputs_dim
            )
            self.goal = torch.zeros(n, dim, device=self.device)
        elif n > self.buffer.num_slots:
            self.buffer.ensure(n)
            self.goal = torch.cat((self.goal, self.goal.new_zeros(n - len(self.goal), dim)))
        self.goal[torch.as_tensor(slots, device=self.device)] = goal_features.to(self.goal)
        self.buffer.reset(slots)
        if self.episode_state:
            total = self.buffer.num_slots
            if self.hidden is None or self.hidden.shape[1] < total:
                grown = self.policy.initial_state(total, self.device)
                if self.hidden is not None:
                    grown[:, : self.hidden.shape[1]] = self.hidden
                self.hidden = grown
            self.hidden[:, torch.as_tensor(slots, device=self.device)] = 0.0
        for slot, s in zip(slots, seeds, strict=True):
            self.generators[slot] = torch.Generator().manual_seed(int(s))
        if hasattr(self.rule, "reset"):
            self.rule.reset(slots)

    def next_logits(
        self,
        slots: Sequence[int],
        obs_features: torch.Tensor,
        step_inputs: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Push each slot's new observation [n, D] (and extra inputs [n, E] when the policy takes
        them) and decode all contexts: logits [n, NUM_ACTIONS]."""
        if self.buffer is None:
            raise IgnavError("PolicyInference.reset() must start an episode before select_action()")
        if (step_inputs is None) != (self.step_inputs_dim == 0):
            raise IgnavError(
                f"the policy takes {self.step_inputs_dim} extra input features per step "
                "(model.inputs); select_action needs step_inputs exactly when that is > 0"
            )
        slots = [int(s) for s in slots]
        if step_inputs is not None:
            step_inputs = torch.as_tensor(step_inputs, dtype=torch.float32, device=self.device)
        # The buffer also tracks each slot's last action, which the episode-state step reads.
        last = self.buffer.last_action[torch.as_tensor(slots, dtype=torch.long)].to(self.device)
        self.buffer.push(slots, obs_features, step_inputs)
        goal = self.goal[torch.as_tensor(slots, device=self.device)]
        was_training = self.policy.training
        self.policy.eval()
        if self.episode_state:
            rows = torch.as_tensor(slots, device=self.device)
            obs = obs_features.to(self.device, torch.float32)
            logits, h = self.policy.step(goal, obs, last, self.hidden[:, rows], step_inputs)
            self.hidden[:, rows] = h
        else:
            ctx, prev, lengths = self.buffer.context(slots)
            extra = self.buffer.extra_context(slots)
            kw = {} if extra is None else {"step_inputs": extra}
            if self.needs_distance:
                with torch.no_grad():
                    all_logits, log_d = self.policy.heads(goal, ctx, prev, **kw)  # [n,t,A], [n,t]
                logits = next_action_logits(all_logits, lengths)  # [n, NUM_ACTIONS]
                self.last_distance = distance_from_log(
                    next_action_logits(log_d[..., None], lengths)[:, 0]
                )
            else:
                logits = self.policy.act(goal, ctx, prev, lengths, **kw)  # [n, NUM_ACTIONS]
        self.policy.train(was_training)
        self.last_logits = logits
        return logits

    def select_action(
        self,
        slots: Sequence[int],
        obs_features: torch.Tensor,
        step_inputs: torch.Tensor | None = None,
        at_goal: Sequence[bool] | None = None,
    ) -> list[int]:
        """One action per slot for its new observation [n, D] (and its extra inputs [n, E] when
        the policy takes them); the actions are recorded. `at_goal` [n] (whether to STOP) is read by
        the rules that take the caller's word (`needs_at_goal`: the oracle stops, detector)."""
        logits = self.next_logits(slots, obs_features, step_inputs)
        generators = [self.generators[int(s)] for s in slots]
        if getattr(self.rule, "needs_at_goal", False):
            actions = self.rule(logits, generators, at_goal=at_goal)
        elif self.needs_distance:
            actions = self.rule(logits, generators, distance=self.last_distance, slots=slots)
        else:
            actions = self.rule(logits, generators)
        self.record_actions(slots, actions)
        return actions

    def record_actions(self, slots: Sequence[int], actions: Sequence[int]) -> None:
        """The actions the slots' episodes took; each pairs with that slot's next observation.

        `select_action` records its own choice; call this afterwards when an episode executed
        another action instead (e.g. an expert taking over), so the context holds what was done.
        """
        self.buffer.record_action(slots, actions)
