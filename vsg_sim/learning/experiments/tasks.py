"""The experiments as a map over tasks: one task per distinct (configuration, seed).

Rows of different tables that train the same configuration (the default DeltaVSG is a row of
all four) share one task per seed. :func:`run_task` is pure in its inputs (a
:class:`RunContext` and a :class:`RunTask`), so where it runs does not change a number:
:class:`LocalRunExecutor` runs the tasks in this process, one after another;
:class:`RayRunExecutor` runs them as Ray tasks (the context travels once through the object
store; each task sets the torch thread count, and training seeds itself), on a local Ray
instance or a cluster, with Ray's retries (:mod:`vsg_sim.runtime.ray_tasks`). Each result
carries the peak RSS of the process that trained it.
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from vsg_sim.data.scene import Dataset
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.learning.dataset import TruthMapping
from vsg_sim.learning.experiments.runs import RunOutcome, oracle_outcome, run_one
from vsg_sim.learning.training import TrainConfig
from vsg_sim.runtime import ExecutorConfig, WorkerInfo, worker_info


@dataclass(frozen=True)
class RunContext:
    """What every task reads: the data set, its taxonomy, the ground truth, the budget."""

    dataset: Dataset
    taxonomy: Taxonomy
    truth: TruthMapping | None
    max_train_pairs: int | None
    threads: int = 1


@dataclass(frozen=True)
class RunTask:
    """One training run.

    Attributes:
        key: :func:`~vsg_sim.learning.experiments.plan.config_key` of the configuration.
        label: the table rows it serves (for logs).
        config: the configuration with its seed.
        keep_predictions: keep the test predictions (for the figures).
        with_oracle: also score the Bayes oracle on this run's splits (once per seed).
    """

    key: str
    label: str
    config: TrainConfig
    keep_predictions: bool
    with_oracle: bool


@dataclass
class TaskResult:
    """A finished task: the run's outcome, the oracle's (if asked), the worker, the seconds
    the whole task took (training, scoring, the oracle)."""

    outcome: RunOutcome
    oracle: RunOutcome | None
    worker: WorkerInfo
    wall_s: float


def run_task(context: RunContext, task: RunTask) -> TaskResult:
    """Train and score one configuration (and the oracle on its splits, if asked)."""
    import torch

    t0 = time.perf_counter()
    torch.set_num_threads(context.threads)
    outcome, res = run_one(
        context.dataset,
        context.taxonomy,
        task.config,
        context.truth,
        context.max_train_pairs,
        task.keep_predictions,
    )
    oracle = (
        oracle_outcome(res, context.truth)
        if task.with_oracle and context.truth is not None
        else None
    )
    return TaskResult(outcome, oracle, worker_info(), time.perf_counter() - t0)


class RunExecutor(Protocol):
    """Maps tasks to results, yielding ``(task, result)`` as each finishes."""

    def map_runs(
        self, context: RunContext, tasks: Sequence[RunTask]
    ) -> Iterator[tuple[RunTask, TaskResult]]: ...

    def describe(self) -> dict[str, Any]: ...


class LocalRunExecutor:
    """Every task in this process, in order."""

    def describe(self) -> dict[str, Any]:
        return {"kind": "local", "workers": 1}

    def map_runs(
        self, context: RunContext, tasks: Sequence[RunTask]
    ) -> Iterator[tuple[RunTask, TaskResult]]:
        for task in tasks:
            yield task, run_task(context, task)


class RayRunExecutor:
    """One Ray task per run, at most ``workers`` at a time (``None``: every CPU).

    Args:
        workers: CPUs of the local Ray instance / runs in flight.
        address: an existing cluster (``None``: a local instance for the run).
    """

    def __init__(self, workers: int | None = None, address: str | None = None) -> None:
        from vsg_sim.runtime.ray_tasks import require_ray

        require_ray()
        self.workers = workers
        self.address = address
        self.session: Any = None

    def describe(self) -> dict[str, Any]:
        d: dict[str, Any] = {"kind": "ray", "workers": self.workers, "address": self.address}
        if self.session is not None:
            d["ray"] = self.session.to_json()
        return d

    def map_runs(
        self, context: RunContext, tasks: Sequence[RunTask]
    ) -> Iterator[tuple[RunTask, TaskResult]]:
        from vsg_sim.runtime.ray_tasks import map_tasks, ray_session, remote, require_ray

        if not tasks:
            return
        ray = require_ray()
        with ray_session(self.address, self.workers) as session:
            self.session = session
            context_ref = ray.put(context)
            task_fn = remote(run_task)
            yield from map_tasks(
                lambda t: task_fn.remote(context_ref, t),
                tasks,
                self.workers or max(session.cpus, 1),
            )


def make_run_executor(config: ExecutorConfig | None) -> LocalRunExecutor | RayRunExecutor:
    """The experiments' executor of ``config`` (default: local, in this process)."""
    if config is None or config.kind == "local":
        if config is not None and (config.workers or 1) > 1:
            raise ValueError(
                "the local executor trains one run at a time; for runs in parallel use "
                "--executor ray (a local Ray instance with --workers CPUs)"
            )
        return LocalRunExecutor()
    return RayRunExecutor(config.workers, config.address)
