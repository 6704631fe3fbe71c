"""Long-term prediction: the visits of each place, with every belief's prediction of each visit.

:func:`visit_inputs` turns a multi-visit data set (:mod:`vsg_sim.data.visits`) into one
:class:`VisitInput` per (place, visit): the objects the robot's map holds when it arrives (the
scene of the previous visit), the labels of what changed since, the generator's true
probabilities, and DeltaVSG's predictions on the latest graph and on the graph each object
first appeared in (the static VSG). :func:`replay_beliefs` then plays the visits in order and
gives each belief's prediction (:mod:`vsg_sim.learning.online`) before every visit, with the
robot observing what an ``observe`` rule says (every object, for the prediction-quality table;
the benchmark feeds what its planner sensed instead). :func:`fit_strengths` chooses the prior
strengths on the validation split's sequences.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vsg_sim.data.labels import LabelConfig, pair_labels
from vsg_sim.data.scene import Dataset
from vsg_sim.data.visits import VisitSequence
from vsg_sim.learning.online import (
    ObjectRecord,
    Strengths,
    fit_strength,
    history_belief,
    online_belief,
)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class VisitInput:
    """One place at one visit, rows = the ``N`` objects of the previous scan (sorted ids).

    Attributes:
        scene_id, visit: the place and the visit (1..T); ``prior_id``, ``scan_id``: the
            previous scan (the robot's map) and the visit's own scan.
        day: days since the reference (``nan`` where the data set records no times).
        ids: (N,) instance ids; ``classes``: (N,) class ids.
        y, mask: (N, 3) labels of the transition and where they are defined.
        p_true: (N, 3) the generator's true probabilities (``None`` on real data).
        latest: (N, 3) DeltaVSG on the previous scan; ``static``: (N, 3) DeltaVSG on the first
            scan of the sequence that holds each object (the reference for most).
    """

    scene_id: str
    visit: int
    prior_id: str
    scan_id: str
    day: float
    ids: IntArray
    classes: IntArray
    y: BoolArray
    mask: BoolArray
    p_true: FloatArray | None
    latest: FloatArray
    static: FloatArray


def visit_inputs(
    dataset: Dataset,
    sequences: Iterable[VisitSequence],
    predict: Callable[[str], tuple[IntArray, FloatArray]],
    truth: object | None = None,
    labels: LabelConfig | None = None,
) -> list[list[VisitInput]]:
    """Per sequence, its :class:`VisitInput` in visit order.

    Args:
        predict: scan id -> (ids, (N, 3) DeltaVSG probabilities) of that scan.
        truth: the generator's :class:`~vsg_sim.synth.GeneratorTruth` (pairs keyed by
            consecutive scans), or ``None``.
    """
    labels = labels or LabelConfig()
    out = []
    for seq in sequences:
        scene = dataset.scene(seq.scene_id)
        first_seen: dict[int, FloatArray] = {}
        visits = []
        for t, (prior_id, scan_id) in enumerate(seq.transitions(), start=1):
            pid, p = predict(prior_id)
            for i, row in zip(pid.tolist(), p, strict=True):
                first_seen.setdefault(i, row)
            lab = pair_labels(scene, prior_id, scan_id, labels)
            ids = lab.instance_ids
            rows = np.searchsorted(pid, ids)
            p_true = None
            if truth is not None:
                pair = truth.pair(prior_id, scan_id)  # type: ignore[attr-defined]
                p_true = np.asarray(pair.probabilities)[np.searchsorted(pair.instance_ids, ids)]
            objs = scene.scan(prior_id).objects
            visits.append(
                VisitInput(
                    scene_id=seq.scene_id,
                    visit=t,
                    prior_id=prior_id,
                    scan_id=scan_id,
                    day=float(seq.days[t]) if seq.days is not None else float("nan"),
                    ids=ids,
                    classes=objs.class_ids[np.searchsorted(objs.instance_ids, ids)],
                    y=lab.y,
                    mask=lab.mask,
                    p_true=p_true,
                    latest=p[rows],
                    static=np.array([first_seen[i] for i in ids.tolist()]).reshape(-1, 3),
                )
            )
        out.append(visits)
    return out


#: ``observe(visit) -> (K,) rows of the visit's objects that the robot sensed``.
Observe = Callable[[VisitInput], IntArray]


def observe_all(visit: VisitInput) -> IntArray:
    """The full-observation rule: the robot observes every object at every visit."""
    return np.arange(len(visit.ids), dtype=np.int64)


def beliefs_before(
    visit: VisitInput, record: ObjectRecord, strengths: Strengths
) -> dict[str, FloatArray]:
    """Each belief's (N, 3) prediction of ``visit``, from what ``record`` holds before it."""
    return {
        "static": visit.static,
        "online": online_belief(visit.latest, record, visit.ids, strengths),
        "history": history_belief(record, visit.ids, strengths),
    }


