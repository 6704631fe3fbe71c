"""The runtime: how every long job runs, whatever it computes.

* :mod:`~vsg_sim.runtime.executor`: one executor interface (:class:`Work` = spec, per-process
  set-up, pure task function; :class:`LocalExecutor` in this process or a pool of spawned
  processes, :class:`RayExecutor` on a local Ray instance or a cluster);
* :mod:`~vsg_sim.runtime.journal` and :mod:`~vsg_sim.runtime.journalled`: one journal, one
  resume (:func:`run_journalled`), for the benchmark, the paper's tables and the studies;
* :mod:`~vsg_sim.runtime.run_folder`: one run per output folder, outputs committed as a set;
* :mod:`~vsg_sim.runtime.out_lock`: every ``--out`` checked and locked before any work
  (:func:`hold_output`: pid, host, start; stale locks taken over);
* :mod:`~vsg_sim.runtime.signals`: SIGINT / SIGTERM as a clean stop;
* :mod:`~vsg_sim.runtime.workers`: worker processes that die with their parent, the one
  peak-RSS measure; :mod:`~vsg_sim.runtime.guarded`: a call in a child process guarded
  against a full disk and hangs; :mod:`~vsg_sim.runtime.ray_tasks`: Ray sessions, retries.

It knows no task and imports nothing of the project but :mod:`vsg_sim.data.fileio`, so
``vsg_sim.learning`` and ``vsg_sim.benchmark`` both build on it.
"""

from __future__ import annotations

from vsg_sim.runtime.config import EXECUTORS, ExecutorConfig
from vsg_sim.runtime.executor import (
    Executor,
    LocalExecutor,
    Outcome,
    RayExecutor,
    Work,
    WorkerDied,
    make_executor,
)
from vsg_sim.runtime.journal import JournalError, fingerprint
from vsg_sim.runtime.journalled import JournalledRun, TaskCodec, run_journalled
from vsg_sim.runtime.out_lock import OutputBusyError, hold_output
from vsg_sim.runtime.run_folder import RunFolder, verify_outputs
from vsg_sim.runtime.signals import RunInterrupted, SignalGuard
from vsg_sim.runtime.workers import (
    ExecutorError,
    WorkerInfo,
    die_with_parent,
    init_worker_process,
    peak_rss_mb,
    reset_peak_rss,
    set_parent_death_signal,
    summarise_workers,
    terminate_process_pool,
    worker_info,
)

__all__ = [
    "EXECUTORS",
    "Executor",
    "ExecutorConfig",
    "ExecutorError",
    "JournalError",
    "JournalledRun",
    "LocalExecutor",
    "Outcome",
    "OutputBusyError",
    "RayExecutor",
    "RunFolder",
    "RunInterrupted",
    "SignalGuard",
    "TaskCodec",
    "Work",
    "WorkerDied",
    "WorkerInfo",
    "die_with_parent",
    "fingerprint",
    "hold_output",
    "init_worker_process",
    "make_executor",
    "peak_rss_mb",
    "reset_peak_rss",
    "run_journalled",
    "set_parent_death_signal",
    "summarise_workers",
    "terminate_process_pool",
    "verify_outputs",
    "worker_info",
]
