"""Worker processes: they die with their parent, ignore Ctrl-C and report their peak memory.

A pool worker calls :func:`init_worker_process` first: on Linux ``prctl(PR_SET_PDEATHSIG,
SIGKILL)`` (through ctypes) makes the kernel kill it when its parent dies, even by ``kill
-9``; a daemon thread polling ``os.getppid()`` is the backstop (and the mechanism elsewhere).
SIGINT is ignored in workers: Ctrl-C reaches the whole process group, and the parent decides
(it terminates the pool, :func:`terminate_process_pool`). :func:`worker_info` is measured in the
worker and travels back with its results, so a run can report the peak RSS of every worker.
"""

from __future__ import annotations

import ctypes
import os
import resource
import signal
import socket
import sys
import threading
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from typing import Any

_PR_SET_PDEATHSIG = 1  # linux/prctl.h


class ExecutorError(ValueError):
    """A run cannot be executed as asked (unknown executor, Ray missing or unreachable ...)."""


class WorkerDied(ExecutorError):
    """A worker process died (killed from outside, out of memory) more often than retried.

    Attributes:
        tasks: the tasks whose retries ran out.
    """

    def __init__(self, message: str, tasks: Sequence[Any] = ()) -> None:
        super().__init__(message)
        self.tasks = list(tasks)


def describe_task(task: Any, limit: int = 160) -> str:
    """A task's ``repr`` for a one-line message, cut at ``limit`` characters."""
    text = repr(task)
    return text if len(text) <= limit else text[: limit - 3] + "..."


@dataclass(frozen=True)
class WorkerInfo:
    """Where a task ran and the peak resident memory of that process so far.

    Attributes:
        host: host name of the worker's machine.
        pid: process id of the worker.
        peak_rss_mb: peak RSS of the worker process (``getrusage``), MB.
    """

    host: str
    pid: int
    peak_rss_mb: float

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @staticmethod
    def from_json(d: dict[str, Any]) -> WorkerInfo:
        return WorkerInfo(str(d["host"]), int(d["pid"]), float(d["peak_rss_mb"]))


def peak_rss_mb(with_children: bool = False) -> float:
    """Peak resident memory of this process, MB: the one measure every report uses.

    Linux: the RSS high-water mark ``VmHWM`` (since the process started, or since the last
    :func:`reset_peak_rss`); elsewhere ``getrusage``'s ``ru_maxrss``. ``with_children`` adds
    the largest finished child process's peak (``RUSAGE_CHILDREN``): what a run with a process
    pool needed at most, the parent and its largest worker together.
    """
    own = _vm_hwm_mb()
    if own is None:
        own = _maxrss_mb(resource.RUSAGE_SELF)
    return own + (_maxrss_mb(resource.RUSAGE_CHILDREN) if with_children else 0.0)


def reset_peak_rss() -> bool:
    """Reset this process's RSS high-water mark (Linux ``/proc/self/clear_refs``), so that
    :func:`peak_rss_mb` measures one phase (a training run) of a long process; False where
    that is not possible (the peak then covers the process's life)."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _vm_hwm_mb() -> float | None:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None


def _maxrss_mb(who: int) -> float:
    kb = resource.getrusage(who).ru_maxrss
    return kb / 1024.0 / (1024.0 if sys.platform == "darwin" else 1.0)  # macOS reports bytes


def worker_info() -> WorkerInfo:
    """This process's host, pid and peak RSS (call it in the worker, at the end of a task)."""
    return WorkerInfo(socket.gethostname(), os.getpid(), round(peak_rss_mb(), 1))


def summarise_workers(infos: Iterable[WorkerInfo]) -> list[dict[str, Any]]:
    """One entry per worker process: host, pid, tasks run, its largest reported peak RSS."""
    by_worker: dict[tuple[str, int], dict[str, Any]] = {}
    for info in infos:
        e = by_worker.setdefault(
            (info.host, info.pid),
            {"host": info.host, "pid": info.pid, "tasks": 0, "peak_rss_mb": 0.0},
        )
        e["tasks"] += 1
        e["peak_rss_mb"] = max(e["peak_rss_mb"], info.peak_rss_mb)
    return sorted(by_worker.values(), key=lambda e: (e["host"], e["pid"]))


def set_parent_death_signal(sig: int) -> bool:
    """Ask the kernel to send ``sig`` to this process when its parent dies (Linux
    ``prctl(PR_SET_PDEATHSIG)``, even after a ``kill -9`` of the parent); False elsewhere.

    Safe in a child between ``fork`` and ``exec`` (``subprocess``'s ``preexec_fn``): the
    setting survives the ``exec``."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return int(libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


def die_with_parent(parent_pid: int, poll_s: float = 0.5) -> None:
    """End this process when ``parent_pid`` (its parent) ends, however it ends."""
    set_parent_death_signal(signal.SIGKILL)  # where it fails, the polling thread still works
    if os.getppid() != parent_pid:  # the parent died before the prctl took effect
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(poll_s)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


def init_worker_process(parent_pid: int) -> None:
    """What every pool worker does first: die with the parent, leave Ctrl-C to the parent."""
    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def terminate_process_pool(pool: ProcessPoolExecutor, grace_s: float = 3.0) -> None:
    """Stop a pool now: SIGTERM its workers (SIGKILL after ``grace_s``), drop queued work.

    ``ProcessPoolExecutor.shutdown`` waits for running tasks; Python 3.14 adds
    ``terminate_workers``, earlier versions keep the processes in ``_processes``.
    """
    terminate = getattr(pool, "terminate_workers", None)
    procs = list((getattr(pool, "_processes", None) or {}).values())
    if callable(terminate):
        terminate()
    else:
        for p in procs:
            if p.is_alive():
                p.terminate()
    deadline = time.monotonic() + grace_s
    for p in procs:
        p.join(max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.kill()
            p.join(1.0)
    pool.shutdown(wait=True, cancel_futures=True)  # quick now: no worker is left to wait for
