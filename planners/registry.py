"""The planner registry: every planner by name, and the one place where a planner's needs are met.

A planner is one class (its ``name``, ``label``, ``colour`` and ``needs``, see
:class:`~vsg_sim.planners.base.Planner`) and one line in :data:`PLANNERS`. Planners defined
above this package (they need torch, a trained policy ...) are registered by import path,
``"module:Class"``, and imported on first use: this package imports nothing above it, and a
spawned worker process finds them without any set-up. Everything that lists, builds or colours
planners reads this registry: the benchmark's options and plots, the command lines' choices,
the RL evaluation and the Rerun recordings.

>>> from vsg_sim.planners import available_planners, make_planner, planner_class
>>> planner_class("vsg").needs
frozenset({<Need.MODEL_PROBABILITIES: 'model_probabilities'>})
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from vsg_sim.planners.adaptive import AdaptiveActivityPlanner, AdaptivePlanner
from vsg_sim.planners.base import Planner, PlanningProblem, RealisedChanges
from vsg_sim.planners.bayes_optimal import (
    BayesOptimalJointPlanner,
    BayesOptimalPlanner,
    BayesOptimalTrueProbPlanner,
)
from vsg_sim.planners.coverage import CoveragePlanner
from vsg_sim.planners.expected import ExpectedDistancePlanner, ExpectedDistanceTrueProbPlanner
from vsg_sim.planners.lookahead import LookaheadPlanner, SightedLookaheadPlanner
from vsg_sim.planners.needs import CONSTRUCTOR_ARGUMENTS, PROBABILITY_NEEDS, Need
from vsg_sim.planners.oracle import OraclePlanner
from vsg_sim.planners.random_valid import RandomValidPlanner
from vsg_sim.planners.sighted import SightedAdaptivePlanner
from vsg_sim.planners.vsg_planner import ClassPriorPlanner, VSGPlanner, VSGTrueProbPlanner
from vsg_sim.suggestions import suggest

__all__ = [
    "PLANNERS",
    "PlannerSupply",
    "UnknownPlannerError",
    "available_planners",
    "make_planner",
    "planner_class",
    "prepare_planner",
    "problem_for",
    "register_planner",
]

#: name -> the class, or ``"module:Class"`` for a planner imported on first use.
PLANNERS: dict[str, type[Planner] | str] = {
    **{
        cls.name: cls
        for cls in (
            CoveragePlanner,
            VSGPlanner,
            ClassPriorPlanner,
            ExpectedDistancePlanner,
            ExpectedDistanceTrueProbPlanner,
            AdaptivePlanner,
            AdaptiveActivityPlanner,
            LookaheadPlanner,
            SightedAdaptivePlanner,
            SightedLookaheadPlanner,
            BayesOptimalPlanner,
            BayesOptimalTrueProbPlanner,
            BayesOptimalJointPlanner,
            OraclePlanner,
            VSGTrueProbPlanner,
            RandomValidPlanner,
        )
    },
    "ppo": "vsg_sim.rl.planner:PPOPlanner",
    "set_ppo": "vsg_sim.rl.set_planner:SetPPOPlanner",
}

#: What meets a need: called with the need, returns its value (``None``: not available).
PlannerSupply = Callable[[Need], Any]


class UnknownPlannerError(KeyError):
    """An unknown planner name; the message lists the known ones."""

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0])


def planner_class(name: str) -> type[Planner]:
    """The class registered as ``name`` (importing it if it is registered by path).

    Raises:
        UnknownPlannerError: ``name`` is not registered (the message suggests close names).
    """
    try:
        entry = PLANNERS[name]
    except (KeyError, TypeError):
        raise UnknownPlannerError(
            suggest(str(name), sorted(PLANNERS), "planner", cutoff=0.5, list_known=True)
        ) from None
    if isinstance(entry, str):
        module, _, attr = entry.partition(":")
        cls = getattr(importlib.import_module(module), attr)
        if not (isinstance(cls, type) and issubclass(cls, Planner)) or cls.name != name:
            raise TypeError(f"planner {name!r}: {entry} is not a Planner named {name!r}")
        PLANNERS[name] = entry = cls
    return entry


def available_planners(*, include_ground_truth: bool = True) -> tuple[str, ...]:
    """Registered names (sorted); ``include_ground_truth=False`` drops those reading truth."""
    names = sorted(PLANNERS)
    if include_ground_truth:
        return tuple(names)
    return tuple(n for n in names if not planner_class(n).reads_ground_truth)


def make_planner(name: str, **kwargs: Any) -> Planner:
    """Instantiate a planner by registry name.

    Raises:
        UnknownPlannerError: ``name`` is not registered (the message suggests close names).
        TypeError: a keyword the planner does not accept.
    """
    cls = planner_class(name)
    try:
        return cls(**kwargs)
    except TypeError as err:
        raise TypeError(f"planner {name!r}: {err}") from None


def register_planner(cls: type[Planner] | str, name: str | None = None) -> type[Planner] | str:
    """Add a planner: a class, or ``"module:Class"`` with its ``name`` (imported on first use).

    Registering the same entry again is a no-op; another one under a taken name raises
    ``ValueError``. Returns ``cls`` (usable as a class decorator).
    """
    if isinstance(cls, str):
        if not name or ":" not in cls:
            raise ValueError("register_planner('module:Class', name=...) needs both")
        key = name
    elif isinstance(cls, type) and issubclass(cls, Planner):
        key = cls.name
    else:
        raise TypeError(f"register_planner needs a Planner subclass or 'module:Class', got {cls!r}")
    taken = PLANNERS.get(key)
    if taken is not None and taken is not cls and not _same_entry(taken, cls):
        raise ValueError(f"planner name {key!r} is taken by {_describe(taken)}")
    if taken is None or isinstance(taken, str):
        PLANNERS[key] = cls
    return cls


def _same_entry(a: type[Planner] | str, b: type[Planner] | str) -> bool:
    return _describe(a) == _describe(b)


def _describe(entry: type[Planner] | str) -> str:
    return entry if isinstance(entry, str) else f"{entry.__module__}:{entry.__qualname__}"


def problem_for(
    cls: type[Planner], problem: PlanningProblem, supply: PlannerSupply
) -> tuple[PlanningProblem, RealisedChanges | None]:
    """``problem`` with the change probabilities ``cls`` needs (none if it needs none), and the
    realised changes if it needs them.

    Raises:
        ValueError: ``supply`` has nothing for a need of ``cls`` (the message names both).
    """
    probs = None
    for need in cls.needs & PROBABILITY_NEEDS:
        probs = _supplied(cls, need, supply)
    realised = None
    if Need.REALISED_CHANGES in cls.needs:
        realised = RealisedChanges(_supplied(cls, Need.REALISED_CHANGES, supply))
    return replace(problem, change_probs=probs), realised


def prepare_planner(
    name: str, problem: PlanningProblem, supply: PlannerSupply, **kwargs: Any
) -> tuple[Planner, PlanningProblem, RealisedChanges | None]:
    """The planner ``name`` built with its needs met from ``supply``, and the problem (and
    realised changes) to reset it with: ``run_episode(planner, problem, inspector,
    realised=realised)``. ``kwargs`` go to the constructor (e.g. ``tsp_config``)."""
    cls = planner_class(name)
    for need, keyword in CONSTRUCTOR_ARGUMENTS.items():
        if need in cls.needs:
            kwargs[keyword] = supply(need) if need is Need.POLICY else _supplied(cls, need, supply)
    planner = make_planner(name, **kwargs)
    ready, realised = problem_for(cls, problem, supply)
    return planner, ready, realised


def _supplied(cls: type[Planner], need: Need, supply: PlannerSupply) -> Any:
    value = supply(need)
    if value is None:
        raise ValueError(
            f"planner {cls.name!r} needs {need.value}, which this run does not have"
            + (
                " (real data has no true probabilities or generator truth): leave it out"
                if need is Need.TRUE_PROBABILITIES
                else ""
            )
        )
    return value
