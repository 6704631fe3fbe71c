"""The object-set network: shapes, permutation equivariance, any number of objects."""

from __future__ import annotations

import torch

from vsg_sim.envs.observation import flat_feature_names
from vsg_sim.rl.policy import ObjectSetNetwork

F = len(flat_feature_names(True))


def _obs(m: int, n: int, gen: torch.Generator) -> torch.Tensor:
    rows = torch.zeros(m, F)
    rows[:n, 0] = 1.0
    rows[:n, 3] = torch.rand(n, generator=gen) * 10
    rows[:n, 6 + 5] = 1.0
    rows[:n, -3:] = torch.rand(n, 3, generator=gen)
    return torch.cat([rows.ravel(), torch.tensor([2.0])])[None, :]


def test_shapes_and_permutation_equivariance() -> None:
    gen = torch.Generator().manual_seed(0)
    net = ObjectSetNetwork(F, with_variability=True, hidden=16)
    for p in net.parameters():  # a non-trivial scorer (the real init scores near zero)
        torch.nn.init.normal_(p, std=0.5, generator=gen)
    obs = _obs(6, 4, torch.Generator().manual_seed(1))
    logits, value = net(obs)
    assert logits.shape == (1, 6) and value.shape == (1, 1)
    perm = torch.tensor([3, 1, 0, 2, 4, 5])
    rows = obs[0, :-1].reshape(6, F)[perm]
    logits_p, value_p = net(torch.cat([rows.ravel(), obs[0, -1:]])[None, :])
    torch.testing.assert_close(logits_p[0], logits[0, perm])
    torch.testing.assert_close(value_p, value)
    # padding rows do not change the scores of the objects
    padded, _ = net(_obs(9, 4, torch.Generator().manual_seed(1)))
    torch.testing.assert_close(padded[0, :4], logits[0, :4])
