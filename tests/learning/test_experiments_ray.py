"""The experiments on Ray: one task per (configuration, seed), the same tables as in-process.

A real local Ray instance (the session's ``ray_instance`` fixture); skipped without Ray.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from vsg_sim.data.reader import load_dataset
from vsg_sim.data.taxonomy import default_taxonomy
from vsg_sim.learning.evaluation import load_truth
from vsg_sim.learning.experiments import Plan, run_experiments
from vsg_sim.runtime import LocalExecutor, RayExecutor


def _tables_without_times(results: dict) -> dict:
    def strip(obj):  # type: ignore[no-untyped-def]
        if isinstance(obj, dict):
            return {k: strip(v) for k, v in obj.items() if k != "seconds"}
        if isinstance(obj, list):
            return [strip(v) for v in obj]
        return obj

    return strip(results["tables"])


def test_ray_gives_the_local_tables(ray_instance, synthetic_root: Path, tmp_path: Path) -> None:
    taxonomy = default_taxonomy()
    dataset = load_dataset(synthetic_root, taxonomy)
    truth = load_truth(synthetic_root)
    plan = Plan(seeds=(0,), models=("mlp", "class_prior"), tables=("table1",), epochs=1, patience=1)
    local = run_experiments(dataset, taxonomy, plan, tmp_path / "local", truth, progress=False)
    on_ray = run_experiments(
        dataset,
        taxonomy,
        plan,
        tmp_path / "ray",
        truth,
        progress=False,
        executor=RayExecutor(workers=2),
    )
    assert _tables_without_times(on_ray) == _tables_without_times(local)
    assert [r["label"] for r in on_ray["tables"]["table1"]["rows"]] == [
        "mlp",
        "class_prior",
        "bayes_oracle",
    ]
    assert on_ray["executor"]["kind"] == "ray" and local["executor"]["kind"] == "local"
    workers = on_ray["workers"]
    assert sum(w["tasks"] for w in workers) == on_ray["runs"] == 2
    assert all(w["pid"] != os.getpid() and w["peak_rss_mb"] > 50 for w in workers)


@pytest.mark.slow
def test_two_local_processes_give_the_tables_of_one(synthetic_root: Path, tmp_path: Path) -> None:
    """The runtime's local pool (spawned processes) trains the runs of the paper's tables too,
    with the numbers of one process (slow: two fresh processes import torch and load the data;
    the pool itself is tested by the benchmark's tests, the executor-independence of the
    tables by the Ray test above)."""
    taxonomy = default_taxonomy()
    dataset = load_dataset(synthetic_root, taxonomy)
    plan = Plan(seeds=(0,), models=("mlp", "class_prior"), tables=("table1",), epochs=1, patience=1)
    one = run_experiments(dataset, taxonomy, plan, tmp_path / "one", None, progress=False)
    two = run_experiments(
        dataset, taxonomy, plan, tmp_path / "two", None, progress=False, executor=LocalExecutor(2)
    )
    assert _tables_without_times(two) == _tables_without_times(one)
    assert {w["pid"] for w in two["workers"]} != {os.getpid()}
