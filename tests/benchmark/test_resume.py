"""A resumable benchmark: the journal, --resume, outputs as a set, signals, orphans.

Real runs on the tiny synthetic set: a CLI subprocess is interrupted (kill -9, SIGTERM) after
its first journalled pair, then resumed, and the figures are compared with an uninterrupted
run's.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests.benchmark.run_helpers import (
    REPO,
    descendants,
    figures,
    journal_lines,
    small_args,
    small_config,
    start_cli,
    wait_for_journal,
    wait_gone,
)
from vsg_sim.benchmark import run_benchmark
from vsg_sim.benchmark.report import OUTPUT_FILES
from vsg_sim.cli.benchmark import main
from vsg_sim.data.fileio import OutputError
from vsg_sim.recording.reader import read_recording
from vsg_sim.runtime.journal import JournalError, JournalWriter, read_journal
from vsg_sim.runtime.run_folder import (
    JOURNAL,
    MANIFEST,
    RunFolder,
    read_manifest,
    run_dir_name,
    verify_outputs,
)

RUN_DIR = run_dir_name("benchmark")


@pytest.fixture(scope="module")
def reference(synthetic_root: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    """The uninterrupted run (in this process, one worker)."""
    out = tmp_path_factory.mktemp("reference")
    return run_benchmark(small_config(synthetic_root, out), progress=False), out


def _interrupted_copy(reference_out: Path, dest: Path, pairs: int) -> Path:
    """A folder holding an interrupted run: the reference journal's header and ``pairs`` pairs
    as the live journal, the last line cut half-way as a kill leaves it."""
    lines = (reference_out / JOURNAL).read_bytes().splitlines(keepends=True)
    (dest / RUN_DIR).mkdir(parents=True)
    partial = lines[pairs + 1][:40]  # a line without its newline
    (dest / RUN_DIR / JOURNAL).write_bytes(b"".join(lines[: pairs + 1]) + partial)
    return dest


def test_outputs_are_one_verified_set(reference: tuple[dict, Path]) -> None:
    doc, out = reference
    manifest = verify_outputs(out)
    assert set(manifest["files"]) == {
        "results.json",
        "episodes.csv",
        "summary.md",
        "distance_to_n.png",
        "benchmark.rrd",
        JOURNAL,
    }
    assert not (out / RUN_DIR).exists()  # a finished run leaves no live state
    assert not list(out.glob(".*.tmp"))
    journal = read_journal(out / JOURNAL)
    assert journal.header["run_id"] == manifest["run_id"]
    assert journal.header["config_hash"] == manifest["config_hash"]
    assert sorted(map(int, journal.records)) == sorted({e["pair"] for e in doc["episodes"]})
    assert doc["summary"]["run"]["pairs_resumed"] == 0
    assert doc["summary"]["run"]["workers"][0]["pid"] == os.getpid()


def test_verify_names_a_changed_file(reference: tuple[dict, Path], tmp_path: Path) -> None:
    copy = tmp_path / "copy"
    shutil.copytree(reference[1], copy)
    (copy / "summary.md").write_text("edited\n")
    with pytest.raises(OutputError, match=r"summary\.md: differs"):
        verify_outputs(copy)
    (copy / MANIFEST).unlink()
    with pytest.raises(OutputError, match="no complete run"):
        verify_outputs(copy)


def test_resume_of_a_hand_cut_journal_gives_the_same_figures(
    reference: tuple[dict, Path], synthetic_root: Path, tmp_path: Path
) -> None:
    doc, ref_out = reference
    out = _interrupted_copy(ref_out, tmp_path / "out", pairs=1)
    # stray temporaries of the dead run, and a half-written staging folder
    (out / ".results.json.x1y2z3.tmp").write_text("{")
    (out / RUN_DIR / "staging").mkdir()
    (out / RUN_DIR / "staging" / "results.json").write_text("{")
    config = small_config(synthetic_root, out)
    with pytest.raises(JournalError, match=r"holds an interrupted run \(1 of 4 pairs"):
        run_benchmark(config, progress=False)
    with pytest.raises(JournalError, match=r"differs in: seed \(0 -> 1\)"):
        run_benchmark(small_config(synthetic_root, out, seed=1), progress=False, resume=True)
    resumed = run_benchmark(config, progress=False, resume=True)
    assert figures(resumed) == figures(doc)
    assert resumed["summary"]["run"]["pairs_resumed"] == 1
    assert json.loads((out / "results.json").read_text())["episodes"] == resumed["episodes"]
    assert not list(out.glob(".*.tmp")) and not (out / RUN_DIR).exists()
    verify_outputs(out)
    # the trajectories the recording shows survive the journal, and the recordings agree
    traj = lambda path: {  # noqa: E731
        (e["pair"], e["planner"]): e["trajectory"]
        for r in read_journal(path).records.values()
        for e in r.result
    }
    assert traj(out / JOURNAL) == traj(ref_out / JOURNAL)
    assert any(traj(out / JOURNAL).values())
    a, b = read_recording(out / "benchmark.rrd"), read_recording(ref_out / "benchmark.rrd")
    assert (a.episodes, a.planners, a.objects_per_episode) == (
        b.episodes,
        b.planners,
        b.objects_per_episode,
    )
    assert a.curves.keys() == b.curves.keys()
    assert all(np.array_equal(a.curves[k], b.curves[k]) for k in a.curves)


def test_damaged_journal_restart_and_resume_of_a_finished_run(
    reference: tuple[dict, Path], synthetic_root: Path, tmp_path: Path
) -> None:
    doc, ref_out = reference
    out = _interrupted_copy(ref_out, tmp_path / "out", pairs=2)
    (out / RUN_DIR / JOURNAL).write_bytes(b"not json\n")
    for resume in (True, False):
        with pytest.raises(JournalError, match=r"journal.jsonl:1: not a JSON line.*--restart"):
            run_benchmark(small_config(synthetic_root, out), progress=False, resume=resume)
    one_pair = small_config(synthetic_root, out, split="test", max_pairs=1)
    restarted = run_benchmark(one_pair, progress=False, restart=True)
    assert restarted["summary"]["pairs"] == 1 and not (out / RUN_DIR).exists()
    assert verify_outputs(out)["files"].keys() >= {"results.json", JOURNAL}
    # a journal without a finished pair (the run died in its first pair) keeps nothing
    (out / RUN_DIR).mkdir()
    header = (out / JOURNAL).read_bytes().splitlines(keepends=True)[0]
    (out / RUN_DIR / JOURNAL).write_bytes(header)
    assert run_benchmark(one_pair, progress=False)["summary"]["pairs"] == 1
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(JournalError, match="nothing to resume"):
        run_benchmark(small_config(synthetic_root, empty), progress=False, resume=True)
    finished = tmp_path / "finished"
    shutil.copytree(ref_out, finished)
    again = run_benchmark(small_config(synthetic_root, finished), progress=False, resume=True)
    assert figures(again) == figures(doc) and again["summary"]["run"]["pairs_resumed"] == 4


def test_a_half_committed_set_is_rolled_forward(
    reference: tuple[dict, Path], synthetic_root: Path, tmp_path: Path
) -> None:
    """A run killed between the renames of its commit: the next opener finishes the commit."""
    _, ref_out = reference
    out = tmp_path / "out"
    out.mkdir()
    staging = out / RUN_DIR / "staging"
    staging.mkdir(parents=True)
    manifest = read_manifest(ref_out)
    assert manifest is not None
    for name in manifest["files"]:
        shutil.copy(ref_out / name, staging / name)
    (staging / MANIFEST).write_text(json.dumps(manifest))
    (out / "results.json").write_text("an older run's file")
    os.replace(staging / "summary.md", out / "summary.md")  # the commit got this far
    with RunFolder(out):
        pass
    assert verify_outputs(out)["run_id"] == manifest["run_id"]
    assert not (out / RUN_DIR).exists()


def test_one_run_per_folder(tmp_path: Path) -> None:
    with RunFolder(tmp_path), pytest.raises(OutputError, match="another benchmark run"):
        RunFolder(tmp_path).__enter__()


def test_journal_write_error_names_the_file(tmp_path: Path) -> None:
    """ENOSPC from the kernel (/dev/full) is an OutputError naming the journal."""
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full")
    link = tmp_path / JOURNAL
    link.symlink_to("/dev/full")
    writer = JournalWriter(link)
    with pytest.raises(OutputError, match=r"journal.jsonl: cannot write the journal \(No space"):
        writer.append({"job": 0})
    writer.close()


def test_kill_9_leaves_no_process_and_resume_matches(
    reference: tuple[dict, Path], synthetic_root: Path, tmp_path: Path
) -> None:
    """kill -9 of the main process after its first journalled pair: every worker dies with
    it, nothing half-written is left, and --resume gives the uninterrupted run's figures."""
    doc, _ = reference
    out = tmp_path / "out"
    proc = start_cli(small_args(synthetic_root, out, "--workers", "2"))
    wait_for_journal(proc, out, 2, timeout=240)
    children = descendants(proc.pid)
    assert len(children) >= 2  # the pool's workers (and multiprocessing's resource tracker)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(10)
    assert wait_gone(children, timeout=10) == []
    assert not (out / "results.json").exists() and not (out / MANIFEST).exists()
    assert main([*small_args(synthetic_root, out, "--resume")]) == 0
    resumed = json.loads((out / "results.json").read_text())
    assert figures(resumed) == figures(doc)
    assert resumed["summary"]["run"]["pairs_resumed"] >= 1
    verify_outputs(out)


