"""The benchmark on Ray: the same figures as the local executor, per-worker peak memory.

A real local Ray instance (the session's ``ray_instance`` fixture, 2 CPUs); skipped without Ray.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.benchmark.run_helpers import figures
from vsg_sim.benchmark import BenchmarkConfig, run_benchmark
from vsg_sim.runtime import ExecutorConfig

TINY = {"planners": ("coverage", "oracle"), "n_values": (1,), "max_pairs": 2}


def test_ray_gives_the_local_figures(ray_instance, synthetic_root: Path, tmp_path: Path) -> None:
    local = run_benchmark(
        BenchmarkConfig(data=synthetic_root, out=tmp_path / "local", **TINY), progress=False
    )
    ray_doc = run_benchmark(
        BenchmarkConfig(data=synthetic_root, out=tmp_path / "ray", **TINY),
        progress=False,
        executor=ExecutorConfig("ray", workers=2),
    )
    assert figures(ray_doc) == figures(local)
    assert figures(ray_doc)[1]  # episodes were compared
    run = ray_doc["summary"]["run"]
    assert run["executor"]["kind"] == "ray"
    assert run["executor"]["ray"]["started_here"] is False  # the fixture's instance
    workers = run["workers"]
    assert workers and all(w["pid"] != os.getpid() for w in workers)
    assert sum(w["tasks"] for w in workers) == run["pairs"] == 2
    # measured in the worker: the env and the data set take well over 50 MB
    assert all(50 < w["peak_rss_mb"] < 4000 for w in workers)
    assert run["worker_peak_rss_mb"] == max(w["peak_rss_mb"] for w in workers)


def test_cli_flags(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from vsg_sim.cli.benchmark import main

    assert main(["--address", "auto", "--out", str(tmp_path)]) == 2
    assert "needs the ray executor" in capsys.readouterr().err
    assert main(["--resume", "--restart", "--out", str(tmp_path), "--planners", "coverage"]) == 2
    assert "exclude each other" in capsys.readouterr().err


@pytest.mark.slow
def test_ray_cli_kill_9_leaves_no_process(synthetic_root: Path, tmp_path: Path) -> None:
    """The CLI's own local Ray instance: kill -9 of the driver takes every Ray process along
    (raylet and GCS by Ray's fate sharing, the agents by the reaper)."""
    pytest.importorskip("ray")
    import signal

    from tests.benchmark.run_helpers import (
        descendants,
        small_args,
        start_cli,
        wait_for_journal,
        wait_gone,
    )

    out = tmp_path / "out"
    proc = start_cli(small_args(synthetic_root, out, "--executor", "ray", "--workers", "2"))
    wait_for_journal(proc, out, 2, timeout=300)
    children = descendants(proc.pid)
    assert any("raylet" in p.name() for p in children)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(10)
    assert wait_gone(children, timeout=20) == []
