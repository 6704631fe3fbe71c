"""Executors: map pair jobs to episode results, yielding each job's outcome as it finishes.

An executor is anything with ``map_jobs(jobs) -> Iterator[PairOutcome]`` (:class:`Executor`);
outcomes come in completion order, and the runner sorts them. Each worker builds one
:class:`~vsg_sim.benchmark.episodes.WorkerContext` (env, model, ground truth) from a
:class:`WorkerSpec` and calls the pure :func:`~vsg_sim.benchmark.episodes.run_pair` on it; the
outcome carries the worker's host, pid and peak RSS (measured in the worker).

* :class:`LocalExecutor` (the default) runs in this process with one worker, else in a pool of
  spawned processes (spawn: MuJoCo and torch do not survive a fork reliably) that die with
  this process (:func:`~vsg_sim.runtime.workers.init_worker_process`) and are terminated, not
  waited for, when the run stops early (a signal, an error).
* :class:`~vsg_sim.benchmark.ray_executor.RayExecutor`: one Ray task per pair, on a local Ray
  instance or a cluster.

:func:`make_executor` builds either from an :class:`~vsg_sim.runtime.ExecutorConfig`.

Closing the iterator (``contextlib.closing``, or leaving a ``for`` loop by an exception that
the caller turns into ``close()``) stops every worker.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import get_context
from typing import Any, Protocol

import numpy as np

from vsg_sim.benchmark.config import BenchmarkConfig, BenchmarkError, EpisodeResult, PairJob
from vsg_sim.benchmark.episodes import WorkerContext, run_pair
from vsg_sim.runtime import (
    ExecutorConfig,
    WorkerInfo,
    init_worker_process,
    terminate_process_pool,
    worker_info,
)


@dataclass(frozen=True)
class WorkerSpec:
    """What a worker needs to build its context (picklable: sent to every process)."""

    config: BenchmarkConfig
    root: str
    class_rates: np.ndarray
    activity_weights: np.ndarray | None = None


@dataclass
class PairOutcome:
    """One finished job: its episodes and where it ran.

    Attributes:
        job: the pair.
        episodes: every (n, planner) episode of the pair, in :func:`run_pair` order.
        worker: host, pid and peak RSS of the worker process after the job.
        wall_s: seconds the job took in the worker.
    """

    job: PairJob
    episodes: list[EpisodeResult]
    worker: WorkerInfo
    wall_s: float


class Executor(Protocol):
    """Maps jobs to outcomes, yielding each as its job finishes."""

    def map_jobs(self, jobs: Sequence[PairJob]) -> Iterator[PairOutcome]:
        """Run every job once; yield in completion order."""
        ...


_CONTEXT: WorkerContext | None = None


def _init_worker(spec: WorkerSpec, parent_pid: int | None = None) -> None:
    global _CONTEXT
    import torch

    if parent_pid is not None:
        init_worker_process(parent_pid)
    torch.set_num_threads(1)
    _CONTEXT = WorkerContext(spec.config, spec.root, spec.class_rates, spec.activity_weights)


def run_job(context: WorkerContext, job: PairJob) -> PairOutcome:
    """:func:`run_pair` with the worker's measurements."""
    t0 = time.perf_counter()
    episodes = run_pair(context, job)
    return PairOutcome(job, episodes, worker_info(), time.perf_counter() - t0)


def _run_job(job: PairJob) -> PairOutcome:
    if _CONTEXT is None:
        raise RuntimeError("benchmark worker not initialised")
    return run_job(_CONTEXT, job)


class LocalExecutor:
    """This process (``workers == 1``) or a pool of ``workers`` spawned processes."""

    name = "local"

    def __init__(self, spec: WorkerSpec, workers: int = 1) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.spec = spec
        self.workers = workers

    def describe(self) -> dict[str, Any]:
        return {"kind": self.name, "workers": self.workers}

    def map_jobs(self, jobs: Sequence[PairJob]) -> Iterator[PairOutcome]:
        if not jobs:
            return
        if self.workers == 1:
            _init_worker(self.spec)
            for job in jobs:
                yield _run_job(job)
            return
        pool = ProcessPoolExecutor(
            min(self.workers, len(jobs)),
            mp_context=get_context("spawn"),
            initializer=_init_worker,
            initargs=(self.spec, os.getpid()),
        )
        finished = False
        try:
            futures: dict[Future[PairOutcome], PairJob] = {
                pool.submit(_run_job, job): job for job in jobs
            }
            pending = set(futures)
            while pending:
                # wake up now and then: a signal handler runs between waits at the latest
                done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
                for fut in done:
                    try:
                        yield fut.result()
                    except BrokenProcessPool:
                        raise BenchmarkError(
                            f"a benchmark worker process died or failed to start (its error, "
                            f"if any, is printed above) while running pair {futures[fut].index} "
                            f"({futures[fut].realised_id}); killed from outside or out of "
                            "memory? Finished pairs are kept: --resume continues"
                        ) from None
            finished = True
        finally:
            if finished:
                pool.shutdown(wait=True)
            else:  # stopped early: do not wait for running jobs
                terminate_process_pool(pool)


def make_executor(config: ExecutorConfig, spec: WorkerSpec) -> LocalExecutor | Any:
    """The executor of ``config`` for jobs that need ``spec``."""
    if config.kind == "ray":
        from vsg_sim.benchmark.ray_executor import RayExecutor

        return RayExecutor(spec, workers=config.workers, address=config.address)
    return LocalExecutor(spec, config.workers or 1)
