"""The planner benchmark: planners x reference -> rescan pairs x n in the simulated robot.

The run: options and plain-data results (:mod:`~vsg_sim.benchmark.config`), which pairs
support which n (:mod:`~vsg_sim.benchmark.jobs`), the episode loop
(:mod:`~vsg_sim.benchmark.episodes`), executors (:mod:`~vsg_sim.benchmark.executor`) and
:func:`run_benchmark` (:mod:`~vsg_sim.benchmark.runner`). The figures with bootstrap intervals
(:mod:`~vsg_sim.benchmark.metrics`, :mod:`~vsg_sim.benchmark.summary`), the report
(:mod:`~vsg_sim.benchmark.report`: Markdown, CSV, the plot), the Rerun recording
(:mod:`~vsg_sim.benchmark.report`, :mod:`~vsg_sim.recording.writer`) and its headless
review (:mod:`~vsg_sim.recording.review`).

>>> from vsg_sim.benchmark import BenchmarkConfig, run_benchmark
>>> doc = run_benchmark(BenchmarkConfig(max_pairs=8, n_values=(1, 2, 3), out="runs/quick"))
"""

from __future__ import annotations

from vsg_sim.benchmark.config import (
    DEFAULT_PLANNERS,
    QUICK_N,
    QUICK_PAIRS,
    BenchmarkConfig,
    BenchmarkError,
    EpisodeResult,
    PairJob,
)
from vsg_sim.benchmark.episodes import WorkerContext, run_pair
from vsg_sim.benchmark.executor import Executor, LocalExecutor, WorkerSpec
from vsg_sim.benchmark.report import format_benchmark_summary
from vsg_sim.benchmark.runner import run_benchmark
from vsg_sim.benchmark.summary import summarise

__all__ = [
    "DEFAULT_PLANNERS",
    "QUICK_N",
    "QUICK_PAIRS",
    "BenchmarkConfig",
    "BenchmarkError",
    "EpisodeResult",
    "Executor",
    "LocalExecutor",
    "PairJob",
    "WorkerContext",
    "WorkerSpec",
    "format_benchmark_summary",
    "run_benchmark",
    "run_pair",
    "summarise",
]
