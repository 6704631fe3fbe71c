"""``python -m vsg_sim.benchmark --visits T --resume``: killed with SIGKILL at any point (no
place finished, one place, the commit point), the resumed run's outputs equal an
uninterrupted run's (timings aside); other options are refused naming them.

Real subprocesses on a 12-scene, 3-visit set with ``--quick`` (3 places)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.runtime.kill_points import (
    JOURNAL_POINTS,
    KillPoint,
    first_by_default,
    run_cli,
    run_killed,
)
from vsg_sim.runtime.run_folder import run_dir_name, verify_outputs
from vsg_sim.synth import SynthConfig, write_synthetic

ENTRY = "vsg_sim.cli.benchmark:main"
JOB = "long-term"
#: What a run's JSON holds that depends on the run, not on the seed.
RUN_KEYS = ("wall_s", "peak_rss_mb", "config")


@pytest.fixture(scope="module")
def visits_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    config = SynthConfig(num_scenes=12, seed=4, visits=3, splits=(6, 3, 3))
    return write_synthetic(tmp_path_factory.mktemp("visits") / "data", config)


def _args(root: Path, out: Path, *extra: str) -> list[str]:
    return ["--visits", "3", "--data", str(root), "--quick", "--n", "1", "--out", str(out),
            *extra]  # fmt: skip


def _outputs(out: Path) -> tuple[str, bytes]:
    doc = json.loads((out / "long_term.json").read_text())
    text = json.dumps({k: v for k, v in doc.items() if k not in RUN_KEYS}, sort_keys=True)
    return text, (out / "long_term.md").read_bytes()


@pytest.fixture(scope="module")
def reference(visits_root: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("lt-ref") / "run"
    res = run_cli(ENTRY, _args(visits_root, out))
    assert res.returncode == 0, res.stderr
    return out


@pytest.mark.parametrize("point", first_by_default(JOURNAL_POINTS), ids=str)
def test_kill_9_then_resume_gives_the_same_outputs(
    point: KillPoint, reference: Path, visits_root: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    run_killed(ENTRY, _args(visits_root, out), point)
    assert not (out / "long_term.json").exists()  # nothing of the killed run in place
    assert (out / run_dir_name(JOB)).is_dir()
    res = run_cli(ENTRY, _args(visits_root, out, "--resume"))
    assert res.returncode == 0, res.stderr
    assert _outputs(out) == _outputs(reference)
    verify_outputs(out, JOB)
    assert not (out / run_dir_name(JOB)).exists()


def test_resume_with_other_options_is_refused(visits_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    run_killed(ENTRY, _args(visits_root, out), JOURNAL_POINTS[1])
    res = run_cli(ENTRY, _args(visits_root, out, "--resume", "--seed", "1"))
    assert res.returncode == 2 and "differs in: seed (0 -> 1)" in res.stderr, res.stderr
