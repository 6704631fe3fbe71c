"""Ray tasks: retried when their worker dies or a transient error occurs, results as they finish.

A real local Ray instance (the session's ``ray_instance`` fixture); skipped without Ray.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from vsg_sim.runtime import ExecutorConfig, ExecutorError
from vsg_sim.runtime.ray_tasks import map_tasks, ray_session, remote


def _crash_once(marker: str, x: int) -> int:
    """Kills its own worker process on the first call (a crash, the OOM killer ...)."""
    if not os.path.exists(marker):
        Path(marker).write_text("crashed once")
        os._exit(1)
    return x * x


def _flaky_io(marker: str, x: int) -> int:
    if not os.path.exists(marker):
        Path(marker).write_text("failed once")
        raise OSError("stale file handle")
    return x + 1


def _square(x: int) -> int:
    return x * x


def _bad_input(x: int) -> int:
    raise ValueError(f"bad input {x}")


def test_crashed_worker_and_transient_error_are_retried(ray_instance, tmp_path: Path) -> None:
    with ray_session() as session:
        assert not session.started_here and session.cpus == 2
        crash = remote(_crash_once)
        got = dict(map_tasks(lambda x: crash.remote(str(tmp_path / "c"), x), [3], 2))
        assert got == {3: 9}
        flaky = remote(_flaky_io)
        assert dict(map_tasks(lambda x: flaky.remote(str(tmp_path / "f"), x), [1], 1)) == {1: 2}


def test_results_in_completion_order_and_task_errors_unwrapped(ray_instance) -> None:
    square = remote(_square)
    out = list(map_tasks(lambda x: square.remote(x), list(range(6)), 2))
    assert sorted(out) == [(x, x * x) for x in range(6)]
    bad = remote(_bad_input, max_retries=0)
    with pytest.raises(ValueError, match="bad input 7"):
        list(map_tasks(lambda x: bad.remote(x), [7], 1))


def test_executor_config_errors() -> None:
    with pytest.raises(ExecutorError, match="unknown executor 'dask'; choose among local, ray"):
        ExecutorConfig("dask")
    with pytest.raises(ExecutorError, match="needs the ray executor"):
        ExecutorConfig("local", address="auto")
    with pytest.raises(ExecutorError, match="workers must be >= 1"):
        ExecutorConfig("ray", workers=0)
