"""The runtime: what long jobs share, whatever they compute.

Signals turned into a clean stop (:mod:`~vsg_sim.runtime.signals`), worker processes that die
with their parent and report their peak memory (:mod:`~vsg_sim.runtime.workers`), a call in a
child process guarded against a full disk and hangs (:mod:`~vsg_sim.runtime.guarded`) and Ray
as an optional executor (:mod:`~vsg_sim.runtime.ray_tasks`: a session, remote functions with
retries, results in completion order). It imports nothing of the project but
:mod:`vsg_sim.data.fileio` (its error type), so ``vsg_sim.learning`` and ``vsg_sim.benchmark``
both build on it.
"""

from __future__ import annotations

from vsg_sim.runtime.config import EXECUTORS, ExecutorConfig
from vsg_sim.runtime.signals import RunInterrupted, SignalGuard
from vsg_sim.runtime.workers import (
    ExecutorError,
    WorkerInfo,
    die_with_parent,
    init_worker_process,
    peak_rss_mb,
    summarise_workers,
    terminate_process_pool,
    worker_info,
)

__all__ = [
    "EXECUTORS",
    "ExecutorConfig",
    "ExecutorError",
    "RunInterrupted",
    "SignalGuard",
    "WorkerInfo",
    "die_with_parent",
    "init_worker_process",
    "peak_rss_mb",
    "summarise_workers",
    "terminate_process_pool",
    "worker_info",
]
