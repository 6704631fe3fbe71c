"""The ``ppo`` planner in the benchmark, through the one explicit hook."""

from __future__ import annotations

from pathlib import Path

import pytest

from vsg_sim.benchmark import BenchmarkConfig, run_benchmark
from vsg_sim.benchmark.config import EXTERNAL_PLANNERS, BenchmarkError


def test_ppo_runs_in_the_benchmark_with_the_shipped_policy(
    synthetic_root: Path, tmp_path: Path
) -> None:
    assert EXTERNAL_PLANNERS["ppo"] == "vsg_sim.rl.planner"
    doc = run_benchmark(
        BenchmarkConfig(
            data=synthetic_root,
            planners=("coverage", "ppo"),
            n_values=(1,),
            max_pairs=2,
            out=tmp_path,
        ),
        progress=False,
    )
    ppo = [e for e in doc["episodes"] if e["planner"] == "ppo"]
    assert ppo and all(e["steps"] >= 1 for e in ppo)
    with pytest.raises(BenchmarkError, match="ppo"):
        BenchmarkConfig(planners=("ppp",))  # the suggestion names the external planner
