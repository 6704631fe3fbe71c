"""Smoke tests of every script in ``benchmarks/``: ``--help``, and a tiny run of each.

The scripts are the exact commands behind the documented figures; their default runs take
minutes to hours, so each test runs the script's own smoke size (``--quick``, ``--max-pairs 1``,
``--n 1``, one epoch, a 12-scene synthetic set) and asserts on what it wrote or printed. The
scripts are loaded from their files and their ``main(argv)`` called in this process (the
imports are then paid once); one test runs a script as the README does, ``python
benchmarks/X.py``, in a fresh process.
"""

from __future__ import annotations

import copy
import importlib.util
import json
import os
import subprocess
import sys
from functools import cache
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPTS = REPO / "benchmarks"
BEFORE = SCRIPTS / "results" / "before_issue19"  # a committed default run (results.json)
ALL = sorted(p.stem for p in SCRIPTS.glob("*.py"))
#: Every script has a tiny run below, except these (and why).
NO_TINY_RUN: dict[str, str] = {}


@cache
def script(name: str) -> ModuleType:
    """``benchmarks/<name>.py`` as a module (not ``__main__``: its ``main`` is not run)."""
    spec = importlib.util.spec_from_file_location(f"benchmarks_{name}", SCRIPTS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses in a script look their module up
    spec.loader.exec_module(module)
    return module


def run_main(name: str, *argv: object) -> int:
    return int(script(name).main([str(a) for a in argv]))


def test_every_script_is_listed() -> None:
    """A new script needs a tiny run here (or a reason in NO_TINY_RUN)."""
    tested = {
        n.removeprefix("test_").split("_tiny")[0]
        for n in globals()
        if n.startswith("test_") and "_tiny" in n
    }
    assert set(ALL) == tested | set(NO_TINY_RUN), sorted(set(ALL) ^ (tested | set(NO_TINY_RUN)))


@pytest.mark.parametrize("name", ALL)
def test_help(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    """Every script imports, has ``main(argv)`` and an argparse ``--help`` that exits 0."""
    module = script(name)
    with pytest.raises(SystemExit) as exc:
        module.main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: ") and "--help" in out
    assert module.__doc__ and module.__doc__.strip().split("\n")[0][:30] in " ".join(out.split())


def test_same_results_tiny_as_documented(tmp_path: Path) -> None:
    """``python benchmarks/same_results.py BEFORE AFTER`` in a fresh process, as the README
    runs it: a run equals itself (exit 0); one changed distance is found (exit 1)."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
    }

    def same(a: Path, b: Path) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "benchmarks/same_results.py", str(a), str(b)],
            cwd=REPO,
            env=env,
            capture_output=True,
            text=True,
            timeout=120,
        )

    res = same(BEFORE, BEFORE / "results.json")
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("identical: ")
    doc = json.loads((BEFORE / "results.json").read_text())
    doc["episodes"][3]["distance"] += 0.5
    doc["summary"]["wall_s"] = -1  # a timing: ignored
    (tmp_path / "results.json").write_text(json.dumps(doc))
    res = same(BEFORE, tmp_path)
    assert res.returncode == 1, res.stderr
    assert "DIFFERENT" in res.stdout and "differs in ['distance']" in res.stdout
    assert "wall_s" not in res.stdout


def test_compare_runs_tiny(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The committed default run against a copy whose vsg drives 1 m more on every trial."""
    doc = json.loads((BEFORE / "results.json").read_text())
    other = copy.deepcopy(doc)
    for e in other["episodes"]:
        if e["planner"] == "vsg":
            e["distance"] += 1.0
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "results.json").write_text(json.dumps(other))
    assert run_main("compare_runs", BEFORE, tmp_path / "b", "--planners", "vsg,coverage") == 0
    rows = {
        ln.split("|")[1].strip(): ln
        for ln in capsys.readouterr().out.splitlines()
        if ln.startswith("| ")
    }
    assert "+1.000 [+1.000, +1.000]" in rows["vsg"]  # metres A saves over B per trial
    assert "+0.000 [+0.000, +0.000]" in rows["coverage"]


def test_bench_bad_inputs_tiny(capsys: pytest.CaptureFixture[str]) -> None:
    """One case (JSON nested 100k deep) through a real ``python -m vsg_sim.data validate``."""
    assert run_main("bench_bad_inputs", "--only", "JSON nested 100k") == 0
    out = capsys.readouterr().out
    assert out.startswith("ok     2 ") and "JSON nested too deeply" in out
    assert "1/1 cases answered as targeted" in out and "issue 25 table: " in out
    assert run_main("bench_bad_inputs", "--only", "no such case") == 2


def test_bench_env_tiny(synthetic_root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        run_main(
            "bench_env",
            "--dataset",
            synthetic_root,
            "--episodes",
            "1",
            "--vector-steps",
            "10",
            "--quick",
        )
        == 0
    )
    out = capsys.readouterr().out
    assert f"data set: {synthetic_root} (test), 1 episodes" in out
    for row in ("reset (build world, grids)", "peak RSS", "1 env ", "sync x2", "async x2"):
        assert row in out, row
    assert "RSS of the two async workers" in out
    for row in (
        "mujoco episodic, fresh pairs",
        "mujoco episodic, cached pairs",
        "mujoco default, fresh pairs",
        "tables, fresh pairs",
        "tables, cached pairs",
        "batched N=256",
        "async x2 (tables)",
    ):
        assert row in out, row
    assert "reset from cached tables" in out


@pytest.mark.slow
def test_bench_set_ppo_tiny(synthetic_root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Old (the baseline revision, from git) and new training loops, one iteration each."""
    assert run_main("bench_set_ppo", "--dataset", synthetic_root, "--quick") == 0
    out = capsys.readouterr().out
    assert "env steps/s of training" in out and "ratio new / old: " in out
    assert "2,000,000 steps x 5 seeds: " in out


def test_bench_env_memory_tiny(
    synthetic_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "mem.json"
    assert run_main("bench_env_memory", "--dataset", synthetic_root, "--quick", "--json", out) == 0
    text = capsys.readouterr().out
    for row in ("RSS at start", "RSS after warm-up", "RSS at the end", "growth after warm-up"):
        assert row in text, row
    doc = json.loads(out.read_text())
    assert doc["resets"] >= 60 and doc["steps"] == 600
    growth = doc["rss_end_mb"] - doc["rss_after_warmup_mb"]
    assert abs(doc["growth_after_warmup_mb"] - growth) < 0.11


def test_bench_optimal_tiny(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["--sizes", "4,10", "--scenarios", "8", "--repeats", "1", "--n", "2"]
    assert run_main("bench_optimal", *argv, "--seed", "1") == 0
    out = capsys.readouterr().out
    assert "interpreter baseline peak RSS" in out and "n = 2, seed 1" in out
    rows = [ln.split() for ln in out.splitlines() if ln.split()[:1] in (["4"], ["10"])]
    assert [(r[0], r[1], r[2]) for r in rows] == [
        ("4", "independent", "-"),
        ("4", "scenarios", "8"),
        ("10", "independent", "-"),
        ("10", "scenarios", "8"),
    ]
    assert all(float(r[-2]) >= 0 and float(r[-1]) > 0 for r in rows)
    assert "target (C = 10: under 10 s and 2048 MB): met" in out


def test_bench_learning_tiny(synthetic_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "learning.json"
    argv = ["--quick", "--data", synthetic_root, "--models", "deltavsg", "class_prior"]
    assert run_main("bench_learning", *argv, "--json", out) == 0
    doc = json.loads(out.read_text())
    assert [(r["model"], r["seed"], r["epochs_run"]) for r in doc["rows"]] == [
        ("deltavsg", 0, 1),
        ("class_prior", 0, 0),  # fitted, not trained
    ]
    for row in doc["rows"]:
        assert all(0.0 <= a <= 1.0 for a in row["auroc_all"].values()), row["auroc_all"]
        assert row["checkpoint_bytes"] > 0 and "auroc_ref" in row
    assert set(doc["oracle_auroc_ref"]) == {"state", "position", "instance"}
    assert doc["latency_ms"]["median"] > 0 and doc["peak_rss_mb"] > 0


def test_bench_ray_tiny(
    ray_instance: Any, synthetic_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The quick benchmark with 1 and 2 workers on the session's Ray instance, one repeat."""
    argv = ["--benchmarks", "quick", "--table", "none", "--repeats", "1", "--max-pairs", "1"]
    assert (
        run_main("bench_ray", *argv, "--n", "1", "--data", synthetic_root, "--out", tmp_path) == 0
    )
    assert "benchmark quick: the same figures in every run: True" in capsys.readouterr().out
    doc = json.loads((tmp_path / "scaling.json").read_text())
    job = doc["jobs"]["benchmark quick"]
    assert sorted(job["medians"]) == ["1", "2"] and job["tasks"] == 1
    assert [r["workers"] for r in doc["runs"]["benchmark quick"]] == [1, 2]
    assert (tmp_path / "scaling.png").read_bytes()[:4] == b"\x89PNG"
    # the results of a run: one pair, n = 1
    results = json.loads((tmp_path / "bench-quick-2" / "results.json").read_text())
    assert results["config"]["n_values"] == [1] and results["summary"]["trials"] == 1
    assert run_main("bench_ray", "--summarise", tmp_path / "scaling.json") == 0
    assert "speed-up 2 vs 1 worker" in capsys.readouterr().out


def test_bench_synth_tiny(capsys: pytest.CaptureFixture[str]) -> None:
    assert run_main("bench_synth", "--num-scenes", "3", "--seed", "1") == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["scenes"] == 3 and doc["scans"] >= 6
    assert doc["generate_s"] >= 0 and doc["load_s"] >= 0 and doc["dataset_mb"] > 0


def test_bench_tsp_tiny(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["--instances", "1", "--ref-time", "0.1", "--sizes", "8,20", "--trials", "4"]
    assert run_main("bench_tsp", *argv, "--objects", "12", "--noise", "0") == 0
    out = capsys.readouterr().out
    assert "   8 exact DP" in out and "  20 benchmark: OR-Tools" in out
    assert "== noise 0 (logit std), 4 trials, N=12" in out
    assert "saving frac expected_distance - vsg" in out


def test_change_density_tiny(synthetic_root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_main("change_density", "--data", synthetic_root) == 0
    out = capsys.readouterr().out
    assert "reference -> rescan pairs of the test split" in out
    share = float(out.split("changed share of inspectable objects: mean ")[1].split(",")[0])
    assert 0.0 < share < 1.0


def test_learning_variants_tiny(synthetic_root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["--variants", "train_scenes_50%", "--epochs", "1", "--data", synthetic_root]
    assert run_main("learning_variants", *argv) == 0
    rows = [ln.split(" | ")[0] for ln in capsys.readouterr().out.splitlines()]
    assert rows[2:] == ["| bayes oracle", "| train_scenes_50%"]
    assert run_main("learning_variants", "--variants", "nope") == 2


def test_oracle_gap_tiny(synthetic_root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The blind oracle replays the 12-scene set's own generator config (exit 1 if not)."""
    assert run_main("oracle_gap", "--data", synthetic_root, "--factors") == 0
    out = capsys.readouterr().out
    for row in ("| bayes oracle |", "| activity-blind oracle |", "| class prior |",
                "| blind oracle without the revert factor |", "| irreducible (oracle - blind) |"):  # fmt: skip
        assert row in out, row


def test_protocol_walk_tiny(synthetic_root: Path, tmp_path: Path) -> None:
    argv = ["--rows", "paper", "--max-pairs", "3", "--n", "1", "--workers", "1"]
    assert run_main("protocol_walk", *argv, "--data", synthetic_root, "--out", tmp_path) == 0
    walk = json.loads((tmp_path / "walk.json").read_text())
    record = walk["rows"]
    assert [r["row"] for r in record] == ["paper"] and record[0]["trials"] >= 1
    assert record[0]["protocol"]["sensing"] == "label"  # the paper's protocol, not the default
    assert walk["selected_on"] == "none"
    text = (tmp_path / "walk.md").read_text()
    assert "| paper | --protocol paper |" in text and "sum D_cov / sum D_vsg" in text
    formulas = {r["formula"]: r for r in walk["faster"]}
    ratio_of_sums, of_sums = (
        formulas["sum D_cov / sum D_vsg"],
        formulas["1 - sum D_vsg / sum D_cov"],
    )
    assert of_sums["value"] == pytest.approx(1 - 1 / ratio_of_sums["value"])  # the same reading
    assert (tmp_path / "paper" / "results.json").is_file()


def _chromium_or_skip() -> None:
    from tests.recording.browser_helpers import chromium_path

    if chromium_path() is None:
        pytest.skip("no Chromium found (`make browser` installs Debian's chromium with apt)")
    if importlib.util.find_spec("playwright") is None:
        pytest.skip("the playwright package is not installed")


@pytest.mark.slow
def test_select_setting_tiny(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The selection reads the committed validation studies, picks the best cell and K, and
    refuses candidates scored on test."""
    import shutil

    results = SCRIPTS / "results"
    grid = tmp_path / "grid"
    for cell in ("reference_both", "all_sender"):
        (grid / cell).mkdir(parents=True)
        shutil.copy(results / "selection" / cell / "expected.json", grid / cell)
    futures = results / "experiments" / "futures.json"
    assert run_main("select_setting", "--futures", futures, "--grid", grid) == 0
    chosen = json.loads((grid / "selection.json").read_text())
    assert chosen["selected_on"] == "validation"
    assert chosen["selected"] == {"futures": 64, "cell": "reference_both"}
    assert "Selected: K = 64" in (grid / "selection.md").read_text()
    on_test = json.loads((grid / "all_sender" / "expected.json").read_text())
    on_test["split"] = "test"
    (grid / "all_sender" / "expected.json").write_text(json.dumps(on_test))
    capsys.readouterr()
    assert run_main("select_setting", "--futures", futures, "--grid", grid) == 2
    assert "must be scored on validation" in capsys.readouterr().err


def test_web_viewer_screenshot_tiny(synthetic_root: Path, tmp_path: Path) -> None:
    """A one-episode recording in headless Chromium: about a minute (WebGL on the CPU), so
    ``make test-slow``; ``make test`` drives the same helpers in the browser test."""
    _chromium_or_skip()
    from vsg_sim.benchmark import BenchmarkConfig, run_benchmark

    config = BenchmarkConfig(
        data=synthetic_root,
        planners=("coverage",),
        n_values=(1,),
        max_pairs=1,
        record_pairs=1,
        out=tmp_path / "run",
    )
    run_benchmark(config, progress=False)
    shot = tmp_path / "shot.jpg"
    assert run_main("web_viewer_screenshot", tmp_path / "run" / "benchmark.rrd", "--out", shot) == 0
    assert shot.read_bytes()[:3] == b"\xff\xd8\xff"  # JPEG


def test_persistence_tiny(capsys: pytest.CaptureFixture[str]) -> None:
    assert run_main("persistence", "--scenes", "8", "--seeds", "0", "--resamples", "50") == 0
    out = json.loads(capsys.readouterr().out)
    rows = out["generated"]["settings"]
    assert set(rows) == {"default", "none"} and "real" not in out
    assert rows["default"]["seeds"]["0"]["scenes"] == 8


def test_persistence_matches_the_real_statistic(
    shared_public: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 22: on the public metadata the statistic is 0.555 / 0.055 over 9,138 triples of 30
    references; the default multi-visit set (478 references, 5 visits, seed 0) lands inside
    both real scene-bootstrap intervals, and switching habit and tidying off does not."""
    argv = ["--real-root", shared_public, "--seeds", "0", "--resamples", "500"]
    assert run_main("persistence", *argv, "--settings", "default,none") == 0
    out = json.loads(capsys.readouterr().out)
    real = out["real"]
    assert (real["triples"], real["scenes"]) == (9138, 30)
    assert abs(real["p_moved_given_moved"] - 0.555) < 0.001
    assert abs(real["p_moved_given_still"] - 0.0547) < 0.0005
    inside = {}
    for name, row in out["generated"]["settings"].items():
        gen = row["seeds"]["0"]
        inside[name] = all(
            lo <= gen[key] <= hi
            for key in ("p_moved_given_moved", "p_moved_given_still")
            for lo, hi in [real[f"{key}_ci95"]]
        )
    assert inside == {"default": True, "none": False}, out["generated"]


def test_long_term_table_tiny(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["--quick", "--scenes", "30", "--habit-spreads", "1", "--visits", "3"]
    assert run_main("long_term_table", *argv) == 0
    out = capsys.readouterr().out
    assert "| 1 | 3 |" in out and "online - history" in out


def test_perception_study_tiny(
    synthetic_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The three levels on the 12-scene set's test scene: level none reproduces DeltaVSG on
    the true graphs exactly; the JSON holds every level's perception figures and intervals."""
    out = tmp_path / "perception.json"
    assert run_main("perception_study", "--quick", "--data", synthetic_root, "--out", out) == 0
    text = capsys.readouterr().out
    for row in ("| none | 1.000 | 0.000 |", "| realistic |", "| poor |"):
        assert row in text, row
    doc = json.loads(out.read_text())
    assert list(doc["levels"]) == ["none", "realistic", "poor"]
    none, poor = doc["levels"]["none"], doc["levels"]["poor"]
    same = none["expected"]["differences"]["deltavsg - deltavsg_true_graph"]
    assert same["position"]["auroc"]["diff"] == 0.0
    assert poor["perception"]["detected_share"] < 1.0
    assert none["expected"]["interval"]["method"] == "BCa"
    assert run_main("perception_study", "--levels", "realistc") == 2
    assert "Did you mean 'realistic'" in capsys.readouterr().err


def test_perception_study_compares_checkpoints(
    synthetic_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--compare``: another checkpoint side by side, with its differences to the main one and
    to the class prior; comparing on validation records ``selected_on: validation``."""
    from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT

    out = tmp_path / "compare.json"
    argv = ["--quick", "--data", synthetic_root, "--levels", "none,realistic", "--out", out]
    same = ["--split", "validation", "--compare", f"same={DEFAULT_CHECKPOINT}"]
    assert run_main("perception_study", *argv, *same) == 0
    assert "| realistic | same - deltavsg |" in capsys.readouterr().out
    doc = json.loads(out.read_text())
    assert doc["selected_on"] == "validation" and doc["split"] == "validation"
    for level in doc["levels"].values():
        diffs = level["expected"]["differences"]
        assert diffs["same - deltavsg"]["position"]["auroc"]["diff"] == 0.0
        assert "same - class_prior" in diffs
    assert run_main("perception_study", "--compare", "deltavsg=x.pt") == 2
    assert "--compare" in capsys.readouterr().err
