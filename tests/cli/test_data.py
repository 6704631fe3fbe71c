"""Smoke tests of ``python -m vsg_sim.data`` on the tiny folder."""

import json
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import pytest

from tests.data.test_reader_refusals import CASES, copy_tiny, edit_json
from vsg_sim.cli.common import BROKEN_PIPE_STATUS
from vsg_sim.cli.data import main


def test_stats_json(tiny_root: Path, capsys) -> None:
    assert main(["stats", str(tiny_root), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["scenes"] == 2 and stats["scans"] == 5
    assert stats["reference_rescan_pairs"]["n"] == 27
    assert stats["per_class"]["chair"]["moved"] == 1.0
    assert stats["added_objects"] == 1


def test_stats_table_and_rules(tiny_root: Path, capsys) -> None:
    assert main(["stats", str(tiny_root), "--position-rule", "annotated"]) == 0
    out = capsys.readouterr().out
    assert "reference->rescan pairs" in out and "chair" in out


def test_labels_json(tiny_root: Path, capsys) -> None:
    assert main(["labels", str(tiny_root), "--from", "scan-a1", "--to", "scan-a2", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    by_id = {o["id"]: o for o in doc["objects"]}
    assert by_id[4]["labels"]["position"] and not by_id[3]["labels"]["position"]
    assert by_id[6]["labels"]["instance"] and not by_id[6]["mask"]["position"]


def test_validate(tiny_root: Path, capsys) -> None:
    assert main(["validate", str(tiny_root)]) == 0
    assert "2 scenes, 5 scans" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["labels", "{tiny}", "--from", "scan-a1", "--to", "nope"], "no scan 'nope'"),
        (["labels", "{tiny}", "--from", "nope", "--to", "scan-a1"], "no scan 'nope'"),
        (["stats", "/nonexistent/dir"], "not found"),
        (["stats", "{tiny}", "--epsilon", "-1"], "epsilon"),
        # the short-form test rescan has no transform, so centroids cannot be compared
        (["stats", "{tiny}", "--position-rule", "centroid"], "scan-t1 has no transform"),
    ],
)
def test_expected_errors_exit_2(tiny_root: Path, capsys, argv, message) -> None:
    argv = [a.replace("{tiny}", str(tiny_root)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]
    assert last.startswith("error:") and message in last


def test_no_traceback_from_the_command_line(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "vsg_sim.data", "validate", str(tmp_path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and "3RScan.json: file not found" in proc.stderr


def test_generate_then_stats(tmp_path: Path, capsys) -> None:
    out = tmp_path / "synthetic"
    assert main(["generate", "--out", str(out), "--scenes", "6", "--seed", "3"]) == 0
    assert (out / "3RScan.json").exists() and (out / "synthetic_ground_truth.json").exists()
    assert main(["generate", "--out", str(out), "--scenes", "6"]) == 2  # exists, no --overwrite
    assert "already exists" in capsys.readouterr().err
    assert main(["stats", str(out), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["scenes"] == 6
    assert main(["generate", "--out", str(tmp_path / "bad"), "--scenes", "0"]) == 2
    assert "num_scenes" in capsys.readouterr().err


def test_generate_small_scenes(tmp_path: Path, capsys) -> None:
    """--objects-per-scan / --max-objects make a small-scene set (where the exact Bayes-optimal
    DP runs); an inconsistent pair is one error naming both flags, and nothing is written."""
    from vsg_sim.data.reader import load_dataset

    out = tmp_path / "small"
    argv = ["generate", "--out", str(out), "--scenes", "6", "--seed", "3"]
    assert main([*argv, "--objects-per-scan", "12", "--max-objects", "16"]) == 0
    assert max(len(scan.objects.instance_ids) for s in load_dataset(out) for scan in s.scans) <= 16
    bad = tmp_path / "bad"
    assert main(["generate", "--out", str(bad), "--max-objects", "20"]) == 2
    err = capsys.readouterr().err
    assert "--objects-per-scan 32.3" in err and "--max-objects 20" in err and not bad.exists()


# ---------------------------------------------------------------------------------------------
# Issue 15: every refused input is one "error:" line and exit status 2, never a traceback
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("file", "edit", "message"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_every_refused_case_exits_2_with_one_line(
    tiny_root: Path, tmp_path: Path, capsys, file, edit, message
) -> None:
    root = copy_tiny(tiny_root, tmp_path)
    edit_json(root / file, edit)
    assert main(["validate", str(root)]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]  # after the progress bar
    assert err.startswith("error: ") and re.search(message, err)


def run_cli(
    *argv: str, prefix: Sequence[str] = (), timeout: float = 120
) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*prefix, sys.executable, "-m", "vsg_sim.data", *argv],
        capture_output=True,
        text=True,
        check=False,
        timeout=timeout,  # a hang fails the test instead of blocking the suite
    )


def assert_one_line_error(proc: subprocess.CompletedProcess, message: str) -> None:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("error: ") and re.search(message, last), last


def test_process_level_refusals_without_traceback(tiny_root: Path, tmp_path: Path) -> None:
    """In a real process: deep nesting, an infinite id, a FIFO (must not hang), a folder."""
    deep = copy_tiny(tiny_root, tmp_path / "deep")
    (deep / "3RScan.json").write_text("[" * 100_000 + "]" * 100_000)
    assert_one_line_error(run_cli("validate", str(deep)), r"3RScan.json: JSON nested too deeply")

    inf = copy_tiny(tiny_root, tmp_path / "inf")
    edit_json(inf / "3DSSG/objects.json", lambda d: d["scans"][0]["objects"][0].update(id=1e999))
    assert_one_line_error(
        run_cli("stats", str(inf)), r"objects\[0\]: expected an integer id, got inf"
    )

    fifo = copy_tiny(tiny_root, tmp_path / "fifo")
    (fifo / "ref-t" / "semseg.v2.json").unlink()
    os.mkfifo(fifo / "ref-t" / "semseg.v2.json")
    assert_one_line_error(
        run_cli("validate", str(fifo), timeout=60), r"not a regular file \(a FIFO\)"
    )


def test_unreadable_scan_folder(tiny_root: Path, tmp_path: Path) -> None:
    """PermissionError becomes one line. Root ignores file modes, so as root the command runs
    without the capabilities that let it (setpriv drops CAP_DAC_OVERRIDE / _READ_SEARCH)."""
    prefix: list[str] = []
    if os.geteuid() == 0:
        if shutil.which("setpriv") is None:
            pytest.skip("running as root without setpriv: file modes are not enforced")
        prefix = ["setpriv", "--bounding-set", "-dac_override,-dac_read_search"]
    root = copy_tiny(tiny_root, tmp_path)
    locked = root / "scan-a2"
    locked.chmod(0)
    try:
        proc = run_cli("validate", str(root), prefix=prefix)
    finally:
        locked.chmod(0o755)
    assert_one_line_error(proc, r"scan-a2/semseg.v2.json: permission denied")


def test_closed_pipe_ends_quietly(tiny_root: Path) -> None:
    """``stats | head``: the reader closes the pipe before the table is written."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "vsg_sim.data", "stats", str(tiny_root)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # as `head` does once it has its lines
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == BROKEN_PIPE_STATUS
    assert "Traceback" not in err and "BrokenPipeError" not in err


def test_generate_visit_sequences(tmp_path: Path, capsys) -> None:
    """--visits writes T chained rescans per reference with visits.json; a refused sequence
    knob names its flag, and nothing is written."""
    from vsg_sim.data.visits import read_visit_times

    out = tmp_path / "seq"
    argv = ["generate", "--out", str(out), "--scenes", "4", "--seed", "2", "--visits"]
    assert main(argv) == 0  # the flag alone: the default number of visits
    assert "5 visits each" in capsys.readouterr().out
    times = read_visit_times(out)
    assert times is not None and all(len(d) == 6 for d in times.days.values())
    bad = tmp_path / "bad"
    assert main(["generate", "--out", str(bad), "--visits", "21"]) == 2
    assert "--visits" in capsys.readouterr().err and not bad.exists()
    assert main(["generate", "--out", str(bad), "--visits", "2", "--tidy-factor", "0.5"]) == 2
    assert "--tidy-factor" in capsys.readouterr().err and not bad.exists()
