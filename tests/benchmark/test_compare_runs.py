"""``benchmarks/compare_runs.py``: the paired comparison of two runs over the same trials."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "compare_runs.py"


def _script() -> ModuleType:
    spec = importlib.util.spec_from_file_location("compare_runs", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _write_run(folder: Path, distances: dict[str, list[float]]) -> Path:
    folder.mkdir()
    episodes = [
        {"planner": planner, "pair": t, "n": 1, "distance": d, "success": True}
        for planner, ds in distances.items()
        for t, d in enumerate(ds)
    ]
    (folder / "results.json").write_text(json.dumps({"episodes": episodes}))
    return folder


def test_a_planner_that_drives_less_in_run_a_gets_a_positive_difference(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    cov = list(rng.uniform(4.0, 6.0, 40))
    ora = [c - 3.0 for c in cov]
    a = _write_run(tmp_path / "a", {"coverage": cov, "oracle": ora, "vsg": [c - 2.0 for c in cov]})
    b = _write_run(tmp_path / "b", {"coverage": cov, "oracle": ora, "vsg": [c - 1.0 for c in cov]})
    mod = _script()
    share, metres = mod.compare(
        mod.load_distances(a), mod.load_distances(b), "vsg", np.random.default_rng(0)
    )
    assert share.value == pytest.approx(1.0 / 3.0)  # 1 m of the 3 m possible, every trial
    assert metres.value == pytest.approx(1.0) and metres.low > 0.0


def test_runs_of_different_trials_are_refused(tmp_path: Path) -> None:
    a = _write_run(
        tmp_path / "a", {"coverage": [5.0, 6.0], "oracle": [1.0, 1.0], "vsg": [2.0, 3.0]}
    )
    b = _write_run(
        tmp_path / "b", {"coverage": [5.0, 7.0], "oracle": [1.0, 1.0], "vsg": [2.0, 3.0]}
    )
    mod = _script()
    with pytest.raises(SystemExit, match="not the same trials"):
        mod.compare(mod.load_distances(a), mod.load_distances(b), "vsg", np.random.default_rng(0))
