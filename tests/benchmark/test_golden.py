"""The episode loop against committed results: every planner, three protocols, exact figures.

The golden files were written by the code before the episode loop, the planner registry and
the runtime were consolidated (issue 19); the refactor had to leave every figure unchanged.
A change that alters an episode on purpose regenerates them::

    VSG_SIM_WRITE_GOLDEN=1 python -m pytest tests/benchmark/test_golden.py

and says why in the CHANGELOG. Timings, paths and the run's own facts are not compared.
The two pairs of every golden run come from one scene, so their scene-clustered intervals are
``null`` (one scene shows no spread between scenes); the intervals themselves are tested in
``tests/benchmark/test_metrics.py``. Issue 20 regenerated the files for the intervals alone:
episodes and point estimates were unchanged. Issue 21 regenerated them for one added key,
``summary.vs_own`` (the other planners that read no ground truth against ``adaptive``): every
other key and every episode unchanged.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pytest

from tests.benchmark.run_helpers import figures
from vsg_sim.benchmark import BenchmarkConfig, run_benchmark
from vsg_sim.benchmark.protocol import PROTOCOLS, Protocol

GOLDEN = Path(__file__).resolve().parents[1] / "resources" / "golden"
#: Every shipped planner, the learned policy and the activity prior included.
PLANNERS = (
    "coverage",
    "vsg",
    "class_prior",
    "expected_distance",
    "adaptive",
    "adaptive_activity",
    "vsg_true_prob",
    "expected_distance_true_prob",
    "oracle",
    "ppo",
)
CASES = {
    "default": PROTOCOLS["default"],
    "paper": PROTOCOLS["paper"],
    "viewpoint": Protocol(sensing="viewpoint"),
    "euclidean": Protocol(metric="euclidean"),
}


def _figures(doc: dict[str, Any]) -> dict[str, Any]:
    summary, episodes = figures(doc)
    return {"summary": json.loads(json.dumps(summary)), "episodes": episodes}


@pytest.mark.parametrize("case", sorted(CASES))
def test_episodes_equal_the_golden_run(case: str, synthetic_root: Path, tmp_path: Path) -> None:
    config = BenchmarkConfig(
        data=synthetic_root,
        planners=PLANNERS,
        n_values=(1, 2),
        max_pairs=2,
        record_pairs=0,
        out=tmp_path,
        protocol=CASES[case],
    )
    got = _figures(run_benchmark(config, progress=False))
    path = GOLDEN / f"benchmark_{case}.json"
    if os.environ.get("VSG_SIM_WRITE_GOLDEN") == "1":
        path.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
    want = json.loads(path.read_text())
    assert got["episodes"] == want["episodes"]
    assert got["summary"] == want["summary"]
