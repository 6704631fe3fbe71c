"""Workers that die: a pair's worker process SIGKILLed mid-task is re-run (local pool, Ray)
and the figures equal an undisturbed run's; a pair that kills its worker every time stops the
run with one line, the journal keeps every finished pair and ``--resume`` completes it.

The fault is test-only (:mod:`tests.runtime.faults`): a wrapper of the job's task function.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.benchmark.run_helpers import figures, small_config
from tests.runtime.faults import FaultyExecutor, fault
from vsg_sim.benchmark import run_benchmark
from vsg_sim.runtime import LocalExecutor, RayExecutor, WorkerDied
from vsg_sim.runtime.config import MAX_RETRIES
from vsg_sim.runtime.journal import read_journal
from vsg_sim.runtime.run_folder import JOURNAL, run_dir_name

PAIR = 3  # the pair whose worker dies (the small run has pairs 2, 3, 11 and 15)


@pytest.fixture(scope="module")
def reference(synthetic_root: Path, tmp_path_factory: pytest.TempPathFactory) -> dict:
    """The undisturbed run (in this process)."""
    out = tmp_path_factory.mktemp("reference")
    return run_benchmark(small_config(synthetic_root, out), progress=False)


def test_default_retries() -> None:
    assert MAX_RETRIES == 3
    assert LocalExecutor(2).max_retries == MAX_RETRIES


def test_local_pool_worker_killed_once(
    reference: dict, synthetic_root: Path, tmp_path: Path
) -> None:
    f = fault(tmp_path, PAIR)
    with pytest.warns(RuntimeWarning, match=r"died while running PairJob\(index=3.*retry 1 of 3"):
        doc = run_benchmark(
            small_config(synthetic_root, tmp_path / "out", workers=2),
            progress=False,
            executor=FaultyExecutor(LocalExecutor(2), f),
        )
    assert f.deaths() == 1
    assert figures(doc) == figures(reference)
    assert doc["summary"]["run"]["pairs"] == 4


def test_ray_worker_killed_once(
    ray_instance, reference: dict, synthetic_root: Path, tmp_path: Path
) -> None:
    f = fault(tmp_path, PAIR)
    doc = run_benchmark(
        small_config(synthetic_root, tmp_path / "out"),
        progress=False,
        executor=FaultyExecutor(RayExecutor(workers=2), f),
    )
    assert f.deaths() == 1
    assert figures(doc) == figures(reference)


def _dies_then_resumes(executor: object, reference: dict, root: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    f = fault(tmp_path, PAIR, always=True)
    with pytest.raises(WorkerDied) as info:
        run_benchmark(
            small_config(root, out, workers=2),
            progress=False,
            executor=FaultyExecutor(executor, f),  # type: ignore[arg-type]
        )
    message = str(info.value)
    assert "\n" not in message, message
    assert "died 2 times while running PairJob(index=3" in message, message
    assert "re-run 1 times" in message and "--resume to continue" in message, message
    assert f.deaths() == 2
    state = read_journal(out / run_dir_name("benchmark") / JOURNAL)
    assert str(PAIR) not in state.records
    assert f"{len(state.records)} of 4 pairs finished" in message
    assert not (out / "results.json").exists()  # nothing half-written
    # the fault removed: --resume runs what is missing and gives the undisturbed figures
    doc = run_benchmark(small_config(root, out, workers=2), progress=False, resume=True)
    assert figures(doc) == figures(reference)


def test_local_pool_worker_always_dies(
    reference: dict, synthetic_root: Path, tmp_path: Path
) -> None:
    with pytest.warns(RuntimeWarning, match="retry 1 of 1"):
        _dies_then_resumes(LocalExecutor(2, max_retries=1), reference, synthetic_root, tmp_path)


def test_ray_worker_always_dies(
    ray_instance, reference: dict, synthetic_root: Path, tmp_path: Path
) -> None:
    _dies_then_resumes(RayExecutor(2, max_retries=1), reference, synthetic_root, tmp_path)


def test_setup_error_in_a_pool_is_raised_not_retried(tmp_path: Path) -> None:
    from vsg_sim.runtime import Work

    with pytest.raises(FileNotFoundError, match="no-such-file"):
        list(LocalExecutor(2).map(Work(str(tmp_path / "no-such-file"), _read, _first), [1, 2]))


def _read(path: str) -> str:
    return Path(path).read_text()


def _first(text: str, task: int) -> str:
    return text[:task]
