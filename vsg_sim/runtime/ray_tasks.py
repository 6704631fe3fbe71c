"""Ray as an executor: a session, remote functions with retries, results as they finish.

Ray is an optional extra (``pip install 'vsg-sim[ray]'``); it is imported only here and only
when used. :func:`ray_session` connects to a cluster (``address``: ``"auto"``, ``"ray://host:
10001"``, ``"host:6379"``) or starts a local instance with ``num_cpus`` CPUs, and measures how
long that took (``ray.init`` sets its own SIGTERM handler; the caller's is put back, so a
run's :class:`~vsg_sim.runtime.SignalGuard` keeps working). :func:`remote` wraps a plain function as a Ray task with the project's retry
policy: ``max_retries`` re-runs a task whose worker died (a crash, the OOM killer, a lost node)
and ``retry_exceptions`` re-runs one that raised a transient error (``OSError``: a flaky
shared file system). :func:`map_tasks` submits tasks with a bound on the number in flight and
yields each result as it finishes (so a progress bar moves with the cluster), waking at least
every ``poll_s`` so that a signal stops it promptly; on exit it cancels what is still running.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from typing import Any, TypeVar

from vsg_sim.runtime.config import MAX_RETRIES
from vsg_sim.runtime.reaper import reap_descendants_on_death
from vsg_sim.runtime.workers import ExecutorError, WorkerDied, describe_task

T = TypeVar("T")

__all__ = ["MAX_RETRIES", "RaySession", "map_tasks", "ray_session", "remote", "require_ray"]
#: Exceptions after which a task is re-run (Ray's ``retry_exceptions``): transient I/O errors.
RETRY_EXCEPTIONS: tuple[type[BaseException], ...] = (OSError,)
RAY_INSTALL_HINT = "pip install 'vsg-sim[ray]' (or pip install 'ray[default]')"


def require_ray() -> Any:
    """The ``ray`` module, or :class:`ExecutorError` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ExecutorError(
            f"the ray executor needs Ray, which is not installed: {RAY_INSTALL_HINT}"
        ) from None
    return ray


@dataclass
class RaySession:
    """An open Ray connection.

    Attributes:
        address: the cluster address (``None``: a local instance this process started).
        started_here: this process started Ray (and shuts it down at the end).
        startup_s: seconds ``ray.init`` took (0 when Ray was already initialised).
        cpus: CPUs of the cluster.
    """

    address: str | None
    started_here: bool
    startup_s: float
    cpus: int

    def to_json(self) -> dict[str, Any]:
        return {
            "address": self.address,
            "started_here": self.started_here,
            "startup_s": round(self.startup_s, 2),
            "cpus": self.cpus,
        }


@contextmanager
def ray_session(address: str | None = None, num_cpus: int | None = None) -> Iterator[RaySession]:
    """Connect to ``address`` or start a local Ray instance (``num_cpus``, default all cores).

    An already initialised Ray (a test fixture, a notebook) is used as it is and left running.
    A local instance started here is watched by :mod:`~vsg_sim.runtime.reaper`, so that none
    of its processes outlives a ``kill -9`` of this one.
    """
    ray = require_ray()
    if ray.is_initialized():
        yield RaySession(address, False, 0.0, int(ray.cluster_resources().get("CPU", 0)))
        return
    if num_cpus is not None and num_cpus < 1:
        raise ExecutorError(f"ray workers must be >= 1, got {num_cpus}")
    with ExitStack() as stack:
        if not address:
            stack.enter_context(reap_descendants_on_death())
        t0 = time.perf_counter()
        _init(ray, address, num_cpus)
        try:
            cpus = int(ray.cluster_resources().get("CPU", 0))
            yield RaySession(address, True, time.perf_counter() - t0, cpus)
        finally:
            ray.shutdown()


def _init(ray: Any, address: str | None, num_cpus: int | None) -> None:
    # ray.init replaces the SIGTERM handler with sys.exit; keep the caller's (a SignalGuard)
    main_thread = threading.current_thread() is threading.main_thread()
    sigterm = signal.getsignal(signal.SIGTERM) if main_thread else None
    try:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        where = f"the Ray cluster at {address}" if address else "a local Ray instance"
        raise ExecutorError(f"cannot start {where}: {exc}") from None
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, sigterm)


def remote(fn: Callable[..., Any], **options: Any) -> Any:
    """``fn`` as a Ray remote function (1 CPU per task) with the project's retry policy."""
    ray = require_ray()
    opts: dict[str, Any] = {
        "num_cpus": 1,
        "max_retries": MAX_RETRIES,
        "retry_exceptions": list(RETRY_EXCEPTIONS),
    }
    opts.update(options)
    return ray.remote(**opts)(fn)


def map_tasks(
    submit: Callable[[T], Any],
    items: Sequence[T],
    max_in_flight: int,
    poll_s: float = 0.5,
    retries: int = MAX_RETRIES,
) -> Iterator[tuple[T, Any]]:
    """``(item, result)`` in completion order; ``submit(item)`` returns an ObjectRef.

    At most ``max_in_flight`` tasks run at once (the rest wait here, not in Ray's queue, so a
    stop cancels little). A task that failed after its retries raises the task's own
    exception here (its traceback printed remotely is in the Ray logs); one whose worker
    process (or node) died on every try raises :class:`~vsg_sim.runtime.WorkerDied`
    (``retries``: the remote function's ``max_retries``, for the message).
    """
    ray = require_ray()
    if max_in_flight < 1:
        raise ExecutorError(f"max_in_flight must be >= 1, got {max_in_flight}")
    queue = list(items)[::-1]
    pending: dict[Any, T] = {}
    try:
        while queue or pending:
            while queue and len(pending) < max_in_flight:
                item = queue.pop()
                pending[submit(item)] = item
            done, _ = ray.wait(list(pending), num_returns=1, timeout=poll_s)
            for ref in done:
                item = pending.pop(ref)
                yield item, _get(ray, ref, item, retries)
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)


def _get(ray: Any, ref: Any, item: Any, retries: int) -> Any:
    died = (
        ray.exceptions.WorkerCrashedError,
        ray.exceptions.NodeDiedError,
        ray.exceptions.OutOfMemoryError,
        ray.exceptions.LocalRayletDiedError,
    )
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as exc:
        cause = getattr(exc, "cause", None)
        if isinstance(cause, BaseException):
            raise cause from None
        raise
    except died as exc:
        raise WorkerDied(
            f"a Ray worker process died {retries + 1} times while running "
            f"{describe_task(item)} (re-run {retries} times; {type(exc).__name__}: killed from "
            "outside, out of memory or a lost node?)",
            [item],
        ) from None


def cpu_count() -> int:
    """CPUs of this machine (the default size of a local Ray instance)."""
    return os.cpu_count() or 1
