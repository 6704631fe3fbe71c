"""Planner registry: ``make_planner(name, **kwargs)`` with helpful errors."""

from __future__ import annotations

import difflib
from typing import Any

from vsg_sim.planners.adaptive import AdaptiveActivityPlanner, AdaptivePlanner
from vsg_sim.planners.base import Planner
from vsg_sim.planners.coverage import CoveragePlanner
from vsg_sim.planners.expected import ExpectedDistancePlanner, ExpectedDistanceTrueProbPlanner
from vsg_sim.planners.oracle import OraclePlanner
from vsg_sim.planners.vsg_planner import ClassPriorPlanner, VSGPlanner, VSGTrueProbPlanner

__all__ = [
    "PLANNERS",
    "UnknownPlannerError",
    "available_planners",
    "make_planner",
    "register_planner",
]

PLANNERS: dict[str, type[Planner]] = {
    cls.name: cls
    for cls in (
        CoveragePlanner,
        VSGPlanner,
        ClassPriorPlanner,
        ExpectedDistancePlanner,
        ExpectedDistanceTrueProbPlanner,
        AdaptivePlanner,
        AdaptiveActivityPlanner,
        OraclePlanner,
        VSGTrueProbPlanner,
    )
}


class UnknownPlannerError(KeyError):
    """An unknown planner name; the message lists the known ones."""

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0])


def available_planners(*, include_ground_truth: bool = True) -> tuple[str, ...]:
    """Registered names (sorted); ``include_ground_truth=False`` drops the oracles."""
    return tuple(
        sorted(n for n, c in PLANNERS.items() if include_ground_truth or not c.reads_ground_truth)
    )


def make_planner(name: str, **kwargs: Any) -> Planner:
    """Instantiate a planner by registry name.

    Raises:
        UnknownPlannerError: ``name`` is not registered (the message suggests close names).
        TypeError: a keyword the planner does not accept.
    """
    try:
        cls = PLANNERS[name]
    except KeyError:
        close = difflib.get_close_matches(str(name), list(PLANNERS), n=3, cutoff=0.5)
        hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
        raise UnknownPlannerError(
            f"unknown planner {name!r}.{hint} Known planners: {', '.join(available_planners())}"
        ) from None
    try:
        return cls(**kwargs)
    except TypeError as err:
        raise TypeError(f"planner {name!r}: {err}") from None


def register_planner(cls: type[Planner]) -> type[Planner]:
    """Add a planner class defined outside this package (e.g. ``vsg_sim.rl``'s ``ppo``).

    Registering the same class again is a no-op; another class under a taken name raises
    ``ValueError``. Returns ``cls`` (usable as a decorator).
    """
    if not (isinstance(cls, type) and issubclass(cls, Planner)):
        raise TypeError(f"register_planner needs a Planner subclass, got {cls!r}")
    taken = PLANNERS.get(cls.name)
    if taken is not None and taken is not cls:
        raise ValueError(f"planner name {cls.name!r} is taken by {taken.__qualname__}")
    PLANNERS[cls.name] = cls
    return cls
