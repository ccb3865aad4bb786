"""BC-GRU baseline: the same features and previous-action embedding as the Transformer, fed to a GRU.

Same interface as GCBCTransformer (the ignav.models.inference.Policy protocol: forward, act,
context_length, num_parameters), so the module, the DataModule and the rollouts treat both alike. Each step's input is [feature_mlp(o_t), feature_mlp(g), emb(a_{t-1})]; the
recurrent state starts at zero at the start of every window, exactly the context the Transformer sees.
With `step_inputs_dim` = E > 0 the per-step extra inputs [B, t, E] are mapped to d by their own MLP
and added to feature_mlp(o_t), as in the Transformer.

`step` advances the GRU by one step from a carried hidden state: the episode-long memory that
PolicyInference uses when the module is configured with `episode_state: true` (one GRU step per
action, the state kept for the whole episode instead of re-running a T-step window). Running `step`
over an episode from `initial_state` gives the same logits as `forward` over the whole prefix.
"""

from __future__ import annotations

import torch
from torch import nn

from ignav.errors import IgnavError
from ignav.models.policy import DistanceHead, FeatureMLP, check_step_inputs_arg, next_action_logits
from ignav.task import NUM_ACTIONS


class BCGRU(nn.Module):
    """Goal-conditioned GRU policy: (goal, observations, previous actions) -> logits.

    Args:
        feature_dim: encoder feature size D.
        d_model: width of the feature/action embeddings and of the GRU state.
        n_layers: stacked GRU layers.
        dropout: dropout between GRU layers and on the inputs.
        context_length: window length T (longest context `act` accepts).
        feature_hidden: hidden width of the feature MLP (None: d_model).
        step_inputs_dim: width E of the optional per-step extra inputs (0: none).
        distance_head: add the goal-distance head (`heads`; see ignav.models.policy).
    """

    def __init__(
        self,
        feature_dim: int,
        d_model: int = 384,
        n_layers: int = 2,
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
        self.drop = nn.Dropout(dropout)
        self.gru = nn.GRU(
            3 * d_model,
            d_model,
            num_layers=n_layers,
            batch_first=True,
            dropout=dropout if n_layers > 1 else 0.0,
        )
        self.actor = nn.Sequential(
            nn.Linear(d_model, d_model), nn.GELU(), nn.Linear(d_model, NUM_ACTIONS)
        )
        self.distance = DistanceHead(d_model) if distance_head else None

    def num_parameters(self) -> int:
        """Trainable parameters (the encoder is not part of the policy)."""
        return sum(p.numel() for p in self.parameters() if p.requires_grad)

    def _inputs(self, goal, obs, prev_actions, step_inputs) -> torch.Tensor:
        """GRU inputs [B, t, 3d] of a window."""
        check_step_inputs_arg(step_inputs, self.step_inputs_dim, obs)
        o = self.feature_mlp(obs)  # [B, t, d]
        if step_inputs is not None:
            o = o + self.step_mlp(step_inputs.to(o.dtype))
        g = self.feature_mlp(goal).unsqueeze(1).expand_as(o)  # [B, t, d]
        a = self.action_emb(prev_actions)  # [B, t, d]
        return self.drop(torch.cat((o, g, a), dim=-1))

    @property
    def has_distance_head(self) -> bool:
        return self.distance is not None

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
        """(logits [B,t,4], predicted log1p geodesic distance [B,t] or None without the head)."""
        h = self.features(*inputs, **kwargs)
        return self.actor(h), (self.distance(h) if self.distance is not None else None)

    def features(
        self,
        goal: torch.Tensor,
        obs: torch.Tensor,
        prev_actions: torch.Tensor,
        step_inputs: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """GRU states [B,t,d] after each step, which the heads read."""
        t = obs.shape[1]
        if t > self.context_length:
            raise IgnavError(
                f"context of {t} steps is longer than the model's context_length={self.context_length}"
            )
        h, _ = self.gru(self._inputs(goal, obs, prev_actions, step_inputs))  # [B, t, d]
        return h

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

        With `lengths` [B], contexts are right-padded and row i ends at step lengths[i] - 1 (the GRU
        runs forward in time, so the padding after it never reaches that step).
        """
        return next_action_logits(self.forward(goal, obs, prev_actions, step_inputs), lengths)

    def initial_state(self, n: int, device=None) -> torch.Tensor:
        """The zero hidden state [n_layers, n, d] an episode (or a window) starts from."""
        device = device if device is not None else self.action_emb.weight.device
        return torch.zeros(self.gru.num_layers, n, self.gru.hidden_size, device=device)

    @torch.no_grad()
    def step(
        self,
        goal: torch.Tensor,
        obs: torch.Tensor,
        prev_actions: torch.Tensor,
        hidden: torch.Tensor,
        step_inputs: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """One step of n episodes: goal [n,D], obs [n,D], prev_actions [n], hidden [L,n,d]
        (`step_inputs` [n,E]) -> (logits [n,4] of the next action, the new hidden state)."""
        si = None if step_inputs is None else step_inputs[:, None]
        x = self._inputs(goal, obs[:, None], prev_actions[:, None], si)  # [n, 1, 3d]
        h, hidden = self.gru(x, hidden.contiguous())
        return self.actor(h[:, 0]), hidden
