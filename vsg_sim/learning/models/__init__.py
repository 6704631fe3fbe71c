"""Change-prediction models and their registry.

>>> from vsg_sim.learning.models import get_model
>>> model = get_model("deltavsg", in_channels=120, edge_dim=44)

Every model maps a (batched) graph from :mod:`vsg_sim.learning.embedding` to (N, 3) logits for state,
position and instance change (see :class:`~vsg_sim.learning.models.base.ChangeModel`).
"""

from __future__ import annotations

import inspect
from typing import Any

from vsg_sim.learning.embedding import FeatureLayout
from vsg_sim.learning.models.base import ChangeModel, ModelError
from vsg_sim.learning.models.class_prior import BayesOracle, ClassPrior
from vsg_sim.learning.models.deltavsg import DeltaVSG, DeltaVSGPrior, MPConv
from vsg_sim.learning.models.layout_transformer import LayoutTransformer
from vsg_sim.learning.models.mlp import MLP
from vsg_sim.learning.models.scg import SCGTransformer
from vsg_sim.learning.models.triplet_gnn import TripletConv, TripletGNN
from vsg_sim.suggestions import suggest

MODELS: dict[str, type[ChangeModel]] = {
    cls.name: cls
    for cls in (
        DeltaVSG,
        DeltaVSGPrior,
        MLP,
        LayoutTransformer,
        TripletGNN,
        SCGTransformer,
        ClassPrior,
        BayesOracle,
    )
}


def model_names() -> tuple[str, ...]:
    return tuple(MODELS)


def model_class(name: str) -> type[ChangeModel]:
    """The class registered as ``name``; unknown names raise with close matches listed."""
    try:
        return MODELS[name]
    except KeyError:
        raise ModelError(suggest(name, MODELS, "model", list_known=True)) from None


def get_model(name: str, **kwargs: Any) -> ChangeModel:
    """Build model ``name`` with constructor arguments ``kwargs``.

    Raises:
        ModelError: unknown name (with suggestions) or an argument the model does not take.
    """
    cls = model_class(name)
    params = inspect.signature(cls.__init__).parameters
    unknown = [k for k in kwargs if k not in params]
    if unknown:
        known = [p for p in params if p != "self"]
        raise ModelError(f"model {name!r} takes no argument(s) {unknown}; it takes {known}")
    return cls(**kwargs)


def build_model(name: str, layout: FeatureLayout, **hyper: Any) -> ChangeModel:
    """Build ``name`` for a feature layout: passes ``in_channels`` / ``edge_dim`` /
    ``num_classes`` where the model takes them, plus the hyper-parameters ``hyper``."""
    params = inspect.signature(model_class(name).__init__).parameters
    derived = {
        "in_channels": layout.node_dim,
        "edge_dim": layout.edge_dim,
        "num_classes": layout.num_groups,
    }
    kwargs = {k: v for k, v in derived.items() if k in params}
    kwargs.update(hyper)
    return get_model(name, **kwargs)


__all__ = [
    "MLP",
    "MODELS",
    "BayesOracle",
    "ChangeModel",
    "ClassPrior",
    "DeltaVSG",
    "LayoutTransformer",
    "MPConv",
    "ModelError",
    "SCGTransformer",
    "TripletConv",
    "TripletGNN",
    "build_model",
    "get_model",
    "model_class",
    "model_names",
]
