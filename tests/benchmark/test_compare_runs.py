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
        {"planner": planner, "pair": t, "n": 1, "distance": d, "success": True,
         "scene_id": f"scene{t % 5}"}
        for planner, ds in distances.items()
        for t, d in enumerate(ds)
    ]  # fmt: skip
    (folder / "results.json").write_text(json.dumps({"episodes": episodes}))
    return folder


def test_a_planner_that_drives_less_in_run_a_gets_a_positive_difference(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    cov = list(rng.uniform(4.0, 6.0, 40))
    ora = [c - 3.0 for c in cov]
    a = _write_run(tmp_path / "a", {"coverage": cov, "oracle": ora, "vsg": [c - 2.0 for c in cov]})
    b = _write_run(tmp_path / "b", {"coverage": cov, "oracle": ora, "vsg": [c - 1.0 for c in cov]})
    mod = _script()
    da = mod.load_distances(a)
    boot = mod.trial_bootstrap(da, mod.load_scenes(a), np.random.default_rng(0))
    share, metres = mod.compare(da, mod.load_distances(b), "vsg", boot)
    assert share.value == pytest.approx(1.0 / 3.0)  # 1 m of the 3 m possible, every trial
    assert metres.value == pytest.approx(1.0) and metres.low > 0.0
    assert (boot.clusters, metres.scenes, metres.trials) == (5, 5, 40)


def test_main_prints_the_scene_clustered_method(tmp_path: Path, capsys) -> None:
    cov = [5.0, 6.0, 7.0, 8.0]
    a = _write_run(tmp_path / "a", {"coverage": cov, "oracle": [1.0] * 4, "vsg": [3.0] * 4})
    b = _write_run(tmp_path / "b", {"coverage": cov, "oracle": [1.0] * 4, "vsg": [4.0] * 4})
    assert _script().main([str(a), str(b), "--planners", "vsg"]) == 0
    out = capsys.readouterr().out
    assert "scene-clustered" in out and "4 scenes, 4 trials" in out


def test_runs_of_different_trials_are_refused(tmp_path: Path) -> None:
    a = _write_run(
        tmp_path / "a", {"coverage": [5.0, 6.0], "oracle": [1.0, 1.0], "vsg": [2.0, 3.0]}
    )
    b = _write_run(
        tmp_path / "b", {"coverage": [5.0, 7.0], "oracle": [1.0, 1.0], "vsg": [2.0, 3.0]}
    )
    mod = _script()
    da = mod.load_distances(a)
    boot = mod.trial_bootstrap(da, mod.load_scenes(a), np.random.default_rng(0))
    with pytest.raises(SystemExit, match="not the same trials"):
        mod.compare(da, mod.load_distances(b), "vsg", boot)
