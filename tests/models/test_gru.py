"""BC-GRU baseline: same interface as the Transformer, causal by construction."""

import pytest
import torch

from ignav.errors import IgnavError
from ignav.models.gru import BCGRU
from ignav.task import BOS


def test_gru_forward_act_and_causality():
    torch.manual_seed(0)
    model = BCGRU(16, d_model=32, n_layers=2, dropout=0.0, context_length=8).eval()
    goal, obs = torch.randn(2, 16), torch.randn(2, 8, 16)
    prev = torch.randint(0, 4, (2, 8))
    prev[:, 0] = BOS
    logits = model(goal, obs, prev)
    assert logits.shape == (2, 8, 4)
    torch.testing.assert_close(model.act(goal, obs[:, :5], prev[:, :5]), logits[:, 4])
    obs2 = obs.clone()
    obs2[:, 5:] += 1.0
    torch.testing.assert_close(model(goal, obs2, prev)[:, :5], logits[:, :5])
    assert not torch.allclose(model(goal + 1, obs, prev), logits)
    with pytest.raises(IgnavError, match="context_length"):
        model.act(goal, torch.randn(2, 9, 16), torch.zeros(2, 9, dtype=torch.long))
