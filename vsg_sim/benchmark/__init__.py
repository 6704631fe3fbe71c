"""The planner benchmark: planners x reference -> rescan pairs x n in the simulated robot.

The run: options and plain-data results (:mod:`~vsg_sim.benchmark.config`), the protocol
(:mod:`~vsg_sim.benchmark.protocol`), which pairs support which n
(:mod:`~vsg_sim.benchmark.jobs`), what the planners may learn from the training split
(:mod:`~vsg_sim.benchmark.priors`), the episodes of a pair through the one episode loop
(:mod:`~vsg_sim.benchmark.episodes`) and :func:`run_benchmark`
(:mod:`~vsg_sim.benchmark.runner`, on the runtime's executors and journal). The figures with
bootstrap intervals (:mod:`~vsg_sim.benchmark.metrics`,
:mod:`~vsg_sim.benchmark.summary`) and every output file, the Rerun recording included
(:mod:`~vsg_sim.benchmark.report`).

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
from vsg_sim.benchmark.episodes import WorkerContext, WorkerSpec, run_pair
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
    "PairJob",
    "WorkerContext",
    "WorkerSpec",
    "format_benchmark_summary",
    "run_benchmark",
    "run_pair",
    "summarise",
]