def record_visit(visit: VisitInput, record: ObjectRecord, rows: IntArray) -> None:
    """Add what the robot observed at ``visit`` (objects ``rows``) to ``record``."""
    record.record(visit.ids[rows], visit.y[rows], visit.mask[rows], visit.day)


def replay_beliefs(
    sequences: Sequence[Sequence[VisitInput]],
    strengths: Strengths,
    observe: Observe = observe_all,
) -> list[list[dict[str, FloatArray]]]:
    """Per sequence and visit, each belief's prediction before the visit (the robot observing
    ``observe``'s objects after it)."""
    out = []
    for seq in sequences:
        record = ObjectRecord()
        per_visit = []
        for visit in seq:
            per_visit.append(beliefs_before(visit, record, strengths))
            record_visit(visit, record, observe(visit))
        out.append(per_visit)
    return out


def pooled_rate(
    dataset: Dataset, sequences: Iterable[VisitSequence], labels: LabelConfig | None = None
) -> tuple[float, float, float]:
    """(3,) the pooled per-visit change rate of each variability over the visits of
    ``sequences`` (the history model's prior mean; computed on the training split)."""
    labels = labels or LabelConfig()
    y = np.zeros(3)
    n = np.zeros(3)
    for seq in sequences:
        scene = dataset.scene(seq.scene_id)
        for prior_id, scan_id in seq.transitions():
            lab = pair_labels(scene, prior_id, scan_id, labels)
            y += (lab.y & lab.mask).sum(axis=0)
            n += lab.mask.sum(axis=0)
    r = y / np.maximum(n, 1)
    return float(r[0]), float(r[1]), float(r[2])


def fit_strengths(
    validation: Sequence[Sequence[VisitInput]], base_rate: tuple[float, float, float]
) -> Strengths:
    """The prior strengths that best predict the validation visits under full observation
    (:func:`vsg_sim.learning.online.fit_strength`, maximum likelihood on a grid)."""
    cols: dict[str, list[np.ndarray]] = {k: [] for k in ("latest", "n", "s", "y", "mask")}
    for seq in validation:
        record = ObjectRecord()
        for v in seq:
            n, s = record.counts(v.ids)
            cols["latest"].append(v.latest)
            cols["n"].append(n)
            cols["s"].append(s)
            cols["y"].append(v.y)
            cols["mask"].append(v.mask)
            record_visit(v, record, observe_all(v))
    if not cols["y"]:
        raise ValueError("no validation visits to fit the prior strengths on")
    latest, n, s = (np.concatenate(cols[k]) for k in ("latest", "n", "s"))
    y = np.concatenate(cols["y"])
    mask = np.concatenate(cols["mask"])
    base = np.broadcast_to(np.asarray(base_rate), latest.shape)
    return Strengths(
        online=fit_strength(latest, n, s, y, mask),
        history=fit_strength(base, n, s, y, mask),
        base_rate=base_rate,
    )
