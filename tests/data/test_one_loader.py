"""Issue 25 part 1, "one loader, one answer": every reader of a data set gives the same answer.

Each case of :mod:`tests.data.bad_datasets` (a small edit of the tiny folder) is read by the
library (:func:`load_dataset`: a :class:`DatasetError`, a ``ValueError``, of one line naming the
file) and by ``validate``, ``stats`` and ``labels`` (exit status 2 and that very line as
``error: ...``, no traceback); a representative subset also by the env's ``dataset=``, the
benchmark's, the experiments', ``evaluate``'s and ``train``'s ``--data`` and ``predict DIR``. A
valid case is accepted by all of them (the tiny folder is too small to train, evaluate or run
the experiments on: those run malformed cases only). Every read runs under a deadline, so a hang fails its case instead of the suite.
"""

from __future__ import annotations

import contextlib
import re
import signal
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from types import FrameType

import pytest

from tests.data.bad_datasets import CASES, CATEGORIES, MALFORMED, DataCase, build
from vsg_sim.cli.data import main as data_main
from vsg_sim.data import DatasetError, DatasetWarning, load_dataset

#: Seconds a reader may take on one case of the tiny folder (they take milliseconds).
CASE_TIMEOUT_S = 20
#: The env and the benchmark: the first call imports the simulator.
SLOW_TIMEOUT_S = 120
EVERYWHERE = [c for c in CASES if c.everywhere]
#: Valid cases the benchmark runs to the end (a few seconds each); the others stop at the load.
BENCHMARK_VALID = ("the tiny folder as it is", "unicode scan id", "the root a link")


