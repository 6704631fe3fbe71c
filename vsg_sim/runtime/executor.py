"""One executor interface for every long job: map tasks to results, in completion order.

A job describes its :class:`Work`: a picklable ``spec``, a ``setup(spec) -> context`` run
once per worker process (load the data set, build the env, load the model) and a pure
``run(context, task) -> result``. ``setup`` and ``run`` are module-level functions (they
travel by reference). Where a task runs does not change its result:

* :class:`LocalExecutor` runs the tasks in this process (``workers == 1``) or in a pool of
  spawned processes (spawn: MuJoCo and torch do not survive a fork reliably) that die with
  this process (:func:`~vsg_sim.runtime.workers.init_worker_process`) and are terminated, not
  waited for, when the run stops early (a signal, an error); when a pool worker dies, a new
  pool re-runs the tasks that were in flight;
* :class:`RayExecutor`: one Ray task per task on a local Ray instance or a cluster; each Ray
  worker process sets up once per run (the spec travels once through the object store), with
  the retries of :mod:`~vsg_sim.runtime.ray_tasks`.

Both re-run a task whose worker process died up to :data:`~vsg_sim.runtime.config.MAX_RETRIES`
times (3), then raise :class:`WorkerDied` naming it; an exception raised by a task or a
set-up is the job's error and is not retried (Ray re-runs an ``OSError``).

Every :class:`Outcome` carries the worker's host, pid and peak RSS, measured in the worker.
Closing the iterator (a ``for`` loop left by an exception, ``contextlib.closing``) stops every
worker. :func:`make_executor` builds either from an :class:`~vsg_sim.runtime.ExecutorConfig`.
"""

from __future__ import annotations

import os
import time
import uuid
import warnings
from collections import deque
from collections.abc import Callable, Generator, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import get_context
from typing import Any, Generic, Protocol, TypeVar

from vsg_sim.runtime.config import MAX_RETRIES, ExecutorConfig
from vsg_sim.runtime.workers import (
    ExecutorError,
    WorkerDied,
    WorkerInfo,
    describe_task,
    init_worker_process,
    terminate_process_pool,
    worker_info,
)

S = TypeVar("S")
C = TypeVar("C")
T = TypeVar("T")
R = TypeVar("R")

__all__ = [
    "Executor",
    "LocalExecutor",
    "Outcome",
    "RayExecutor",
    "Work",
    "WorkerDied",
    "make_executor",
]


@dataclass(frozen=True)
class Work(Generic[S, C, T, R]):
    """What every task of a job needs.

    Attributes:
        spec: picklable; what a worker builds its context from.
        setup: ``setup(spec) -> context``, once per worker process.
        run: ``run(context, task) -> result``, once per task.
    """

    spec: S
    setup: Callable[[S], C]
    run: Callable[[C, T], R]


@dataclass
class Outcome(Generic[T, R]):
    """One finished task: its result, where it ran and how long it took there."""

    task: T
    result: R
    worker: WorkerInfo
    wall_s: float


class Executor(Protocol):
    """Runs every task of ``work`` once, yielding each outcome as its task finishes."""

    def map(self, work: Work[Any, Any, T, R], tasks: Sequence[T]) -> Iterator[Outcome[T, R]]: ...

    def describe(self) -> dict[str, Any]:
        """Kind, workers (and cluster facts) for a run's record."""
        ...


def _timed(run: Callable[[C, T], R], context: C, task: T) -> Outcome[T, R]:
    t0 = time.perf_counter()
    result = run(context, task)
    return Outcome(task, result, worker_info(), time.perf_counter() - t0)


# --- local processes --------------------------------------------------------------------------

#: Per pool worker: (work, context), or the exception its set-up raised (raised by every task:
#: an error of the job, which no retry mends, not a death of the worker).
_LOCAL: tuple[Work[Any, Any, Any, Any], Any] | BaseException | None = None


def _init_pool_worker(work: Work[Any, Any, Any, Any], parent_pid: int) -> None:
    global _LOCAL
    init_worker_process(parent_pid)
    try:
        _LOCAL = (work, work.setup(work.spec))
    except Exception as exc:
        _LOCAL = exc


def _run_in_pool(task: Any) -> Outcome[Any, Any]:
    if _LOCAL is None:
        raise RuntimeError("worker process not initialised")
    if isinstance(_LOCAL, BaseException):
        raise _LOCAL
    work, context = _LOCAL
    return _timed(work.run, context, task)


