"""A pointer policy over the object set: attention between objects, one logit per object.

Each object ``i`` is a row ``x_i`` of the flat observation (:mod:`vsg_sim.envs.observation`:
valid, visited, detected, driving distance from the robot, has_state, movable, NYU40 group,
the three predicted probabilities) plus ``log1p`` of its distance, its combined change
probability and the changes still to find ``g``. The network is

.. math::

    h^0_i = \\phi(x_i), \\qquad
    h^{l+1}_i = h^l_i + \\mathrm{FFN}\\big(h^l_i + \\sum_j \\alpha^{l}_{ij} W_v h^l_j\\big),
    \\qquad
    \\alpha^l_{ij} = \\operatorname{softmax}_{j \\in O \\cup \\{i\\}}
        \\Big(\\frac{(W_q h_i)^\\top W_k h_j}{\\sqrt{d}} - w_{l} \\log(1 + D_{ij})\\Big)

(per head; ``O`` the objects still open: valid and not visited; ``D`` the driving distances
between the objects' viewpoints, when given, so that an object's score can depend on what
lies near it), then the pointer head ``\\ell_i = \\psi([h_i, \\bar h, g])`` and the value
``V = \\rho([\\bar h, \\max_O h, g])`` with ``\\bar h`` the mean of ``h`` over ``O``. The
weights do not depend on ``M``: permutation-equivariant logits, invariant value, any
number of objects (the ``set_ppo`` planner builds ``M = N`` rows).

Shapes: observation (B, M * F + 1), distances (B, M, M) or None -> logits (B, M), value (B,).
"""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass

import torch as th
from torch import nn

from vsg_sim.rl.policy import DISTANCE, DISTANCE_SCALE, HAS_STATE, VISITED


@dataclass(frozen=True)
class SetPolicyConfig:
    """Sizes of :class:`SetPointerNetwork` (saved in the checkpoint).

    Attributes:
        object_features: ``F``, columns per object row of the flat observation.
        with_variability: the last three columns are predicted probabilities.
        hidden: width of the object embeddings.
        heads: attention heads (``hidden`` must divide by it).
        layers: attention blocks (0: a Deep Sets network, no interaction but the pooling).
        pairwise: the attention reads the distances between objects (a bias per head).
    """

    object_features: int
    with_variability: bool = True
    hidden: int = 64
    heads: int = 4
    layers: int = 1
    pairwise: bool = True

    def __post_init__(self) -> None:
        for name in ("object_features", "hidden", "heads"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"SetPolicyConfig.{name} must be an int >= 1, got {v!r}")
        if isinstance(self.layers, bool) or not isinstance(self.layers, int) or self.layers < 0:
            raise ValueError(f"SetPolicyConfig.layers must be an int >= 0, got {self.layers!r}")
        if self.hidden % self.heads:
            raise ValueError(
                f"SetPolicyConfig.hidden ({self.hidden}) must divide by heads ({self.heads})"
            )

    def to_dict(self) -> dict[str, int | bool]:
        return asdict(self)


def _mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in itertools.pairwise(sizes):
        layers += [nn.Linear(a, b), nn.Tanh()]
    return nn.Sequential(*layers[:-1])