@contextlib.contextmanager
def deadline(seconds: int) -> Iterator[None]:
    """Raise ``TimeoutError`` in the block after ``seconds`` (a reader that hangs)."""

    def fire(signum: int, frame: FrameType | None) -> None:
        raise TimeoutError(f"no answer within {seconds} s: the reader hangs")

    old = signal.signal(signal.SIGALRM, fire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def api_answer(root: Path) -> str | None:
    """The library's answer: ``None`` (loaded) or the :class:`DatasetError` message."""
    with deadline(CASE_TIMEOUT_S), warnings.catch_warnings():
        warnings.simplefilter("ignore", DatasetWarning)
        try:
            load_dataset(root)
        except DatasetError as exc:
            assert isinstance(exc, ValueError)
            return str(exc)
    return None


def error_line(message: str) -> str:
    """What a command prints for the library's ``message``."""
    return "error: " + " ".join(message.split())


def last_line(err: str) -> str:
    lines = [ln for ln in err.replace("\r", "\n").splitlines() if ln.strip()]
    return lines[-1] if lines else ""


def command_answer(
    main: object, argv: Sequence[str], capsys: pytest.CaptureFixture[str], seconds: int
) -> tuple[int, str, str]:
    """(exit status, last stderr line, stderr) of an in-process command line."""
    assert callable(main)
    with deadline(seconds), warnings.catch_warnings():
        warnings.simplefilter("ignore", DatasetWarning)
        status = main(list(argv))
    err = capsys.readouterr().err
    return status, last_line(err), err


def a_pair(root: Path) -> tuple[str, str]:
    """A (source, target) scan pair of the loaded data set, for ``labels``."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DatasetWarning)
        scene = next(s for s in load_dataset(root) if s.rescans)
    return scene.scene_id, scene.rescans[0].scan_id


def check_command(
    main: object,
    argv: Sequence[str],
    expected: str | None,
    capsys: pytest.CaptureFixture[str],
    seconds: int = CASE_TIMEOUT_S,
) -> None:
    status, last, err = command_answer(main, argv, capsys, seconds)
    assert "Traceback" not in err, err
    if expected is None:
        assert status == 0, (argv[0], last)
    else:
        assert (status, last) == (2, error_line(expected)), argv[0]


def test_the_table_covers_the_issue() -> None:
    """At least 80 malformed cases in the 12 categories of the issue, and valid edge cases."""
    assert len(MALFORMED) >= 80 and len(CATEGORIES) == 12
    assert len(CASES) - len(MALFORMED) >= 10
    assert len({c.name for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_library_and_data_commands_give_one_answer(
    case: DataCase, tiny_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    root = build(case, tiny_root, tmp_path)
    api = api_answer(root)
    if case.message is None:
        assert api is None, api
        source, target = a_pair(root)
    else:
        assert api is not None, "accepted a malformed data set"
        assert re.search(case.message, api), api
        assert "\n" not in api and str(root) in api  # one line, naming the file
        source, target = "ref-a", "scan-a1"
    for argv in (
        ["validate", str(root)],
        ["stats", str(root)],
        ["stats", str(root), "--json"],
        ["labels", str(root), "--from", source, "--to", target],
    ):
        check_command(data_main, argv, api, capsys)


@pytest.mark.parametrize("case", EVERYWHERE, ids=[c.name for c in EVERYWHERE])
def test_env_gives_the_same_answer(case: DataCase, tiny_root: Path, tmp_path: Path) -> None:
    """``gymnasium.make(..., dataset=ROOT)``: the env reads the test split, and checks all."""
    gymnasium = pytest.importorskip("gymnasium")
    import vsg_sim.envs  # noqa: F401  (registers the env)

    root = build(case, tiny_root, tmp_path)
    api = api_answer(root)
    with deadline(SLOW_TIMEOUT_S), warnings.catch_warnings():
        warnings.simplefilter("ignore", DatasetWarning)
        options = {"split": "test", "unknown_transform": "identity", "max_objects": 16}
        if api is None:
            env = gymnasium.make("VSGChangeDetection-v0", dataset=str(root), **options)
            obs, info = env.reset(seed=0)
            assert obs["valid"].sum() == info["num_objects"]
            env.close()
            return
        with pytest.raises(DatasetError) as raised:
            env = gymnasium.make("VSGChangeDetection-v0", dataset=str(root), **options)
            try:
                env.reset(seed=0)
            finally:
                env.close()
    assert str(raised.value) == api


BENCHMARK_CASES = [c for c in EVERYWHERE if c.message is not None or c.name in BENCHMARK_VALID]


@pytest.mark.parametrize("case", BENCHMARK_CASES, ids=[c.name for c in BENCHMARK_CASES])
def test_benchmark_gives_the_same_answer(
    case: DataCase, tiny_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from vsg_sim.cli.benchmark import main as benchmark_main

    root = build(case, tiny_root, tmp_path)
    api = api_answer(root)
    argv = ["--quick", "--data", str(root), "--planners", "coverage", "--split", "train"]
    argv += ["--workers", "1", "--out", str(tmp_path / "out")]
    check_command(benchmark_main, argv, api, capsys, SLOW_TIMEOUT_S)


EXPERIMENT_CASES = [c for c in EVERYWHERE if c.message is not None][::3]


@pytest.mark.parametrize("case", EXPERIMENT_CASES, ids=[c.name for c in EXPERIMENT_CASES])
def test_experiments_give_the_same_answer(
    case: DataCase, tiny_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``python -m vsg_sim.experiments --data ROOT`` (malformed cases: the tiny folder is too
    small to train on, so a valid one is not run to the end here)."""
    from vsg_sim.cli.experiments import main as experiments_main

    root = build(case, tiny_root, tmp_path)
    api = api_answer(root)
    argv = ["--quick", "--data", str(root), "--out", str(tmp_path / "out"), "--no-progress"]
    check_command(experiments_main, argv, api, capsys, SLOW_TIMEOUT_S)


MODEL_CASES = [
    *EXPERIMENT_CASES,
    *(c for c in EVERYWHERE if c.name in ("the tiny folder as it is", "unicode scan id")),
]


@pytest.mark.parametrize("command", ["predict", "evaluate", "train"])
@pytest.mark.parametrize("case", MODEL_CASES, ids=[c.name for c in MODEL_CASES])
def test_model_commands_give_the_same_answer(
    case: DataCase,
    command: str,
    tiny_root: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """``predict DIR``, ``evaluate --data``, ``train --data`` (the tiny folder is too small to
    train or evaluate on, so only ``predict`` runs a valid one to the end)."""
    from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT

    root = build(case, tiny_root, tmp_path)
    api = api_answer(root)
    if api is None and command != "predict":
        pytest.skip("the tiny folder has too few scenes to train or evaluate on")
    if command == "predict":
        from vsg_sim.cli.predict import main

        argv = [str(root), "--scan", "ref-a"]
    elif command == "evaluate":
        from vsg_sim.cli.evaluate import main

        argv = ["--checkpoint", str(DEFAULT_CHECKPOINT), "--data", str(root)]
    else:
        from vsg_sim.cli.train import main

        argv = ["--data", str(root), "--out", str(tmp_path / "model.pt"), "--epochs", "1"]
    check_command(main, argv, api, capsys, SLOW_TIMEOUT_S)
