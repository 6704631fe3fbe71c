"""``benchmark --data-seeds 0,1 --resume``: the benchmark over two data sets (one run folder
each, each with its own journal) killed with SIGKILL at every kind of point, in the first run
and in the second, and between the runs' commits and the summary; the resumed run gives the
figures of an uninterrupted one, in every run folder and in ``replication.json`` /
``replication.md``. A resume with another ``--seed`` is refused naming it.

Real subprocesses; a private cache where the default set of data seeds 0 and 1 is a 12-scene
stand-in, and one-epoch checkpoints for the ``vsg`` planner; 2 pairs per run. Every test here
is in ``make test-slow``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from tests.benchmark.run_helpers import figures
from tests.runtime.kill_points import JOURNAL_POINTS, KillPoint, run_cli, run_killed
from vsg_sim.benchmark.replication import checkpoint_path
from vsg_sim.runtime.run_folder import run_dir_name, verify_outputs

pytestmark = pytest.mark.slow

ENTRY = "vsg_sim.cli.benchmark:main"
RUNS = ("data0-seed0", "data1-seed0")
APPEND = "vsg_sim.runtime.journal:JournalWriter.append"
#: The first run's three points; then (3 journal lines a run: header, 2 pairs) the second
#: run's first pair and its commit point, and both runs committed with no summary written.
POINTS = (
    *JOURNAL_POINTS,
    KillPoint(APPEND, 5, "after"),
    KillPoint("vsg_sim.runtime.run_folder:roll_forward", 2, "before"),
    KillPoint("vsg_sim.benchmark.replication:atomic_write_json", 1, "before"),
)


@pytest.fixture(scope="module")
def sets_and_checkpoints(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, str], Path]:
    """The subprocesses' environment (the private cache) and the checkpoints' folder."""
    from vsg_sim.synth import SynthConfig, cache, write_synthetic

    base = tmp_path_factory.mktemp("bench-replicated")
    for seed in (0, 1):
        write_synthetic(
            base / "cache" / f"synthetic-v1-seed{seed}", SynthConfig(num_scenes=12, seed=seed)
        )
    env = {cache.CACHE_ENV: str(base / "cache")}
    for seed in (0, 1):
        argv = ["--data-seed", str(seed), "--seed", "0", "--model", "mlp", "--epochs", "1"]
        argv += ["--patience", "1", "--no-progress", "--quiet"]
        argv += ["--out", str(checkpoint_path(base / "checkpoints", seed, 0))]
        res = run_cli("vsg_sim.cli.train:main", argv, env=env)
        assert res.returncode == 0, res.stderr
    return env, base / "checkpoints"


def _args(checkpoints: Path, out: Path, *extra: str) -> list[str]:
    return ["--data-seeds", "0,1", "--checkpoints-dir", str(checkpoints), "--planners",
            "coverage,vsg,oracle", "--split", "train", "--n", "1", "--max-pairs", "2",
            "--record-pairs", "0", "--workers", "1", "--out", str(out), *extra]  # fmt: skip


def _outputs(out: Path) -> tuple[Any, ...]:
    """The summary (its markdown the run's own) and every run's figures."""
    doc = json.loads((out / "replication.json").read_text())
    runs = [figures(json.loads((out / run / "results.json").read_text())) for run in RUNS]
    return doc, (out / "replication.md").read_text(), runs


@pytest.fixture(scope="module")
def reference(
    sets_and_checkpoints: tuple[dict[str, str], Path], tmp_path_factory: pytest.TempPathFactory
) -> Path:
    env, checkpoints = sets_and_checkpoints
    out = tmp_path_factory.mktemp("bench-replicated-ref") / "run"
    res = run_cli(ENTRY, _args(checkpoints, out), env=env)
    assert res.returncode == 0, res.stderr
    return out


def _same_out(out: Path, reference: Path) -> Any:
    """``reference``'s outputs with its folder named ``out`` (the paths in the summary)."""
    return json.loads(json.dumps(_outputs(reference)).replace(str(reference), str(out)))


@pytest.mark.parametrize("point", POINTS, ids=str)
def test_data_seeds_killed_then_resumed_gives_the_same_figures(
    point: KillPoint, reference: Path, sets_and_checkpoints: tuple[dict[str, str], Path],
    tmp_path: Path,
) -> None:  # fmt: skip
    env, checkpoints = sets_and_checkpoints
    out = tmp_path / "run"
    run_killed(ENTRY, _args(checkpoints, out), point, env=env)
    assert not (out / "replication.json").exists()
    res = run_cli(ENTRY, _args(checkpoints, out, "--resume"), env=env)
    assert res.returncode == 0, res.stderr
    assert json.loads(json.dumps(_outputs(out))) == _same_out(out, reference)
    for run in RUNS:
        verify_outputs(out / run)
        assert not (out / run / run_dir_name("benchmark")).exists()


def test_data_seeds_resume_with_another_seed_is_refused(
    sets_and_checkpoints: tuple[dict[str, str], Path], tmp_path: Path
) -> None:
    env, checkpoints = sets_and_checkpoints
    out = tmp_path / "run"
    run_killed(ENTRY, _args(checkpoints, out), POINTS[3], env=env)  # in the second run
    res = run_cli(ENTRY, _args(checkpoints, out, "--resume", "--seed", "1"), env=env)
    assert res.returncode == 2 and "differs in: seed (0 -> 1)" in res.stderr, res.stderr
