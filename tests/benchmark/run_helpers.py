"""Helpers of the resume and executor tests: a small benchmark, its figures, a CLI subprocess."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import psutil

from vsg_sim.benchmark import BenchmarkConfig

REPO = Path(__file__).resolve().parents[2]
#: A small run with enough pairs to interrupt between them (the tiny set's train split).
SMALL = {"split": "train", "planners": ("coverage", "oracle"), "n_values": (1,), "max_pairs": 4}
#: Keys of the summary that describe the run, not its results.
RUN_KEYS = ("wall_s", "peak_rss_mb", "run", "mean_episode_wall_ms")


def small_config(root: Path, out: Path, **kw: Any) -> BenchmarkConfig:
    return BenchmarkConfig(data=root, out=out, **{**SMALL, **kw})  # type: ignore[arg-type]


def small_args(root: Path, out: Path, *extra: str) -> list[str]:
    return [
        "--data",
        str(root),
        "--out",
        str(out),
        "--split",
        str(SMALL["split"]),
        "--planners",
        ",".join(SMALL["planners"]),  # type: ignore[arg-type]
        "--n",
        "1",
        "--max-pairs",
        str(SMALL["max_pairs"]),
        *extra,
    ]


def figures(doc: dict[str, Any]) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Every figure of a results document: the summary without run facts, episodes without
    their wall times."""
    summary = {k: v for k, v in doc["summary"].items() if k not in RUN_KEYS}
    episodes = [{k: v for k, v in e.items() if k != "wall_s"} for e in doc["episodes"]]
    return summary, episodes


def start_cli(args: list[str]) -> subprocess.Popen[str]:
    """``python -m vsg_sim.benchmark ARGS`` in its own session (signals reach only it)."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
    }
    return subprocess.Popen(
        [sys.executable, "-m", "vsg_sim.benchmark", *args],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def journal_lines(out: Path) -> int:
    path = out / ".benchmark-run" / "journal.jsonl"
    try:
        return path.read_bytes().count(b"\n")
    except OSError:
        return 0


def wait_for_journal(proc: subprocess.Popen[str], out: Path, lines: int, timeout: float) -> None:
    """Wait until the live journal has ``lines`` complete lines (header + pairs)."""
    deadline = time.monotonic() + timeout
    while journal_lines(out) < lines:
        if proc.poll() is not None:
            raise AssertionError(f"the run ended early ({proc.returncode}): {proc.stderr.read()}")  # type: ignore[union-attr]
        if time.monotonic() > deadline:
            proc.kill()
            raise AssertionError(f"no {lines} journal lines in {timeout} s")
        time.sleep(0.05)


def descendants(pid: int) -> list[psutil.Process]:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def wait_gone(procs: list[psutil.Process], timeout: float) -> list[psutil.Process]:
    """The processes still alive after ``timeout`` seconds (zombies count as gone)."""
    _, alive = psutil.wait_procs(procs, timeout=timeout)
    return [p for p in alive if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
