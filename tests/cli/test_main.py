"""The ``vsg-sim`` console script dispatches to the same commands as ``python -m vsg_sim.X``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from vsg_sim import __version__
from vsg_sim.cli.main import COMMANDS, main


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"vsg-sim {__version__}"


def test_usage_lists_every_command(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 2
    out = capsys.readouterr().out
    for command in COMMANDS:
        assert command in out


def test_unknown_command_suggests(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["benchmrk"]) == 2
    assert "'benchmark'" in capsys.readouterr().err


def test_dispatch_reaches_the_command(tiny_root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "validate", str(tiny_root)]) == 0
    assert "all valid" in capsys.readouterr().out


def test_python_m_entry_points_keep_working() -> None:
    """``python -m vsg_sim.X`` in a process of its own (tests/cli/test_commands.py checks the
    ``--help`` of every command in this process; one real entry point here is enough, each
    costs seconds of imports)."""
    for command in COMMANDS:
        package = Path(__file__).resolve().parents[2] / "vsg_sim"
        assert (package / f"{command}.py").is_file() or (package / command).is_dir(), command
    res = subprocess.run(
        [sys.executable, "-m", "vsg_sim.benchmark", "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert "usage:" in res.stdout


def test_python_m_vsg_sim() -> None:
    res = subprocess.run(
        [sys.executable, "-m", "vsg_sim", "--version"], capture_output=True, text=True, timeout=60
    )
    assert res.returncode == 0 and res.stdout.startswith("vsg-sim ")
