"""Every ``vsg-sim`` subcommand: ``--help`` exits 0, and each has a tiny run in the suite.

Most tiny runs live beside the code they exercise (the table :data:`TINY_RUNS` says where); the
one that did not exist, ``vsg-sim demo --quick`` on a 12-scene default set, is here (marked
``slow``: it takes ~20 s).
"""

from __future__ import annotations

import importlib
import json
import re
from pathlib import Path

import pytest

from vsg_sim.cli.main import COMMANDS, main

#: Every command line of ``vsg-sim``: the commands and the subcommands of those that have them.
SUBCOMMANDS: dict[str, tuple[str, ...]] = {
    "data": ("generate", "validate", "stats", "labels"),
    "rl": ("train", "evaluate", "seeds", "train-set"),
}
COMMAND_LINES = [
    (command, *sub)
    for command in COMMANDS
    for sub in [(), *((s,) for s in SUBCOMMANDS.get(command, ()))]
]
#: command line -> the tests that run it at a tiny budget and check what it wrote or printed.
TINY_RUNS: dict[str, tuple[str, ...]] = {
    "data generate": ("tests.cli.test_data::test_generate_then_stats",),
    "data validate": ("tests.cli.test_data::test_validate", "tests.cli.test_main::test_dispatch_reaches_the_command"),
    "data stats": ("tests.cli.test_data::test_stats_json", "tests.cli.test_data::test_stats_table_and_rules"),
    "data labels": ("tests.cli.test_data::test_labels_json",),
    "train": ("tests.learning.test_evaluation::test_train_cli_writes_checkpoint_and_side_files",),
    "evaluate": ("tests.learning.test_evaluation::test_evaluate_cli_json",),
    "predict": ("tests.learning.test_evaluation::test_predict_cli_and_latency",),
    "experiments": ("tests.learning.test_studies::test_expected_table_and_its_resume",),
    "benchmark": ("tests.benchmark.test_resume::test_kill_9_leaves_no_process_and_resume_matches",),
    "review": ("tests.benchmark.test_runner::test_recording_and_review",),
    "rl train": ("tests.rl.test_training::test_train_then_evaluate_smoke",),
    "rl evaluate": ("tests.rl.test_training::test_train_then_evaluate_smoke",),
    "rl seeds": ("tests.rl.test_training::test_seeds_train_evaluate_and_summarise",),
    "rl train-set": (
        "tests.rl.test_set_policy::test_tiny_training_run_writes_a_selected_checkpoint_the_planner_plays",
    ),
    "demo": ("tests.cli.test_commands::test_demo_quick",),
}  # fmt: skip


def _help(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    try:
        code = main([*argv, "--help"])
    except SystemExit as exc:  # argparse's --help
        code = exc.code
    assert code == 0, argv
    out = capsys.readouterr().out
    assert out.startswith("usage: "), out[:200]
    return out


@pytest.mark.parametrize("argv", COMMAND_LINES, ids=" ".join)
def test_help(argv: tuple[str, ...], capsys: pytest.CaptureFixture[str]) -> None:
    out = _help(list(argv), capsys)
    assert "--help" in out
    if argv[-1] in SUBCOMMANDS.get(argv[0], ()):
        assert argv[-1] in out.splitlines()[0]  # the subcommand's own parser


@pytest.mark.parametrize("command", sorted(SUBCOMMANDS))
def test_the_subcommand_table_is_complete(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    """The subcommands a command's parser offers are the ones listed here (and tested)."""
    usage = _help([command], capsys)
    offered = re.search(r"\{([\w,-]+)\}", usage)
    assert offered is not None, usage
    assert set(offered.group(1).split(",")) == set(SUBCOMMANDS[command])


def test_every_command_line_has_a_tiny_run() -> None:
    lines = {" ".join(argv) for argv in COMMAND_LINES if argv[0] not in SUBCOMMANDS or argv[1:]}
    assert set(TINY_RUNS) == lines, sorted(set(TINY_RUNS) ^ lines)
    for tests in TINY_RUNS.values():
        for test in tests:
            module, name = test.split("::")
            assert callable(getattr(importlib.import_module(module), name, None)), test


@pytest.mark.slow
def test_demo_quick(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """``vsg-sim demo --quick`` end to end on a 12-scene stand-in for the default set (the
    cache's hook) in a private cache: statistics, the quick benchmark with its two workers,
    its outputs. About 20 s on two busy cores (the workers' start-up, the episodes of eight
    planners), so ``make test-slow``; ``make test`` checks the demo's ``--help``."""
    from vsg_sim.synth import SynthConfig, cache

    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "cache"))
    monkeypatch.setattr(
        cache, "_default_config", lambda seed: SynthConfig(num_scenes=12, seed=seed)
    )
    out = tmp_path / "demo"
    assert main(["demo", "--quick", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"data set: {tmp_path / 'cache'}" in printed and "scenes 12" in printed
    assert "benchmark: " in printed and f"results in {out}/" in printed
    doc = json.loads((out / "results.json").read_text())
    assert doc["config"]["n_values"] == [1, 2, 3] and doc["config"]["workers"] == 2
    assert doc["summary"]["trials"] > 0
    for name in ("summary.md", "distance_to_n.png", "benchmark.rrd", "episodes.csv"):
        assert (out / name).stat().st_size > 0, name