@pytest.mark.slow
def test_sigterm_stops_workers_and_keeps_the_journal(synthetic_root: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = start_cli(small_args(synthetic_root, out, "--workers", "2"))
    wait_for_journal(proc, out, 2, timeout=240)
    children = descendants(proc.pid)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    stopped = time.monotonic() - t0
    assert proc.returncode == 143, err
    assert stopped < 10, f"took {stopped:.1f} s to stop"
    assert "interrupted by SIGTERM" in err and "--resume" in err
    assert "Traceback" not in err
    assert wait_gone(children, timeout=5) == []
    assert journal_lines(out) >= 2
    assert not (out / "results.json").exists()


@pytest.mark.slow
def test_sigint_in_process_run(synthetic_root: Path, tmp_path: Path) -> None:
    """Ctrl-C of a one-process run (the episode loop in the main process): exit 130."""
    out = tmp_path / "out"
    proc = start_cli(small_args(synthetic_root, out))
    wait_for_journal(proc, out, 2, timeout=240)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert "interrupted by SIGINT" in err and "Traceback" not in err
    assert read_journal(out / RUN_DIR / JOURNAL).records


FULL_DISK_SCRIPT = """
import contextlib, io, os, sys
from pathlib import Path
from vsg_sim.cli.benchmark import main

if __name__ == "__main__":
    data, out = Path(sys.argv[1]), Path(sys.argv[2])
    args = ["--data", str(data), "--out", str(out / "run"), "--split", "train",
            "--planners", "coverage,oracle", "--n", "1", "--max-pairs", "2"]
    st = os.statvfs(out)
    with open(out / "filler", "wb") as f:  # leave 120 kB: the journal fits, the outputs do not
        f.write(b"x" * (st.f_bavail * st.f_frsize - 120_000))
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = main(args)
    print("FIRST", rc, err.getvalue().strip().splitlines()[-1])
    print("LEFT", sorted(p.name for p in (out / "run").iterdir()))
    (out / "filler").unlink()
    print("RESUMED", main([*args, "--resume"]))
"""


@pytest.mark.slow
def test_full_disk_is_an_error_naming_the_file_then_resume(
    synthetic_root: Path, tmp_path: Path
) -> None:
    """A real full file system (a tmpfs in a user namespace): exit 2 with the file named, the
    journal kept; with room again, --resume finishes the run."""
    if shutil.which("unshare") is None:
        pytest.skip("no unshare")
    mnt = tmp_path / "small"
    mnt.mkdir()
    probe = subprocess.run(
        ["unshare", "-rm", "sh", "-c", f"mount -t tmpfs -o size=1m tmpfs {mnt}"],
        capture_output=True,
    )
    if probe.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs in a user namespace: {probe.stderr.decode().strip()}")
    script = tmp_path / "full.py"
    script.write_text(FULL_DISK_SCRIPT)
    cmd = (
        f"mount -t tmpfs -o size=8m tmpfs {mnt} && PYTHONPATH={REPO} "
        f"exec {sys.executable} {script} {synthetic_root} {mnt}"
    )
    res = subprocess.run(
        ["unshare", "-rm", "sh", "-c", cmd], capture_output=True, text=True, timeout=600
    )
    assert res.returncode == 0, res.stdout + res.stderr
    first = next(line for line in res.stdout.splitlines() if line.startswith("FIRST"))
    assert first.startswith("FIRST 2 error: "), first
    assert "No space left" in first or "not enough free space" in first, first
    assert any(f"staging/{name}: " in first for name in OUTPUT_FILES), first  # the file named
    assert "LEFT ['.benchmark-run']" in res.stdout  # no output of the failed run in place
    assert "RESUMED 0" in res.stdout
