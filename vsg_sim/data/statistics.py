"""Change statistics of a data set: counts, rates overall, per class and per split.

Rates are over reference -> rescan object pairs (every object of the reference scan against
each of its rescans), the unit of the real 3RScan change statistics the generator matches:

* ``moved``: position label (see :mod:`vsg_sim.data.labels`) among all reference objects;
* ``removed``: instance label among all reference objects;
* ``nonrigid``: listed in the rescan's ``nonrigid`` annotation (full-form rescans only);
* ``state_changed``: state label among objects that carry a state in both scans.

:func:`class_change_counts` and :func:`smoothed_class_rates` are the one per-class change-rate
estimate (counts smoothed towards the overall rate), used by the ``class_prior`` model and the
``class_prior`` planner.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, DTypeLike, NDArray

from vsg_sim.data.labels import INSTANCE, POSITION, STATE, LabelConfig, pair_labels
from vsg_sim.data.scene import SPLITS, Dataset, Scene

if TYPE_CHECKING:
    from torch import Tensor

_Counts = TypeVar("_Counts", NDArray[Any], "Tensor")


def class_change_counts(
    entries: Iterable[tuple[ArrayLike, ArrayLike, ArrayLike]],
    num_classes: int,
    *,
    num_outputs: int = 3,
    dtype: DTypeLike = np.float64,
) -> tuple[NDArray[Any], NDArray[Any]]:
    r"""Changes :math:`k` and labelled objects :math:`n` per class, the counts behind
    :func:`smoothed_class_rates`:

    .. math::
        k_{cv} = \sum_{i:\, c_i = c} y_{iv}\, m_{iv}, \qquad n_{cv} = \sum_{i:\, c_i = c} m_{iv}

    over the objects :math:`i` of every entry, added in entry order, in ``dtype`` (float32 gives
    the same sums as ``torch.Tensor.index_add_`` in the same order). The mask :math:`m` may
    carry weights (e.g. 1/K per sampled future).

    Args:
        entries: one ``(class_ids, y, mask)`` per labelled scan pair or graph.
        num_classes: :math:`C`; class ids index ``[0, C)``.
        num_outputs: :math:`V`, the label columns (state, position, instance).
        dtype: the float type of the counts.

    Shapes:
        - **class_ids:** (N,) int in ``[0, C)``
        - **y:** (N, V) 0/1 labels (bool or float)
        - **mask:** (N, V) bool or non-negative weights
        - **output:** two (C, V) arrays of ``dtype``: :math:`k`, :math:`n`
    """
    k = np.zeros((num_classes, num_outputs), dtype=dtype)
    n = np.zeros_like(k)
    for cls, y, mask in entries:
        m = np.asarray(mask, dtype=dtype)
        c = np.asarray(cls, dtype=np.int64)
        np.add.at(k, c, np.asarray(y, dtype=dtype) * m)
        np.add.at(n, c, m)
    return k, n


def smoothed_class_rates(changes: _Counts, labelled: _Counts, smoothing: float = 2.0) -> _Counts:
    r"""Per-class change rates, each smoothed towards the overall rate of its column.

    .. math::
        \hat p_{cv} = \frac{k_{cv} + \alpha\, \bar p_v}{n_{cv} + \alpha}, \qquad
        \bar p_v = \frac{\sum_c k_{cv}}{\max(\sum_c n_{cv},\ 1)},

    with :math:`k` changes among :math:`n` labelled objects (:func:`class_change_counts`) and
    :math:`\alpha` = ``smoothing`` pseudo-counts. A class never seen gets :math:`\bar p_v`;
    with nothing labelled every rate is 0. The one class-rate formula of the project: the
    ``class_prior`` planner calls it on float64 numpy counts, the ``class_prior`` model on float32
    torch tensors (the same operations on either type).

    Shapes:
        - **changes, labelled:** (C, V), numpy arrays or torch tensors
        - **output:** (C, V), the type and dtype of the input
    """
    overall = changes.sum(0) / labelled.sum(0).clip(min=1)
    return (changes + smoothing * overall) / (labelled + smoothing)


class _Tally:
    """Running counts of one group of reference objects."""

    def __init__(self) -> None:
        self.n = 0
        self.moved = 0
        self.removed = 0
        self.nonrigid = 0
        self.nonrigid_n = 0
        self.state_n = 0
        self.state_changed = 0

    def as_dict(self) -> dict[str, Any]:
        def rate(k: int, n: int) -> float | None:
            return round(k / n, 4) if n else None

        return {
            "n": self.n,
            "moved": rate(self.moved, self.n),
            "removed": rate(self.removed, self.n),
            "nonrigid": rate(self.nonrigid, self.nonrigid_n),
            "state_n": self.state_n,
            "state_changed": rate(self.state_changed, self.state_n),
        }


def _tally_scene(
    scene: Scene, config: LabelConfig, overall: _Tally, per_class: dict[str, _Tally]
) -> int:
    """Add the scene's reference -> rescan pairs; returns the number of added objects."""
    added = 0
    labels = scene.reference.objects.labels
    for rescan, ann in zip(scene.rescans, scene.annotations, strict=True):
        lab = pair_labels(scene, scene.scene_id, rescan.scan_id, config)
        added += len(lab.added_ids)
        nonrigid = np.isin(lab.instance_ids, ann.nonrigid_ids)
        full = ann.form == "full"
        for i, label in enumerate(labels):
            for t in (overall, per_class[label]):
                t.n += 1
                t.moved += int(lab.y[i, POSITION])
                t.removed += int(lab.y[i, INSTANCE])
                if full:
                    t.nonrigid_n += 1
                    t.nonrigid += int(nonrigid[i])
                if lab.mask[i, STATE]:
                    t.state_n += 1
                    t.state_changed += int(lab.y[i, STATE])
    return added


