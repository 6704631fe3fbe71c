"""The ``ppo`` planner in the benchmark, through the registry's import path."""

from __future__ import annotations

from pathlib import Path

import pytest

from vsg_sim.benchmark import BenchmarkConfig, run_benchmark
from vsg_sim.benchmark.config import BenchmarkError
from vsg_sim.planners import PLANNERS, Need, planner_class


def test_ppo_runs_in_the_benchmark_with_the_shipped_policy(
    synthetic_root: Path, tmp_path: Path
) -> None:
    assert planner_class("ppo").needs == {Need.MODEL_PROBABILITIES, Need.POLICY}
    assert PLANNERS["ppo"] is planner_class("ppo")  # imported on first use, then the class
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
    assert doc["config"]["policy"] == "shipped default"
    with pytest.raises(BenchmarkError, match="ppo"):
        BenchmarkConfig(planners=("ppp",))  # the suggestion names the lazily registered planner
