"""GCBC Transformer policy: a small decoder-only Transformer over goal, observation and action tokens.

Pure torch (never lightning), one file, nanoGPT-style. A window of T steps becomes the token sequence

    [g, o_1, a_0, o_2, a_1, ..., o_T, a_{T-1}]        (1 + 2T tokens, a_0 = BOS)

where g and o_t are encoder features mapped to d by one shared 2-layer MLP, a_{t-1} is the embedding of
the action taken before o_t, and the same learnable position p_t is added to o_t and a_{t-1} (g has no
position: it is the same for every step). A causal decoder runs over the sequence and the actor reads the
logits of a_t at the token a_{t-1}, i.e. after it has seen g, o_1..o_t and a_0..a_{t-1}. Padding is only
ever appended at the end of a window, so the causal mask alone keeps it out of every real position.

Optional per-step extra inputs (`step_inputs_dim` = E > 0, e.g. the privileged goal pose or the
bump sensor of ignav.sim.step_inputs): `step_inputs` [B, t, E] is mapped to d by its own 2-layer MLP
and added to each observation token o_t. With E = 0 (the default, the paper's model) the policy has
no such parameters and `forward(goal, obs, prev_actions)` is unchanged.

Both policies (this one and ignav.models.gru.BCGRU) satisfy ignav.models.inference.Policy; the
paper's inference (FIFO context, sampling) runs them through ignav.models.inference.PolicyInference.

Optional goal-distance head (`distance_head=True`; off by default, which is the paper's model): a
second MLP on the same token as the actor predicts log1p of the geodesic distance (m) from o_t to the
goal. `forward` still returns only the action logits; `heads` returns (logits, log-distance), and
`distance_from_log` turns the latter into metres. Log scale, because what matters for stopping is
relative precision near the goal (0.5 vs 1.5 m), not at 8 m.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from ignav.errors import IgnavError
from ignav.task import NUM_ACTIONS


class FeatureMLP(nn.Module):
    """Two-layer MLP from encoder features to the model width (shared by goal and observations)."""

    def __init__(self, feature_dim: int, hidden: int, d_model: int):
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(feature_dim, hidden), nn.GELU(), nn.Linear(hidden, d_model)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


def check_step_inputs_arg(step_inputs, dim: int, obs: torch.Tensor) -> None:
    """IgnavError unless `step_inputs` is [B, t, dim] for obs [B, t, D] (None exactly when dim=0)."""
    if dim == 0:
        if step_inputs is not None:
            raise IgnavError(
                "step_inputs were given to a policy built without extra inputs (model.inputs=[])"
            )
        return
    if step_inputs is None:
        raise IgnavError(
            f"this policy was built with {dim} extra input features per step (model.inputs); "
            "pass step_inputs [B, t, E]"
        )
    want = (*obs.shape[:-1], dim)
    if tuple(step_inputs.shape) != want:
        raise IgnavError(f"step_inputs must be {list(want)}, got {list(step_inputs.shape)}")


class CausalSelfAttention(nn.Module):
    """Multi-head causal self-attention on F.scaled_dot_product_attention."""

    def __init__(self, d_model: int, n_heads: int, dropout: float):
        super().__init__()
        if d_model % n_heads:
            raise IgnavError(f"d_model={d_model} must be divisible by n_heads={n_heads}")
        self.n_heads = n_heads
        self.qkv = nn.Linear(d_model, 3 * d_model)
        self.proj = nn.Linear(d_model, d_model)
        self.dropout = dropout
        self.resid_drop = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        B, S, C = x.shape
        q, k, v = self.qkv(x).split(C, dim=2)  # 3 x [B, S, C]
        # [B, S, C] -> [B, H, S, C/H]
        q, k, v = (t.view(B, S, self.n_heads, C // self.n_heads).transpose(1, 2) for t in (q, k, v))
        y = F.scaled_dot_product_attention(
            q, k, v, is_causal=True, dropout_p=self.dropout if self.training else 0.0
        )  # [B, H, S, C/H]
        y = y.transpose(1, 2).contiguous().view(B, S, C)
        return self.resid_drop(self.proj(y))


class FeedForward(nn.Module):
    """Position-wise MLP of the decoder block."""

    def __init__(self, d_model: int, d_ff: int, dropout: float):
        super().__init__()
        self.fc = nn.Linear(d_model, d_ff)
        self.proj = nn.Linear(d_ff, d_model)
        self.drop = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.drop(self.proj(F.gelu(self.fc(x))))


class Block(nn.Module):
    """Pre-LN decoder block: x + attn(ln(x)), then x + ffn(ln(x))."""

    def __init__(self, d_model: int, n_heads: int, d_ff: int, dropout: float):
        super().__init__()
        self.ln1 = nn.LayerNorm(d_model)
        self.attn = CausalSelfAttention(d_model, n_heads, dropout)
        self.ln2 = nn.LayerNorm(d_model)
        self.ffn = FeedForward(d_model, d_ff, dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x + self.attn(self.ln1(x))
        return x + self.ffn(self.ln2(x))


class GCBCTransformer(nn.Module):
    """Goal-conditioned behaviour-cloning Transformer: (goal, observations, previous actions) -> logits.

    Args:
        feature_dim: encoder feature size D.
        d_model: token width d.
        n_layers: decoder blocks L.
        n_heads: attention heads H.
        d_ff: hidden width of each block's feed-forward MLP.
        dropout: dropout on embeddings, attention and residual branches.
        context_length: window length T (number of learnable positions).
        feature_hidden: hidden width of the feature MLP (None: d_model).
        step_inputs_dim: width E of the optional per-step extra inputs (0: none, the paper's model).
        distance_head: add the goal-distance head (`heads`).
    """

    def __init__(
        self,
        feature_dim: int,
        d_model: int = 384,
        n_layers: int = 12,
        n_heads: int = 8,
        d_ff: int = 1024,
        dropout: float = 0.1,
        context_length: int = 8,
        feature_hidden: int | None = None,
        step_inputs_dim: int = 0,
        distance_head: bool = False,
    ):
        super().__init__()
        self.context_length = context_length
        self.feature_mlp = FeatureMLP(feature_dim, feature_hidden or d_model, d_model)
        self.step_inputs_dim = int(step_inputs_dim)
        if self.step_inputs_dim:
            self.step_mlp = FeatureMLP(self.step_inputs_dim, d_model, d_model)
        self.action_emb = nn.Embedding(NUM_ACTIONS + 1, d_model)  # 4 actions + BOS (= NUM_ACTIONS)
        self.pos_emb = nn.Parameter(torch.zeros(context_length, d_model))  # p_1..p_T
        self.drop = nn.Dropout(dropout)
        self.blocks = nn.ModuleList(
            [Block(d_model, n_heads, d_ff, dropout) for _ in range(n_layers)]
        )
        self.ln_f = nn.LayerNorm(d_model)
        self.actor = nn.Sequential(
            nn.Linear(d_model, d_model), nn.GELU(), nn.Linear(d_model, NUM_ACTIONS)
        )
        self.distance = DistanceHead(d_model) if distance_head else None
        self.apply(self._init_weights)
        nn.init.normal_(self.pos_emb, std=0.02)
        # GPT-2: scale the residual output projections so the residual stream does not grow with depth.
        for name, p in self.named_parameters():
            if name.endswith("proj.weight"):
                nn.init.normal_(p, mean=0.0, std=0.02 / math.sqrt(2 * n_layers))

    @staticmethod
    def _init_weights(module: nn.Module) -> None:
        if isinstance(module, nn.Linear):
            nn.init.normal_(module.weight, mean=0.0, std=0.02)
            if module.bias is not None:
                nn.init.zeros_(module.bias)
        elif isinstance(module, nn.Embedding):
            nn.init.normal_(module.weight, mean=0.0, std=0.02)

    def num_parameters(self) -> int:
        """Trainable parameters (the encoder is not part of the policy)."""
        return sum(p.numel() for p in self.parameters() if p.requires_grad)

    def tokens(
        self,
        goal: torch.Tensor,
        obs: torch.Tensor,
        prev_actions: torch.Tensor,
        step_inputs: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Embed a window as [g, o_1, a_0, ..., o_t, a_{t-1}] -> [B, 1 + 2t, d]."""
        B, t, _ = obs.shape
        if t > self.context_length:
            raise IgnavError(
                f"context of {t} steps is longer than the model's context_length={self.context_length}"
            )
        if prev_actions.shape != (B, t):
            raise IgnavError(
                f"prev_actions must be [B, t] = {[B, t]}, got {list(prev_actions.shape)}"
            )
        check_step_inputs_arg(step_inputs, self.step_inputs_dim, obs)
        pos = self.pos_emb[:t]  # [t, d], shared by o_i and a_{i-1}
        g = self.feature_mlp(goal).unsqueeze(1)  # [B, 1, d]
        o = self.feature_mlp(obs) + pos  # [B, t, d]
        if step_inputs is not None:
            o = o + self.step_mlp(step_inputs.to(o.dtype))  # the extra inputs join o_t
        a = self.action_emb(prev_actions) + pos  # [B, t, d]
        oa = torch.stack((o, a), dim=2).view(B, 2 * t, -1)  # [B, 2t, d] = o_1, a_0, o_2, a_1, ...
        return torch.cat((g, oa), dim=1)  # [B, 1 + 2t, d]

    @property
    def has_distance_head(self) -> bool:
        return self.distance is not None

    def features(
        self,
        goal: torch.Tensor,
        obs: torch.Tensor,
        prev_actions: torch.Tensor,
        step_inputs: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Decoder output [B,t,d] at the tokens a_0..a_{t-1}, which the heads read."""
        x = self.drop(self.tokens(goal, obs, prev_actions, step_inputs))  # [B, 1 + 2t, d]
        for block in self.blocks:
            x = block(x)
        x = self.ln_f(x)
        # The token a_{i-1} sits at index 2 + 2(i-1); it has seen o_i, so it predicts the action at o_i.
        return x[:, 2::2]  # [B, t, d]

    def forward(
        self,
        goal: torch.Tensor,
        obs: torch.Tensor,
        prev_actions: torch.Tensor,
        step_inputs: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Logits of a_0..a_{t-1} for goal [B,D], obs [B,t,D], prev_actions [B,t] -> [B,t,4]
        (`step_inputs` [B,t,E] when the policy was built with step_inputs_dim=E)."""
        return self.actor(self.features(goal, obs, prev_actions, step_inputs))  # [B, t, 4]

    def heads(self, *inputs, **kwargs) -> tuple[torch.Tensor, torch.Tensor | None]:
        """(logits [B,t,4], predicted log1p geodesic distance [B,t] or None without the head).

        Takes the arguments of `forward`.
        """
        h = self.features(*inputs, **kwargs)
        return self.actor(h), (self.distance(h) if self.distance is not None else None)

    @torch.no_grad()
    def act(
        self,
        goal: torch.Tensor,
        obs: torch.Tensor,
        prev_actions: torch.Tensor,
        lengths: torch.Tensor | None = None,
        step_inputs: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Logits [B,4] of the next action after the last observation of a context of t <= T steps.

        With `lengths` [B], contexts are right-padded and row i ends at step lengths[i] - 1.
        """
        return next_action_logits(self.forward(goal, obs, prev_actions, step_inputs), lengths)


class DistanceHead(nn.Module):
    """MLP from a decoder state [..., d] to the predicted log1p geodesic distance to the goal [...]."""

    def __init__(self, d_model: int):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(d_model, d_model), nn.GELU(), nn.Linear(d_model, 1))

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        return self.net(h).squeeze(-1)


def distance_target(distance_m: torch.Tensor) -> torch.Tensor:
    """The head's regression target for geodesic distances in metres: log1p(d)."""
    return torch.log1p(distance_m.clamp_min(0))


def distance_from_log(log_distance: torch.Tensor) -> torch.Tensor:
    """Metres from the head's output (the inverse of `distance_target`, clamped at 0)."""
    return torch.expm1(log_distance.clamp_min(0))


def next_action_logits(logits: torch.Tensor, lengths: torch.Tensor | None = None) -> torch.Tensor:
    """Logits [B,A] at each row's last real step of per-step logits [B,t,A] (default: step t-1)."""
    if lengths is None:
        return logits[:, -1]
    rows = torch.arange(logits.shape[0], device=logits.device)
    return logits[rows, (lengths - 1).to(logits.device)]
