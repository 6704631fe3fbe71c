r"""The online VSG: change beliefs that learn, visit after visit, from what the robot saw.

A robot that comes back to a place again and again has two sources on each object: what a
model predicts from the scene graph it left (DeltaVSG on the latest graph), and its own record
of the object (observed at ``n`` visits, changed at ``s`` of them). This module combines them,
per object and variability (state, position, instance), as a Beta-Bernoulli posterior whose
prior mean is the model's prediction:

.. math:: b_i = \frac{\kappa\, m_i + s_i}{\kappa + n_i}

where :math:`m_i` is DeltaVSG's probability on the latest graph (re-run every visit, so the
prior follows the scene's context as it changes) and :math:`\kappa` the prior's strength in
observations, fitted on the validation split (:func:`fit_strength`). An object the robot did
not observe at a visit keeps its counts; a new object starts with none. Beside it:

* **static**: DeltaVSG on the reference scan only, the same for every visit (no learning);
* **history** (a FreMEn-style frequency model, order 0): :math:`(\lambda\, \bar b + s_i) /
  (\lambda + n_i)` with the training split's pooled rate :math:`\bar b` and :math:`\lambda`
  fitted on validation: what the robot's own history says without any model. FreMEn's
  periodic components have nothing to find here (the generator's visit times carry no
  periodicity), so its order-0 model, the observed frequency, is the fair comparison.

The observations: at visit ``t`` the robot senses some objects; for those it learns the
transition's labels (changed since the last visit: moved, removed, state) where they are
defined, the label mask of :func:`vsg_sim.data.pair_labels`. That a sensed object's kind of
change is recognised is an assumption of this model (a robot that re-detects an object knows
whether it stands elsewhere, is gone, or shows another state).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

#: The belief models, in the order tables show them.
BELIEFS = ("static", "online", "history")
#: Candidate prior strengths (observations' worth of the prior) searched on validation.
STRENGTH_GRID: tuple[float, ...] = tuple(float(x) for x in np.geomspace(0.25, 256.0, 31))
_EPS = 1e-6


@dataclass
class ObjectRecord:
    """One place's record of what the robot observed, per object (instance id).

    ``observed[i]`` and ``changed[i]`` are (3,) counts of visits at which object ``i``'s label
    was defined and observed, and at which it was a change; ``last_day[i]`` is the time of the
    last visit that observed it (days since the reference).
    """

    observed: dict[int, FloatArray] = field(default_factory=dict)
    changed: dict[int, FloatArray] = field(default_factory=dict)
    last_day: dict[int, float] = field(default_factory=dict)

    def record(self, ids: IntArray, y: BoolArray, mask: BoolArray, day: float) -> None:
        """Add the observations of one visit: objects ``ids`` (K,), labels and masks (K, 3)."""
        for i, yi, mi in zip(ids.tolist(), y, mask, strict=True):
            n = self.observed.setdefault(i, np.zeros(3))
            s = self.changed.setdefault(i, np.zeros(3))
            n += mi
            s += yi & mi
            self.last_day[i] = day

    def counts(self, ids: IntArray) -> tuple[FloatArray, FloatArray]:
        """((N, 3) observed, (N, 3) changed) counts of objects ``ids`` (0 for unseen ones)."""
        zero = np.zeros(3)
        n = np.array([self.observed.get(i, zero) for i in ids.tolist()]).reshape(-1, 3)
        s = np.array([self.changed.get(i, zero) for i in ids.tolist()]).reshape(-1, 3)
        return n, s

    def since_observed(self, ids: IntArray, day: float) -> FloatArray:
        """(N,) days since each object was last observed (``inf``: never)."""
        return np.array([day - self.last_day.get(i, -np.inf) for i in ids.tolist()])


@dataclass(frozen=True)
class Strengths:
    """The fitted prior strengths, (3,) each, variabilities in order (state, position,
    instance): ``online`` weighs DeltaVSG's prediction, ``history`` the pooled rate."""

    online: tuple[float, float, float]
    history: tuple[float, float, float]
    base_rate: tuple[float, float, float]

    def to_json(self) -> dict[str, object]:
        return {
            "online": [round(x, 4) for x in self.online],
            "history": [round(x, 4) for x in self.history],
            "base_rate": [round(x, 6) for x in self.base_rate],
            "grid": [min(STRENGTH_GRID), max(STRENGTH_GRID), len(STRENGTH_GRID)],
            "selected_on": "validation",
        }


def posterior_mean(prior: FloatArray, observed: FloatArray, changed: FloatArray,
                   strength: Sequence[float]) -> FloatArray:  # fmt: skip
    """(N, 3) Beta-Bernoulli posterior means: prior (N, 3) with ``strength`` (3,) pseudo
    observations, updated by ``changed`` of ``observed`` (N, 3) counts."""
    k = np.asarray(strength, dtype=np.float64)[None, :]
    return np.asarray((k * np.asarray(prior) + changed) / (k + observed))