class LocalExecutor:
    """This process (``workers == 1``) or a pool of ``workers`` spawned processes.

    In a pool, at most ``workers`` tasks are in flight; when a worker process dies (SIGKILL,
    the OOM killer), the pool is replaced and every task that was in flight is re-run, each up
    to ``max_retries`` times, then :class:`WorkerDied` names it. In this process there is no
    worker to lose.
    """

    name = "local"

    def __init__(self, workers: int = 1, max_retries: int = MAX_RETRIES) -> None:
        if workers < 1:
            raise ExecutorError(f"workers must be >= 1, got {workers}")
        if max_retries < 0:
            raise ExecutorError(f"max_retries must be >= 0, got {max_retries}")
        self.workers = workers
        self.max_retries = max_retries

    def describe(self) -> dict[str, Any]:
        return {"kind": self.name, "workers": self.workers}

    def map(self, work: Work[Any, Any, T, R], tasks: Sequence[T]) -> Iterator[Outcome[T, R]]:
        if not tasks:
            return
        if self.workers == 1:
            context = work.setup(work.spec)
            for task in tasks:
                yield _timed(work.run, context, task)
            return
        yield from self._pool(work, tasks)

    def _pool(self, work: Work[Any, Any, T, R], tasks: Sequence[T]) -> Iterator[Outcome[T, R]]:
        queue = deque(range(len(tasks)))  # indices of the tasks still to run
        deaths = [0] * len(tasks)
        while queue:
            lost = yield from self._one_pool(work, tasks, queue)
            for i in lost:
                deaths[i] += 1
            spent = [i for i in lost if deaths[i] > self.max_retries]
            if spent:
                raise WorkerDied(
                    f"a worker process died {deaths[spent[0]]} times while running "
                    f"{describe_task(tasks[spent[0]])} (re-run {self.max_retries} times; killed "
                    "from outside or out of memory?)",
                    [tasks[i] for i in spent],
                )
            for i in lost:
                warnings.warn(
                    f"a worker process died while running {describe_task(tasks[i])}; re-running "
                    f"it (retry {deaths[i]} of {self.max_retries})",
                    RuntimeWarning,
                    stacklevel=2,
                )
            queue.extendleft(reversed(lost))  # the lost tasks first, in their order

    def _one_pool(
        self, work: Work[Any, Any, T, R], tasks: Sequence[T], queue: deque[int]
    ) -> Generator[Outcome[T, R], None, list[int]]:
        """Run ``queue``'s tasks on one pool until it is done or a worker dies; returns the
        indices of the tasks in flight when one died (empty: every task finished)."""
        pool = ProcessPoolExecutor(
            min(self.workers, len(queue)),
            mp_context=get_context("spawn"),
            initializer=_init_pool_worker,
            initargs=(work, os.getpid()),
        )
        running: dict[Future[Outcome[T, R]], int] = {}
        finished = False
        try:
            while queue or running:
                while queue and len(running) < self.workers:
                    try:
                        running[pool.submit(_run_in_pool, tasks[queue[0]])] = queue[0]
                    except BrokenProcessPool:
                        return sorted(running.values())
                    queue.popleft()
                # wake up now and then: a signal handler runs between waits at the latest
                done, _ = wait(running, timeout=0.5, return_when=FIRST_COMPLETED)
                broken = False
                for fut in done:
                    try:
                        outcome = fut.result()
                    except BrokenProcessPool:
                        broken = True
                        continue
                    del running[fut]
                    yield outcome
                if broken:  # every task still in flight is lost with the pool
                    return sorted(running.values())
            finished = True
            return []
        finally:
            if finished:
                pool.shutdown(wait=True)
            else:  # stopped early or broken: do not wait for running tasks
                terminate_process_pool(pool)


# --- Ray ----------------------------------------------------------------------------------------

#: Per Ray worker process: the context of the run it last served (run key -> context).
_RAY_CONTEXTS: dict[str, Any] = {}


def _ray_task(work: Work[Any, Any, Any, Any], key: str, task: Any) -> Outcome[Any, Any]:
    context = _RAY_CONTEXTS.get(key)
    if context is None:
        _RAY_CONTEXTS.clear()  # one run at a time per worker: free the previous run's context
        context = _RAY_CONTEXTS[key] = work.setup(work.spec)
    return _timed(work.run, context, task)


class RayExecutor:
    """One Ray task per task, at most ``workers`` at a time; a task whose worker process died
    is re-run up to ``max_retries`` times (Ray's ``max_retries``), then :class:`WorkerDied`.

    Without ``address`` a local Ray instance with ``workers`` CPUs is started for the run (and
    shut down after it); with one, every node needs this package installed
    (``pip install 'vsg-sim[ray]'``) and the data at the same path.

    Args:
        workers: CPUs of the local instance / tasks in flight (``None``: every CPU).
        address: an existing cluster (``None``: start a local instance).
    """

    name = "ray"

    def __init__(
        self,
        workers: int | None = None,
        address: str | None = None,
        max_retries: int = MAX_RETRIES,
    ) -> None:
        from vsg_sim.runtime.ray_tasks import require_ray

        require_ray()
        if max_retries < 0:
            raise ExecutorError(f"max_retries must be >= 0, got {max_retries}")
        self.workers = workers
        self.address = address
        self.max_retries = max_retries
        self.session: Any = None

    def describe(self) -> dict[str, Any]:
        d: dict[str, Any] = {"kind": self.name, "workers": self.workers, "address": self.address}
        if self.session is not None:
            d["ray"] = self.session.to_json()
        return d

    def map(self, work: Work[Any, Any, T, R], tasks: Sequence[T]) -> Iterator[Outcome[T, R]]:
        from vsg_sim.runtime.ray_tasks import map_tasks, ray_session, remote, require_ray

        if not tasks:
            return
        ray = require_ray()
        with ray_session(self.address, self.workers) as session:
            self.session = session
            work_ref = ray.put(work)
            key = uuid.uuid4().hex
            task_fn = remote(_ray_task, max_retries=self.max_retries)
            in_flight = self.workers or max(session.cpus, 1)
            for _, outcome in map_tasks(
                lambda t: task_fn.remote(work_ref, key, t),
                tasks,
                in_flight,
                retries=self.max_retries,
            ):
                yield outcome


def make_executor(config: ExecutorConfig | None, default_workers: int = 1) -> Executor:
    """The executor of ``config`` (``None``: local with ``default_workers`` processes)."""
    if config is not None and config.kind == "ray":
        return RayExecutor(config.workers, config.address)
    workers = default_workers if config is None or config.workers is None else config.workers
    return LocalExecutor(workers)