def _summary(values: Iterable[float]) -> dict[str, float]:
    arr = np.asarray(list(values), dtype=float)
    if arr.size == 0:
        return {"mean": 0.0, "min": 0.0, "max": 0.0}
    return {"mean": round(float(arr.mean()), 3), "min": float(arr.min()), "max": float(arr.max())}


def dataset_statistics(dataset: Dataset, config: LabelConfig | None = None) -> dict[str, Any]:
    """All statistics as a JSON-serialisable dict (see the module docstring for the rates)."""
    config = config or LabelConfig()
    overall = _Tally()
    per_class: dict[str, _Tally] = defaultdict(_Tally)
    per_split: dict[str, _Tally] = {}
    added = 0
    for split in SPLITS:
        split_tally = _Tally()
        split_classes: dict[str, _Tally] = defaultdict(_Tally)
        for scene in dataset.split(split):
            added += _tally_scene(scene, config, split_tally, split_classes)
        per_split[split] = split_tally
        for label, t in split_classes.items():
            _merge(per_class[label], t)
        _merge(overall, split_tally)
    objects_per_scan = [len(scan.objects) for scene in dataset for scan in scene.scans]
    predicates: Counter[int] = Counter()
    for scene in dataset:
        for scan in scene.scans:
            predicates.update(scan.relationships.predicates.tolist())
    return {
        "scenes": len(dataset),
        "scans": dataset.num_scans,
        "rescans": dataset.num_scans - len(dataset),
        "split_reference_counts": {s: len(dataset.split(s)) for s in SPLITS},
        "rescans_per_reference_histogram": {
            str(k): v for k, v in sorted(Counter(len(s.rescans) for s in dataset).items())
        },
        "objects_per_scan": _summary(objects_per_scan),
        "relationships_per_scan": _summary(
            len(scan.relationships) for s in dataset for scan in s.scans
        ),
        "relationship_counts": {str(k): v for k, v in sorted(predicates.items())},
        "label_config": {"epsilon": config.epsilon, "position_rule": config.position_rule},
        "reference_rescan_pairs": overall.as_dict(),
        "added_objects": added,
        "per_split": {s: t.as_dict() for s, t in per_split.items()},
        "per_class": {
            label: t.as_dict() for label, t in sorted(per_class.items(), key=lambda kv: -kv[1].n)
        },
    }


def _merge(into: _Tally, other: _Tally) -> None:
    for key in vars(into):
        setattr(into, key, getattr(into, key) + getattr(other, key))


def format_statistics(stats: dict[str, Any], top_classes: int = 25) -> str:
    """A readable text report of :func:`dataset_statistics`."""

    def pct(v: float | None) -> str:
        return "   -  " if v is None else f"{100 * v:5.1f}%"

    o = stats["reference_rescan_pairs"]
    lines = [
        f"scenes {stats['scenes']}  scans {stats['scans']}  rescans {stats['rescans']}  "
        f"splits {stats['split_reference_counts']}",
        f"rescans per reference {stats['rescans_per_reference_histogram']}",
        "objects per scan: mean {mean}  min {min:.0f}  max {max:.0f}".format(
            **stats["objects_per_scan"]
        ),
        f"labels: epsilon {stats['label_config']['epsilon']} m, rule {stats['label_config']['position_rule']!r}",
        "",
        f"{'reference->rescan pairs':<24}{'objects':>8}{'moved':>8}{'removed':>9}{'nonrigid':>9}{'state chg':>10}",
        f"{'all':<24}{o['n']:>8}{pct(o['moved']):>8}{pct(o['removed']):>9}{pct(o['nonrigid']):>9}"
        f"{pct(o['state_changed']):>10}",
    ]
    for split, t in stats["per_split"].items():
        lines.append(
            f"{split:<24}{t['n']:>8}{pct(t['moved']):>8}{pct(t['removed']):>9}{pct(t['nonrigid']):>9}"
            f"{pct(t['state_changed']):>10}"
        )
    lines += ["", f"per class (top {top_classes} by count)"]
    for label, t in list(stats["per_class"].items())[:top_classes]:
        lines.append(
            f"  {label:<22}{t['n']:>8}{pct(t['moved']):>8}{pct(t['removed']):>9}{pct(t['nonrigid']):>9}"
            f"{pct(t['state_changed']):>10}"
        )
    lines.append(f"added objects in rescans: {stats['added_objects']}")
    return "\n".join(lines)