class _Block(nn.Module):
    """One masked multi-head attention block with a distance bias and a feed-forward part."""

    def __init__(self, hidden: int, heads: int) -> None:
        super().__init__()
        self.heads = heads
        self.qkv = nn.Linear(hidden, 3 * hidden)
        self.out = nn.Linear(hidden, hidden)
        self.ffn = _mlp([hidden, hidden, hidden])
        self.norm = nn.LayerNorm(hidden)
        self.distance_weight = nn.Parameter(th.ones(heads))

    def forward(self, h: th.Tensor, keys: th.Tensor, dist: th.Tensor | None) -> th.Tensor:
        b, m, width = h.shape
        q, k, v = self.qkv(h).view(b, m, 3, self.heads, -1).permute(2, 0, 3, 1, 4)
        score = q @ k.transpose(-1, -2) / (width // self.heads) ** 0.5  # (B, heads, M, M)
        if dist is not None:
            score = score - self.distance_weight[None, :, None, None] * dist[:, None]
        score = score.masked_fill(~keys[:, None], float("-inf"))
        att = th.softmax(score, dim=-1) @ v  # (B, heads, M, d)
        mixed = self.out(att.transpose(1, 2).reshape(b, m, width))
        return self.norm(h + self.ffn(h + mixed))


class SetPointerNetwork(nn.Module):
    """The set encoder, pointer head and value head (see the module docstring).

    Args:
        config: the sizes.
    """

    def __init__(self, config: SetPolicyConfig) -> None:
        super().__init__()
        self.config = config
        f, hidden = config.object_features, config.hidden
        extra = 2 + (1 if config.with_variability else 0)  # log1p(d), goal, p_any
        self.encode = _mlp([f + extra, hidden, hidden])
        self.blocks = nn.ModuleList(_Block(hidden, config.heads) for _ in range(config.layers))
        self.pointer = _mlp([2 * hidden + 1, hidden, 1])
        self.value = _mlp([2 * hidden + 1, hidden, 1])
        self.reset_parameters()

    @property
    def with_variability(self) -> bool:
        return self.config.with_variability

    def reset_parameters(self) -> None:
        for module in self.modules():
            if isinstance(module, nn.Linear):
                nn.init.orthogonal_(module.weight, gain=2**0.5)
                nn.init.zeros_(module.bias)
        for block in self.blocks:
            assert isinstance(block, _Block)
            nn.init.orthogonal_(block.out.weight, gain=0.5)
            nn.init.ones_(block.distance_weight)
            block.norm.reset_parameters()
        for head, gain in ((self.pointer, 0.01), (self.value, 1.0)):
            last = head[-1]
            assert isinstance(last, nn.Linear)
            nn.init.orthogonal_(last.weight, gain=gain)  # near-uniform first policy

    def _inputs(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """(B, M * F + 1) -> per-object inputs (B, M, F'), open mask (B, M), goal (B, 1)."""
        f = self.config.object_features
        b = obs.shape[0]
        m = (obs.shape[1] - 1) // f
        x = obs[:, : m * f].reshape(b, m, f)
        goal = obs[:, m * f :] / 10.0
        dist = x[..., DISTANCE : DISTANCE + 1]
        scaled = th.cat([x[..., :DISTANCE], dist / DISTANCE_SCALE, x[..., DISTANCE + 1 :]], -1)
        parts = [scaled, th.log1p(dist), goal[:, None, :].expand(b, m, 1)]
        if self.config.with_variability:
            p = x[..., -3:]
            ps = p[..., 0] * x[..., HAS_STATE]
            p_any = 1.0 - (1.0 - ps) * (1.0 - p[..., 1]) * (1.0 - p[..., 2])
            parts.append(p_any[..., None])
        open_ = (x[..., 0] > 0.5) & (x[..., VISITED] < 0.5)
        return th.cat(parts, dim=-1), open_, goal

    def forward(
        self, obs: th.Tensor, distances: th.Tensor | None = None
    ) -> tuple[th.Tensor, th.Tensor]:
        """Logits (B, M) (unmasked: the caller masks) and value (B,)."""
        inputs, open_, goal = self._inputs(obs)
        m = inputs.shape[1]
        h = self.encode(inputs)
        if self.blocks and self.config.pairwise and distances is None:
            raise ValueError(
                "this SetPointerNetwork reads the distances between objects (pairwise=True): "
                "pass distances (B, M, M)"
            )
        if self.blocks:
            eye = th.eye(m, dtype=th.bool, device=obs.device)[None]
            keys = open_[:, None, :] | eye  # (B, M, M): open objects, and always oneself
            dist = th.log1p(distances) if (self.config.pairwise and distances is not None) else None
            for block in self.blocks:
                h = block(h, keys, dist)
        w = open_.to(h.dtype)
        mean = (w[..., None] * h).sum(1) / w.sum(1, keepdim=True).clamp(min=1.0)
        peak = h.masked_fill(~open_[..., None], -1e4).amax(1)
        peak = th.where(open_.any(1, keepdim=True), peak, th.zeros_like(peak))
        value = self.value(th.cat([mean, peak, goal], -1))
        return self._pointer(h, mean, goal), value[..., 0]

    def _pointer(self, h: th.Tensor, mean: th.Tensor, goal: th.Tensor) -> th.Tensor:
        """The pointer head on ``[h_i, mean, g]`` (B, M, H), (B, H), (B, 1) -> (B, M).

        Its first layer is split by input: ``W [h_i, mean, g] + b = W_h h_i + (W_m mean +
        W_g g + b)``, the second term once per row of the batch rather than per object (the
        same function, half the work of that layer)."""
        first, last = self.pointer[0], self.pointer[-1]
        assert isinstance(first, nn.Linear) and isinstance(last, nn.Linear)
        width = h.shape[-1]
        w = first.weight
        shared = nn.functional.linear(th.cat([mean, goal], -1), w[:, width:], first.bias)
        z = th.tanh(nn.functional.linear(h, w[:, :width]) + shared[:, None])
        return nn.functional.linear(z, last.weight, last.bias)[..., 0]


__all__ = ["SetPointerNetwork", "SetPolicyConfig"]
