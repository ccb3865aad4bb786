"""GCBCTransformer: token layout, causality, shared positions, parameter count and act."""

from pathlib import Path

import pytest
import torch

from ignav.errors import IgnavError
from ignav.models.policy import GCBCTransformer
from ignav.task import BOS

D, T = 16, 8


def _model(**kw):
    torch.manual_seed(0)
    kw = {"d_model": 32, "n_layers": 2, "n_heads": 4, "d_ff": 64, "dropout": 0.0, **kw}
    return GCBCTransformer(D, context_length=T, **kw).eval()


def _inputs(B=3, t=T, seed=1):
    g = torch.Generator().manual_seed(seed)
    goal = torch.randn(B, D, generator=g)
    obs = torch.randn(B, t, D, generator=g)
    prev = torch.randint(0, 4, (B, t), generator=g)
    prev[:, 0] = BOS
    return goal, obs, prev


def test_forward_shape_and_act_matches_last_position():
    model = _model()
    goal, obs, prev = _inputs()
    logits = model(goal, obs, prev)
    assert logits.shape == (3, T, 4)
    for t in range(1, T + 1):
        torch.testing.assert_close(model.act(goal, obs[:, :t], prev[:, :t]), logits[:, t - 1])


def test_logit_of_a_t_ignores_everything_after_o_t_and_a_t_minus_1():
    model = _model()
    goal, obs, prev = _inputs()
    base = model(goal, obs, prev)
    for t in range(T - 1):
        obs2, prev2 = obs.clone(), prev.clone()
        obs2[:, t + 1 :] = torch.randn_like(obs2[:, t + 1 :])
        prev2[:, t + 1 :] = (prev2[:, t + 1 :] + 1) % 4
        out = model(goal, obs2, prev2)
        torch.testing.assert_close(out[:, : t + 1], base[:, : t + 1])
        assert not torch.allclose(out[:, t + 1 :], base[:, t + 1 :])


def test_logit_depends_on_its_own_observation_and_previous_action():
    model = _model()
    goal, obs, prev = _inputs()
    base = model(goal, obs, prev)
    t = 3
    obs2 = obs.clone()
    obs2[:, t] += 1.0
    assert not torch.allclose(model(goal, obs2, prev)[:, t], base[:, t])
    prev2 = prev.clone()
    prev2[:, t] = (prev2[:, t] + 1) % 4
    assert not torch.allclose(model(goal, obs, prev2)[:, t], base[:, t])


def test_goal_token_reaches_every_position():
    model = _model()
    goal, obs, prev = _inputs()
    base = model(goal, obs, prev)
    out = model(goal + 1.0, obs, prev)
    assert ((out - base).abs().amax(dim=-1) > 1e-6).all()


def test_positions_shared_within_a_timestep_and_goal_has_none():
    model = _model()
    goal, obs, prev = _inputs(B=1)
    tokens = model.tokens(goal, obs, prev)  # [1, 1 + 2T, d]
    assert tokens.shape == (1, 1 + 2 * T, 32)
    feat = model.feature_mlp(obs)[0]  # [T, d]
    act = model.action_emb(prev)[0]  # [T, d]
    torch.testing.assert_close(tokens[0, 0], model.feature_mlp(goal)[0])
    for i in range(T):
        pos_o = tokens[0, 1 + 2 * i] - feat[i]
        pos_a = tokens[0, 2 + 2 * i] - act[i]
        torch.testing.assert_close(pos_o, pos_a)
        torch.testing.assert_close(pos_o, model.pos_emb[i])
    # Positions are distinct across timesteps (else the order would be lost).
    assert not torch.allclose(model.pos_emb[0], model.pos_emb[1])


def test_context_longer_than_t_is_a_clear_error():
    model = _model()
    goal, obs, prev = _inputs(t=T + 1)
    with pytest.raises(IgnavError, match="context_length=8"):
        model.act(goal, obs, prev)


def test_paper_config_parameter_count_near_27m():
    # The ViT-B/14 recipe: CLS of the last 4 blocks + mean patch token, 5 x 768 = 3840 features.
    from omegaconf import OmegaConf

    cfg = OmegaConf.load(Path(__file__).parents[2] / "conf/model/transformer.yaml")
    model = GCBCTransformer(
        3840,
        d_model=cfg.policy.d_model,
        n_layers=cfg.policy.n_layers,
        n_heads=cfg.policy.n_heads,
        d_ff=cfg.policy.d_ff,
        context_length=8,
        feature_hidden=cfg.policy.feature_hidden,
    )
    n = model.num_parameters()
    print(f"paper-config trainable parameters: {n:,}")
    assert (cfg.policy.d_model, cfg.policy.n_layers, cfg.policy.n_heads, cfg.policy.d_ff) == (
        384,
        12,
        8,
        1024,
    )
    assert abs(n - 27e6) / 27e6 < 0.10
