"""Calibration figures of a data set next to the real 3RScan ones."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vsg_sim.data.scene import Dataset
from vsg_sim.synth.config import (
    PAPER_STATE_CHANGE_RATE,
    REAL_CLASS_RATES,
    REAL_MOVED_RATE,
    REAL_NONRIGID_RATE,
    REAL_REMOVED_RATE,
)
from vsg_sim.synth.ground_truth import GeneratorTruth


def _spearman(a: list[float], b: list[float]) -> float:
    from scipy.stats import spearmanr

    if len(a) < 3:
        return float("nan")
    return float(spearmanr(a, b).statistic)


@dataclass
class _PairCounts:
    """Counts over every reference -> rescan object pair of a data set.

    ``per_class`` maps a class label to ``[objects, moved, removed]``; ``full_pairs`` counts
    the pairs of full-form rescans (the only ones that list nonrigid objects);
    ``state_pairs`` the objects present in both scans with a state in both.
    """

    pairs: int = 0
    moved: int = 0
    removed: int = 0
    nonrigid: int = 0
    full_pairs: int = 0
    state_pairs: int = 0
    state_changed: int = 0
    per_class: dict[str, list[int]] = field(default_factory=dict)


def _count_pairs(dataset: Dataset) -> _PairCounts:
    """Moves, removals, deformations and state changes of all reference objects, per rescan."""
    n = _PairCounts()
    for sc in dataset:
        ref = sc.reference.objects
        for scan, ann in zip(sc.rescans, sc.annotations, strict=True):
            present = np.isin(ref.instance_ids, scan.objects.instance_ids)
            rigid = np.isin(ref.instance_ids, ann.rigid_ids)
            n.pairs += len(ref)
            n.moved += int(rigid.sum())
            n.removed += int((~present).sum())
            if ann.form == "full":
                n.full_pairs += len(ref)
                n.nonrigid += int(np.isin(ref.instance_ids, ann.nonrigid_ids).sum())
            rows = scan.objects.index_of()
            for k, lab in enumerate(ref.labels):
                e = n.per_class.setdefault(lab, [0, 0, 0])
                e[0] += 1
                e[1] += int(rigid[k])
                e[2] += int(not present[k])
                if present[k] and ref.states[k]:
                    other = scan.objects.states[rows[int(ref.instance_ids[k])]]
                    if other:
                        n.state_pairs += 1
                        n.state_changed += int(other != ref.states[k])
    return n


def _rescans_histogram(dataset: Dataset) -> dict[str, int]:
    """Number of rescans (as a string) -> number of scenes, in ascending order."""
    hist: dict[str, int] = {}
    for sc in dataset:
        key = str(len(sc.rescans))
        hist[key] = hist.get(key, 0) + 1
    return dict(sorted(hist.items(), key=lambda t: int(t[0])))


def _relationships_per_reference(dataset: Dataset) -> dict[str, float]:
    """Predicate id (as a string) -> mean count per reference scan."""
    counts: dict[int, int] = {}
    for sc in dataset:
        for p in sc.reference.relationships.predicates.tolist():
            counts[p] = counts.get(p, 0) + 1
    return {str(k): v / max(len(dataset), 1) for k, v in sorted(counts.items())}


def _class_rank_agreement(per_class: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Spearman correlation of the per-class moved / removed rates with the real ones, over
    the classes seen at least 20 times in real 3RScan."""
    common = [x for x, (n, *_rest) in REAL_CLASS_RATES.items() if n >= 20 and x in per_class]
    return {
        "spearman_moved": _spearman(
            [REAL_CLASS_RATES[x][1] for x in common], [per_class[x]["moved"] for x in common]
        ),
        "spearman_removed": _spearman(
            [REAL_CLASS_RATES[x][2] for x in common], [per_class[x]["removed"] for x in common]
        ),
        "spearman_classes": len(common),
    }


def _ground_truth_figures(ground_truth: GeneratorTruth) -> dict[str, list[Any]]:
    """Mean true probability, realised rate and count per variability (state, position,
    instance), over the objects where each label is defined."""
    p_sum = np.zeros(3)
    y_sum = np.zeros(3)
    n_sum = np.zeros(3)
    for t in ground_truth:
        alive = ~t.outcome[:, 2]
        masks = (t.has_state & alive, alive, np.ones(len(alive), dtype=bool))
        for k, m in enumerate(masks):
            p_sum[k] += t.probabilities[m, k].sum()
            y_sum[k] += t.outcome[m, k].sum()
            n_sum[k] += m.sum()
    return {
        "mean_probability": (p_sum / np.maximum(n_sum, 1)).tolist(),
        "realised_rate": (y_sum / np.maximum(n_sum, 1)).tolist(),
        "count": n_sum.astype(int).tolist(),
    }


def calibration_report(
    dataset: Dataset, ground_truth: GeneratorTruth | None = None
) -> dict[str, Any]:
    """Figures of a data set next to the real 3RScan ones (reference -> rescan object pairs).

    Moved = listed in ``rigid``; removed = absent from the rescan; state change = state sets
    differ among objects present in both scans with a state in both; nonrigid over full-form
    rescans. With ``ground_truth``, the mean probabilities and the realised rates are compared.
    """
    n = _count_pairs(dataset)
    counts = [len(s.objects) for sc in dataset for s in sc.scans]
    per_class = {
        lab: {"n": v[0], "moved": v[1] / v[0], "removed": v[2] / v[0]}
        for lab, v in sorted(n.per_class.items())
    }
    walls = sum(lab == "wall" for sc in dataset for lab in sc.reference.objects.labels)
    refs = sum(len(sc.reference.objects) for sc in dataset)
    report: dict[str, Any] = {
        "scenes": len(dataset),
        "scans": dataset.num_scans,
        "split_reference_counts": {
            s: len(dataset.split(s)) for s in ("train", "validation", "test")
        },
        "rescans_per_reference_histogram": _rescans_histogram(dataset),
        "objects_per_scan": {
            "mean": float(np.mean(counts)),
            "min": int(min(counts)),
            "max": int(max(counts)),
        },
        "reference_rescan_object_pairs": n.pairs,
        "moved_rate": n.moved / max(n.pairs, 1),
        "removed_rate": n.removed / max(n.pairs, 1),
        "nonrigid_rate": n.nonrigid / max(n.full_pairs, 1),
        "state_change_rate": n.state_changed / max(n.state_pairs, 1),
        "state_pairs": n.state_pairs,
        "wall_fraction": walls / max(refs, 1),
        **_class_rank_agreement(per_class),
        "per_class": per_class,
        "relationships_per_reference": _relationships_per_reference(dataset),
        "targets": {
            "moved_rate": REAL_MOVED_RATE,
            "removed_rate": REAL_REMOVED_RATE,
            "nonrigid_rate": REAL_NONRIGID_RATE,
            "state_change_rate": PAPER_STATE_CHANGE_RATE,
            "objects_per_scan": 32.3,
        },
    }
    if ground_truth is not None:
        report["ground_truth"] = _ground_truth_figures(ground_truth)
    return report
