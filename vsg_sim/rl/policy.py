"""A MaskablePPO policy over the object set: one shared network scores every object.

The flat observation (:mod:`vsg_sim.envs.observation`) holds ``M`` rows of ``F`` per-object features
and the number of changes still to find. A plain MLP reads that vector as ``M * F`` unrelated
numbers and must learn the same rule ``M`` times; this policy applies the same small network
to each object instead (a Deep Sets / one-layer graph network over the object set):

.. math::

    h_i = \\phi([x_i, g]), \\qquad c = \\frac{\\sum_i u_i h_i}{\\sum_i u_i}, \\qquad
    \\ell_i = \\psi([h_i, c, g]), \\qquad V = \\rho([c, g])

with ``x_i`` object ``i``'s features (plus ``log1p`` of its driving distance and its combined
change probability), ``g`` the number of changes to find, ``u_i`` 1 for objects not yet
visited. The logits ``\\ell`` go to sb3-contrib's masked categorical distribution; ``V`` is the
value. The weights do not depend on ``M``: a policy trained at one ``max_objects`` scores
scenes of any size (the ``ppo`` planner builds ``M = N`` rows).

Shapes: observation (B, M * F + 1) -> logits (B, M), value (B, 1).
"""

from __future__ import annotations

import itertools
from typing import Any

import torch as th
from torch import nn

#: Columns of the flat per-object rows this network reads (see vsg_sim.envs.observation).
VISITED, DISTANCE, HAS_STATE = 1, 3, 4
#: Driving distances are divided by this before the network sees them (m).
DISTANCE_SCALE = 10.0


def _mlp(sizes: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in itertools.pairwise(sizes):
        layers += [nn.Linear(a, b), nn.Tanh()]
    return nn.Sequential(*layers[:-1])  # no activation after the last layer


class ObjectSetNetwork(nn.Module):
    """The per-object scorer and the value head (see the module docstring).

    Args:
        object_features: ``F``, columns per object row of the flat observation.
        with_variability: the last three columns are predicted probabilities.
        hidden: width of every hidden layer.
    """

    def __init__(self, object_features: int, with_variability: bool, hidden: int = 64) -> None:
        super().__init__()
        self.object_features = int(object_features)
        self.with_variability = bool(with_variability)
        self.hidden = int(hidden)
        extra = 2 + (1 if with_variability else 0)  # log1p(d), goal, p_any
        self.encode = _mlp([self.object_features + extra, hidden, hidden])
        self.score = _mlp([2 * hidden + 1, hidden, 1])
        self.value = _mlp([hidden + 1, hidden, 1])
        self.reset_parameters()

    def reset_parameters(self) -> None:
        for module in self.modules():
            if isinstance(module, nn.Linear):
                nn.init.orthogonal_(module.weight, gain=2**0.5)
                nn.init.zeros_(module.bias)
        last = self.score[-1]
        assert isinstance(last, nn.Linear)
        nn.init.orthogonal_(last.weight, gain=0.01)  # near-uniform first policy

    def forward(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """(B, M * F + 1) -> logits (B, M), value (B, 1)."""
        f = self.object_features
        b = obs.shape[0]
        m = (obs.shape[1] - 1) // f
        x = obs[:, : m * f].reshape(b, m, f)
        goal = obs[:, m * f :] / 10.0  # (B, 1)
        dist = x[..., DISTANCE : DISTANCE + 1]
        parts = [x.clone(), th.log1p(dist), goal[:, None, :].expand(b, m, 1)]
        parts[0][..., DISTANCE] = dist[..., 0] / DISTANCE_SCALE
        if self.with_variability:
            p = x[..., -3:]
            ps = p[..., 0] * x[..., HAS_STATE]
            p_any = 1.0 - (1.0 - ps) * (1.0 - p[..., 1]) * (1.0 - p[..., 2])
            parts.append(p_any[..., None])
        h = self.encode(th.cat(parts, dim=-1))  # (B, M, H)
        open_ = x[..., 0] * (1.0 - x[..., VISITED])  # (B, M) valid and not visited
        weight = open_ / open_.sum(dim=1, keepdim=True).clamp(min=1.0)
        ctx = th.einsum("bm,bmh->bh", weight, h)  # (B, H)
        logits = self.score(th.cat([h, ctx[:, None, :].expand(b, m, -1), parts[2]], -1))
        value = self.value(th.cat([ctx, goal], dim=-1))
        return logits[..., 0], value


class _Extractor(nn.Module):
    """sb3's ``mlp_extractor`` slot: latent_pi = the logits, latent_vf = the value."""

    def __init__(self, network: ObjectSetNetwork, num_actions: int) -> None:
        super().__init__()
        self.network = network
        self.latent_dim_pi = num_actions
        self.latent_dim_vf = 1

    def forward(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        out: tuple[th.Tensor, th.Tensor] = self.network(features)
        return out

    def forward_actor(self, features: th.Tensor) -> th.Tensor:
        out: th.Tensor = self.network(features)[0]
        return out

    def forward_critic(self, features: th.Tensor) -> th.Tensor:
        out: th.Tensor = self.network(features)[1]
        return out


def object_set_policy_class() -> type:
    """The sb3-contrib policy class (built on first use: sb3-contrib is an optional extra)."""
    global _POLICY_CLASS
    if _POLICY_CLASS is None:
        _POLICY_CLASS = _make_policy_class()
    return _POLICY_CLASS


_POLICY_CLASS: type | None = None


def _make_policy_class() -> type:
    from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy

    class ObjectSetPolicy(MaskableActorCriticPolicy):
        """MaskableActorCriticPolicy whose actor and critic are an :class:`ObjectSetNetwork`."""

        def __init__(
            self,
            *args: Any,
            object_features: int,
            with_variability: bool,
            hidden: int = 64,
            **kwargs: Any,
        ) -> None:
            self.object_features = object_features
            self.with_variability = with_variability
            self.hidden = hidden
            kwargs["ortho_init"] = False  # the network initialises itself
            super().__init__(*args, **kwargs)

        def _build_mlp_extractor(self) -> None:
            net = ObjectSetNetwork(self.object_features, self.with_variability, self.hidden)
            n_actions = int(self.action_space.n)  # type: ignore[attr-defined]
            self.mlp_extractor = _Extractor(net, n_actions)  # type: ignore[assignment]

        def _build(self, lr_schedule: Any) -> None:
            super()._build(lr_schedule)
            # the network's outputs are the action logits and the value
            self.action_net = nn.Identity()
            self.value_net = nn.Identity()  # type: ignore[assignment]
            self.optimizer = self.optimizer_class(
                self.parameters(),
                lr=lr_schedule(1),  # type: ignore[call-arg]
                **self.optimizer_kwargs,
            )

        def _get_constructor_parameters(self) -> dict[str, Any]:
            data: dict[str, Any] = super()._get_constructor_parameters()
            data.update(
                object_features=self.object_features,
                with_variability=self.with_variability,
                hidden=self.hidden,
            )
            return data

    ObjectSetPolicy.__module__ = __name__
    ObjectSetPolicy.__qualname__ = "ObjectSetPolicy"
    return ObjectSetPolicy


def __getattr__(name: str) -> Any:
    # ``vsg_sim.rl.policy.ObjectSetPolicy`` resolves lazily (saved sb3 models name it)
    if name == "ObjectSetPolicy":
        return object_set_policy_class()
    raise AttributeError(name)


__all__ = ["DISTANCE_SCALE", "ObjectSetNetwork", "object_set_policy_class"]
