"""The benchmark's Rerun recording: the first pairs' scenes, changes, trajectories and curves.

What is logged and how lives in :mod:`vsg_sim.benchmark.recording`; this module picks the
episodes and the per-object variability shown, and writes the file without risking a hang:
the Rerun file sink waits for ever when the disk is full (also at interpreter exit), so the
write runs in a child process watched by :func:`vsg_sim.engine.guarded.write_in_child`, after
a check that the file system has room for it (:func:`estimated_recording_bytes`). Either way
a full disk is an :class:`~vsg_sim.data.fileio.OutputError` naming ``benchmark.rrd``.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from typing import Any

import numpy as np

from vsg_sim.benchmark.config import BenchmarkConfig, EpisodeResult, PairJob
from vsg_sim.data.labels import pair_labels
from vsg_sim.data.scene import Dataset
from vsg_sim.engine.guarded import check_free_space, write_in_child


def write_benchmark_recording(
    results: Sequence[EpisodeResult],
    dataset: Dataset,
    config: BenchmarkConfig,
    jobs: Sequence[PairJob],
    class_rates: np.ndarray,
    predictor: Any,
    summary_markdown: str,
) -> None:
    """Boxes coloured by DeltaVSG's combined change probability (by the class prior when the
    run uses no model), true changes, trajectories and curves of the first pairs."""
    from planners import combine_change_probabilities
    from vsg_sim.benchmark.recording import EpisodeRecord, write_recording
    from vsg_sim.data.taxonomy import default_taxonomy

    structural_class = np.array([c.structural for c in default_taxonomy().classes], dtype=bool)

    by_key: dict[tuple[int, int], dict[str, EpisodeResult]] = defaultdict(dict)
    for r in results:
        by_key[(r.pair, r.n)][r.planner] = r
    records = []
    for job in list(jobs)[: config.record_pairs]:
        n = max(job.n_values)
        eps = by_key.get((job.index, n), {})
        if not eps:
            continue
        scene = dataset.scene(job.scene_id)
        prior = scene.scan(job.prior_id).objects
        probs = (
            predictor.predict(scene.scan(job.prior_id)).probabilities
            if predictor is not None
            else class_rates[prior.class_ids]
        )
        p = combine_change_probabilities(probs, prior.has_state())
        lab = pair_labels(scene, job.prior_id, job.realised_id)
        records.append(
            EpisodeRecord(
                episode=job.index,
                scene_id=job.scene_id,
                prior_id=job.prior_id,
                realised_id=job.realised_id,
                centroids=prior.centroids,
                extents=prior.extents,
                rotations=prior.rotations,
                labels=prior.labels,
                structural=structural_class[prior.class_ids],
                variability=p,
                changed=lab.y & lab.mask,
                trajectories={
                    k: np.asarray(e.trajectory, dtype=np.float64).reshape(-1, 3)
                    for k, e in eps.items()
                },
                distances={k: np.asarray(e.distance_to_change) for k, e in eps.items()},
            )
        )
    path = config.out / "benchmark.rrd"
    # no timings in the recording: the same seed gives the same file
    text = "\n".join(
        line for line in summary_markdown.splitlines() if not line.startswith("Wall time")
    ).rstrip()
    check_free_space(path, estimated_recording_bytes(records, text))
    write_in_child(
        write_recording,
        (path, records, list(config.planners), text, f"vsg_sim-benchmark-seed{config.seed}"),
        path,
        timeout_s=RECORDING_TIMEOUT_S,
    )


#: Seconds the recording may take to write (the default run's takes a few).
RECORDING_TIMEOUT_S = 600.0


def estimated_recording_bytes(records: Sequence[Any], summary_markdown: str) -> int:
    """A generous size estimate of the recording: twice the arrays and labels, plus 64 kB
    (the default run's recording is about the size of its arrays)."""
    total = len(summary_markdown.encode()) + (1 << 15)
    for r in records:
        total += sum(
            np.asarray(a).nbytes for a in (r.centroids, r.extents, r.rotations, r.variability)
        )
        total += sum(len(label) + 16 for label in r.labels)
        total += sum(np.asarray(t).nbytes for t in r.trajectories.values())
        total += sum(np.asarray(d).nbytes for d in r.distances.values())
    return 2 * total
