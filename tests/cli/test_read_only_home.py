"""A read-only or missing HOME and cache folder (issue 25 part 4): the commands degrade to
temporary caches with one warning line each, never a crash. Run as real subprocesses with
``HOME``, ``XDG_CACHE_HOME`` and ``XDG_CONFIG_HOME`` pointing where nothing can be written."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.recording.test_recording import PLANNERS, episodes
from vsg_sim.recording.writer import write_recording

REPO = Path(__file__).resolve().parents[2]
#: ``vsg-sim data stats`` on the default set, made small through the cache's test hook.
DATA_STATS = """
import sys
from vsg_sim.synth import SynthConfig, cache
cache._default_config = lambda seed: SynthConfig(num_scenes=3, seed=seed)
from vsg_sim.cli.main import main
sys.exit(main(["data", "stats"]))
"""


@pytest.fixture(params=["under a file", "read-only folder"])
def unwritable(request: pytest.FixtureRequest, tmp_path: Path) -> Path:
    """A folder path in which nothing can be created."""
    if request.param == "under a file":  # holds for root too
        (tmp_path / "file").write_text("x")
        return tmp_path / "file"
    if os.geteuid() == 0:
        pytest.skip("root ignores permissions (the 'under a file' case emulates it)")
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o555)
    return ro


def _env(unwritable: Path, tmp: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("MPLCONFIGDIR", "VSG_SIM_CACHE")}
    tmp.mkdir(exist_ok=True)
    env.update(
        PYTHONPATH=str(REPO),
        HOME=str(unwritable / "home"),
        XDG_CACHE_HOME=str(unwritable / "cache"),
        XDG_CONFIG_HOME=str(unwritable / "config"),
        TMPDIR=str(tmp),  # the temporary caches land here, apart from other tests'
    )
    return env


def test_the_data_cache_degrades_to_a_temporary_one(unwritable: Path, tmp_path: Path) -> None:
    env = _env(unwritable, tmp_path / "tmp")
    for _ in range(2):  # the second run reuses the set generated into the temporary cache
        done = subprocess.run(
            [sys.executable, "-c", DATA_STATS], capture_output=True, text=True, env=env
        )
        assert done.returncode == 0, done.stderr
        assert "scenes 3" in done.stdout
        warned = [line for line in done.stderr.splitlines() if line.startswith("warning: ")]
        assert any(
            f"{unwritable / 'cache' / 'vsg_sim'}: cache folder not writable" in w for w in warned
        ), done.stderr
        assert "Traceback" not in done.stderr
    cached = list((tmp_path / "tmp" / f"vsg_sim-cache-{os.getuid()}").glob("synthetic-*"))
    assert len(cached) == 1 and (cached[0] / "3RScan.json").is_file()


def test_review_plots_with_an_unwritable_matplotlib_config(
    unwritable: Path, tmp_path: Path
) -> None:
    rec = write_recording(tmp_path / "b.rrd", episodes(), PLANNERS)
    png = tmp_path / "review.png"
    done = subprocess.run(
        [sys.executable, "-m", "vsg_sim.review", str(rec), "--png", str(png)],
        capture_output=True,
        text=True,
        env=_env(unwritable, tmp_path / "tmp"),
    )
    assert done.returncode == 0, done.stderr
    assert png.stat().st_size > 1000
    warned = [line for line in done.stderr.splitlines() if line.startswith("warning: ")]
    assert warned == [
        f"warning: {unwritable / 'config' / 'matplotlib'}: cache folder not writable "
        f"({'Not a directory' if unwritable.is_file() else 'Permission denied'}); using "
        f"{tmp_path / 'tmp' / f'matplotlib-cache-{os.getuid()}'} (set MPLCONFIGDIR to choose one)"
    ], done.stderr
    assert "Matplotlib created a temporary" not in done.stderr  # its own fallback not needed