def online_belief(
    prediction: FloatArray, record: ObjectRecord, ids: IntArray, strengths: Strengths
) -> FloatArray:
    """(N, 3) the online VSG's belief for objects ``ids``: DeltaVSG's ``prediction`` (N, 3) on
    the latest graph updated by the robot's record."""
    n, s = record.counts(ids)
    return posterior_mean(prediction, n, s, strengths.online)


def history_belief(record: ObjectRecord, ids: IntArray, strengths: Strengths) -> FloatArray:
    """(N, 3) the history-only belief: the pooled rate updated by the robot's record."""
    n, s = record.counts(ids)
    prior = np.broadcast_to(np.asarray(strengths.base_rate), n.shape)
    return posterior_mean(prior, n, s, strengths.history)


def _log_likelihood(p: FloatArray, y: FloatArray) -> float:
    q = np.clip(p, _EPS, 1 - _EPS)
    return float(np.sum(y * np.log(q) + (1 - y) * np.log1p(-q)))


def fit_strength(
    prior: FloatArray,
    observed: FloatArray,
    changed: FloatArray,
    y: BoolArray,
    mask: BoolArray,
    grid: Sequence[float] = STRENGTH_GRID,
) -> tuple[float, float, float]:
    """Per variability, the prior strength of ``grid`` that maximises the log-likelihood of the
    next outcomes.

    Args:
        prior: (M, 3) prior means of M (object, visit) rows.
        observed, changed: (M, 3) the record's counts before the visit.
        y, mask: (M, 3) the visit's labels and where they are defined.

    A column without rows or without a positive keeps the grid's largest strength (the prior
    alone).
    """
    out = []
    for k in range(3):
        rows = mask[:, k]
        if not rows.any() or not y[rows, k].any():
            out.append(float(max(grid)))
            continue
        yk = y[rows, k].astype(np.float64)
        scores = [
            _log_likelihood((g * prior[rows, k] + changed[rows, k]) / (g + observed[rows, k]), yk)
            for g in grid
        ]
        out.append(float(grid[int(np.argmax(scores))]))
    return out[0], out[1], out[2]


#: Prior strengths fitted on the validation split of the default multi-visit set (478 places,
#: 5 visits, data seed 0, the shipped checkpoint): ``python -m vsg_sim.benchmark --visits 5``
#: prints them as ``strengths`` in ``long_term.json``; ``tests/learning/test_online.py``
#: refits them. The env's beliefs use them unless given others.
DEFAULT_STRENGTHS = Strengths(
    online=(3.1748, 1.5874, 256.0),
    history=(2.5198, 0.63, 20.1587),
    base_rate=(0.2027, 0.0974, 0.0221),
)


class VisitBelief:
    """One belief of a long-term robot over the visits of one place (the env's belief).

    ``kind``: ``"online"`` (DeltaVSG on the latest graph, updated by observations),
    ``"static"`` (DeltaVSG on the graph each object first appeared in) or ``"history"`` (the
    pooled rate, updated by observations). ``predict(scan) -> (ids, (N, 3))`` is the model
    (unused by ``history``).
    """

    def __init__(
        self,
        kind: str,
        predict: Any,
        strengths: Strengths = DEFAULT_STRENGTHS,
    ) -> None:
        if kind not in BELIEFS:
            raise ValueError(f"belief must be one of {BELIEFS}, got {kind!r}")
        if kind != "history" and not callable(predict):
            raise ValueError(f"the {kind!r} belief needs a model: predict(scan) -> (ids, probs)")
        self.kind = kind
        self.predict = predict
        self.strengths = strengths
        self.record = ObjectRecord()
        self._first: dict[int, FloatArray] = {}

    def start(self) -> None:
        """A new place: forget every object."""
        self.record = ObjectRecord()
        self._first = {}

    def probabilities(self, scan: Any) -> tuple[IntArray, FloatArray]:
        """(ids, (N, 3)) the belief for the objects of ``scan`` (the map of this visit)."""
        ids = np.asarray(scan.objects.instance_ids, dtype=np.int64)
        if self.kind == "history":
            return ids, history_belief(self.record, ids, self.strengths)
        pid, p = self.predict(scan)
        p = np.asarray(p, dtype=np.float64)[np.searchsorted(pid, ids)]
        for i, row in zip(ids.tolist(), p, strict=True):
            self._first.setdefault(i, row)
        if self.kind == "static":
            return ids, np.array([self._first[i] for i in ids.tolist()]).reshape(-1, 3)
        return ids, online_belief(p, self.record, ids, self.strengths)

    def observe(self, ids: IntArray, y: BoolArray, mask: BoolArray, day: float) -> None:
        """What the robot sensed at a visit: objects ``ids`` (K,), labels and masks (K, 3)."""
        self.record.record(np.asarray(ids, dtype=np.int64), y, mask, day)

    def since_observed(self, ids: IntArray, day: float) -> FloatArray:
        """(N,) days since each object was last observed (``inf``: never)."""
        return self.record.since_observed(np.asarray(ids, dtype=np.int64), day)
