"""Which reference -> rescan pairs are trials, and which n each supports.

A pair supports n when it has at least n *findable* changes of the kinds the protocol counts:
changed objects that the noiseless sensor sees from the spot the base can reach (changes
inside cabinets or behind furniture cannot be found by any planner), or, with
``sensing="label"``, the labelled changes themselves. :func:`detectable_change_counter`
measures that in a probe env; :func:`plan_jobs` turns the counts into
:class:`~vsg_sim.benchmark.config.PairJob`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any, NamedTuple

import numpy as np

from vsg_sim.benchmark.config import BenchmarkConfig, PairJob
from vsg_sim.benchmark.protocol import counted_changes
from vsg_sim.data.labels import pair_labels
from vsg_sim.data.scene import Dataset


class ChangeCount(NamedTuple):
    """A pair's changes of the kinds that count, and how many of them can be found."""

    counted: int
    detectable: int


#: ``(scene, prior_id, realised_id) -> ChangeCount``.
ChangeCounter = Callable[[Any, str, str], ChangeCount]


def plan_jobs(
    dataset: Dataset, config: BenchmarkConfig, inspectable: ChangeCounter
) -> list[PairJob]:
    """The reference -> rescan pairs of the split and the n values each supports.

    ``inspectable(scene, prior_id, realised_id)`` counts the pair's changes that count and
    those of them that are DETECTABLE (changed objects the noiseless sensor sees from their
    viewpoints); a pair supports n when it has at least n detectable ones. Each job records
    both counts (the report shows what no planner could find). Job indices count every pair of the split in order, so
    they (and the episode seeds derived from them) do not depend on ``max_pairs``. The first
    ``config.record_pairs`` jobs are the ones the recording shows (``record``).
    """
    jobs = []
    k = 0
    for scene in dataset.split(config.split):
        for rescan in scene.rescans:
            count = inspectable(scene, scene.scene_id, rescan.scan_id)
            ns = tuple(n for n in config.n_values if n <= count.detectable)
            if ns:
                jobs.append(
                    PairJob(
                        k,
                        scene.scene_id,
                        scene.scene_id,
                        rescan.scan_id,
                        ns,
                        counted_changes=count.counted,
                        detectable_changes=count.detectable,
                    )
                )
            k += 1
    if config.max_pairs is not None and len(jobs) > config.max_pairs:
        rng = np.random.default_rng(config.seed)
        keep = np.sort(rng.permutation(len(jobs))[: config.max_pairs])
        jobs = [jobs[int(i)] for i in keep]
    return [replace(j, record=k < config.record_pairs) for k, j in enumerate(jobs)]


def detectable_change_counter(
    dataset: Dataset, scan_transforms: Mapping[str, Any], config: BenchmarkConfig
) -> ChangeCounter:
    """A counter of findable changes that count, backed by one probe env on the split (of the
    run's loaded data set)."""
    from vsg_sim.envs.change_detection import EpisodeError, VSGChangeDetectionEnv

    protocol = config.protocol
    probe = VSGChangeDetectionEnv(
        dataset,
        split=config.split,
        max_objects=256,
        cache_size=0,
        scan_transforms=scan_transforms,
    )

    def inspectable(scene: Any, prior_id: str, realised_id: str) -> ChangeCount:
        rows, changed = probe.true_changes(scene, prior_id, realised_id)
        lab = pair_labels(scene, prior_id, realised_id, probe.config.labels)
        counted = counted_changes(lab.y, lab.mask, protocol)[rows]
        total = (
            int(counted.sum()) if protocol.sensing == "label" else int((changed & counted).sum())
        )
        if not (changed & counted).any():
            return ChangeCount(total, 0)
        try:
            probe.reset(
                seed=0, options={"scene_id": scene.scene_id, "pair": (prior_id, realised_id)}
            )
        except EpisodeError:  # no room for the base in this scan
            return ChangeCount(total, 0)
        if protocol.sensing == "label":
            return ChangeCount(total, total)
        return ChangeCount(total, int((probe.detectable_changes() & counted).sum()))

    return inspectable
