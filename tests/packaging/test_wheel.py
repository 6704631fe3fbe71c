"""The built wheel, installed into a fresh virtual environment outside the checkout, works.

Slow (minutes: the dependencies are installed from the package registry), so it is marked
``slow``; CI runs it through ``make test-packaging``. The fresh environment gets the CPU torch
from the local file first (``constraints.txt``), then the wheel with every dependency pinned to
its declared lower bound, so the lower bounds of ``pyproject.toml`` are the versions tested here.
Every command runs from a folder outside the checkout with ``PYTHONPATH`` removed, so only the
installed files can be imported.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.packaging.project import REPO, TOP_LEVEL_PACKAGES, lowest_constraints, pyproject

pytestmark = pytest.mark.slow

#: Generous limits: the install downloads a few hundred MB on a shared 2-core machine.
INSTALL_TIMEOUT_S = 1500
COMMAND_TIMEOUT_S = 600


@dataclass(frozen=True)
class Installed:
    """A fresh virtual environment holding the installed wheel."""

    wheel: Path
    python: Path
    bin: Path
    cwd: Path  # outside the checkout; every command runs here
    env: dict[str, str]

    def run(self, args: Sequence[str | Path], timeout: float = COMMAND_TIMEOUT_S) -> str:
        """Run ``args`` in the fresh environment; its stdout (stderr shown on failure)."""
        return _run(args, cwd=self.cwd, env=self.env, timeout=timeout)


def _run(args: Sequence[str | Path], cwd: Path, env: dict[str, str] | None, timeout: float) -> str:
    proc = subprocess.run(
        [str(a) for a in args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )
    if proc.returncode != 0:
        pytest.fail(
            f"{' '.join(map(str, args))} exited {proc.returncode}\n"
            f"stdout:\n{proc.stdout[-4000:]}\nstderr:\n{proc.stderr[-4000:]}"
        )
    return proc.stdout


def _clean_env(cache: Path) -> dict[str, str]:
    """This process's environment without anything that would import the checkout."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["VSG_SIM_CACHE"] = str(cache)  # never the shared data cache
    return env


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Installed:
    work = tmp_path_factory.mktemp("wheel")
    assert not work.resolve().is_relative_to(REPO), "the fresh venv must lie outside the checkout"
    # `python -m build` makes the sdist, then the wheel from the unpacked sdist: both are tested.
    dist = work / "dist"
    _run([sys.executable, "-m", "build", "--outdir", dist, REPO], REPO, None, INSTALL_TIMEOUT_S)
    (wheel,) = dist.glob("*.whl")
    venv = work / "venv"
    _run([sys.executable, "-m", "venv", venv], work, None, INSTALL_TIMEOUT_S)
    python = venv / "bin" / "python"
    lowest = work / "lowest-constraints.txt"
    lowest.write_text("\n".join(lowest_constraints(pyproject()["project"]["dependencies"])) + "\n")
    cwd = work / "cwd"
    cwd.mkdir()
    env = _clean_env(work / "cache")
    pip = [python, "-m", "pip", "install", "--quiet", "-c", REPO / "constraints.txt"]
    _run([*pip, "torch==2.13.0"], cwd, env, INSTALL_TIMEOUT_S)
    _run([*pip, "-c", lowest, wheel], cwd, env, INSTALL_TIMEOUT_S)
    return Installed(wheel, python, venv / "bin", cwd, env)


def test_wheel_holds_the_packages_the_assets_and_the_licence(installed: Installed) -> None:
    names = set(zipfile.ZipFile(installed.wheel).namelist())
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    # vsg_sim only: no tests/, benchmarks/, top-level envs/ or planners/ (taken names on PyPI)
    assert tops == set(TOP_LEVEL_PACKAGES) == {"vsg_sim"}
    assert "vsg_sim/py.typed" in names
    assert {"vsg_sim/envs/change_detection.py", "vsg_sim/planners/tsp.py"} <= names
    shipped = {
        "vsg_sim/assets/" + p.relative_to(REPO / "assets").as_posix()
        for p in (REPO / "assets").rglob("*")
        if p.is_file()
    }
    assert shipped and shipped <= names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)


def test_installed_packages_and_assets_are_imported(installed: Installed) -> None:
    script = textwrap.dedent(
        """
        import importlib.resources, json
        import vsg_sim, vsg_sim.envs, vsg_sim.planners
        from vsg_sim.data import ASSETS_DIR, default_taxonomy
        from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT
        print(json.dumps({
            "vsg_sim": vsg_sim.__file__, "assets": str(ASSETS_DIR),
            "checkpoint": str(DEFAULT_CHECKPOINT), "classes": default_taxonomy().num_classes,
            "typed": importlib.resources.files("vsg_sim").joinpath("py.typed").is_file(),
            "envs": vsg_sim.envs.__file__, "planners": vsg_sim.planners.__file__,
        }))
        """
    )
    doc = json.loads(installed.run([installed.python, "-c", script]))
    package = Path(doc["vsg_sim"]).parent
    assert package.is_relative_to(installed.python.parents[1])  # site-packages, not the checkout
    assert Path(doc["assets"]) == package / "assets"
    assert Path(doc["checkpoint"]).is_file() and Path(doc["checkpoint"]).is_relative_to(package)
    assert doc["classes"] == 247 and doc["typed"] is True
    assert Path(doc["envs"]).parent == package / "envs"
    assert Path(doc["planners"]).parent == package / "planners"


def test_data_commands_env_step_prediction_and_benchmark(installed: Installed) -> None:
    run, bin_ = installed.run, installed.bin
    assert "wrote 12 scenes" in run(
        [bin_ / "vsg-sim", "data", "generate", "--out", "data", "--scenes", "12", "--seed", "0"]
    )
    assert "all valid" in run([installed.python, "-m", "vsg_sim.data", "validate", "data"])
    stats = json.loads(run([bin_ / "vsg-sim", "data", "stats", "data", "--json"]))
    assert stats["scenes"] == 12 and stats["split_reference_counts"]["train"] > 0

    script = textwrap.dedent(
        """
        import json, gymnasium, numpy as np
        import vsg_sim  # registers VSGChangeDetection-v0
        env = gymnasium.make("VSGChangeDetection-v0", dataset="data", split="train", n=1)
        obs, info = env.reset(seed=0)
        action = int(np.flatnonzero(env.unwrapped.action_masks())[0])
        obs, reward, terminated, truncated, info = env.step(action)
        print(json.dumps({"reward": float(reward), "distance": float(info["distance"]),
                          "visited": int(obs["visited"].sum()),
                          "scan": env.unwrapped.prior_scan.scan_id}))
        """
    )
    step = json.loads(run([installed.python, "-c", script]))
    assert step["visited"] == 1 and step["reward"] == pytest.approx(-step["distance"])

    vsg = json.loads(run([bin_ / "vsg-sim", "predict", "data", "--scan", step["scan"], "--json"]))
    probs = [o[v] for o in vsg["objects"] for v in ("state", "position", "instance")]
    assert vsg["model"] == "deltavsg" and probs and all(0.0 <= p <= 1.0 for p in probs)

    out = run(
        [
            *(bin_ / "vsg-sim", "benchmark", "--data", "data", "--split", "train"),
            *("--max-pairs", "2", "--n", "1,2", "--planners", "coverage,vsg"),
            *("--record-pairs", "1", "--out", "bench"),
        ]
    )
    assert "results in bench" in out
    results = installed.cwd / "bench"
    for name in ("results.json", "summary.md", "distance_to_n.png", "benchmark.rrd"):
        assert (results / name).stat().st_size > 0, name
