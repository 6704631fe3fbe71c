"""The benchmark on Ray: one task per reference -> rescan pair.

Every Ray worker process builds its :class:`~vsg_sim.benchmark.episodes.WorkerContext` once
(the first pair it gets) and keeps it for the pairs that follow; the spec travels once through
the object store. Tasks run :func:`~vsg_sim.benchmark.executor.run_job`, the same code as the
local executor, so the same seed gives the same episodes. Retries, the bound on tasks in
flight and cancellation on a stop are :mod:`vsg_sim.runtime.ray_tasks`'s. Without ``address``
a local Ray instance with ``workers`` CPUs is started for the run (and shut down after it);
with one, every node needs this package installed (``pip install 'vsg-sim[ray]'``) and the
data set at the same path.
"""

from __future__ import annotations

import uuid
from collections.abc import Iterator, Sequence
from typing import Any

from vsg_sim.benchmark.config import PairJob
from vsg_sim.benchmark.episodes import WorkerContext
from vsg_sim.benchmark.executor import PairOutcome, WorkerSpec, run_job
from vsg_sim.runtime.ray_tasks import RaySession, map_tasks, ray_session, remote, require_ray

#: Per Ray worker process: the context of the run it last served (key -> context).
_CONTEXTS: dict[str, WorkerContext] = {}


def _pair_task(spec: WorkerSpec, key: str, job: PairJob) -> PairOutcome:
    context = _CONTEXTS.get(key)
    if context is None:
        import torch

        torch.set_num_threads(1)
        _CONTEXTS.clear()  # one run at a time per worker: free the previous run's env
        context = _CONTEXTS[key] = WorkerContext(
            spec.config, spec.root, spec.class_rates, spec.activity_weights
        )
    return run_job(context, job)


class RayExecutor:
    """One Ray task per pair, at most ``workers`` at a time.

    Args:
        spec: what the workers build their context from.
        workers: CPUs of the local instance / tasks in flight (``None``: every CPU).
        address: an existing cluster (``None``: start a local instance).
    """

    name = "ray"

    def __init__(
        self, spec: WorkerSpec, workers: int | None = None, address: str | None = None
    ) -> None:
        require_ray()
        self.spec = spec
        self.workers = workers
        self.address = address
        self.session: RaySession | None = None

    def describe(self) -> dict[str, Any]:
        d: dict[str, Any] = {"kind": self.name, "workers": self.workers, "address": self.address}
        if self.session is not None:
            d["ray"] = self.session.to_json()
        return d

    def map_jobs(self, jobs: Sequence[PairJob]) -> Iterator[PairOutcome]:
        if not jobs:
            return
        ray = require_ray()
        with ray_session(self.address, self.workers) as session:
            self.session = session
            in_flight = self.workers or max(session.cpus, 1)
            spec_ref = ray.put(self.spec)
            key = uuid.uuid4().hex
            task = remote(_pair_task)
            for _, outcome in map_tasks(
                lambda job: task.remote(spec_ref, key, job), jobs, in_flight
            ):
                yield outcome
