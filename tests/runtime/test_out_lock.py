"""One run per output (issue 25 part 3): real processes racing for one folder, stale locks,
bad ``--out`` paths refused before any work by every command that writes one."""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from vsg_sim.cli.common import run_command
from vsg_sim.data.fileio import OutputError, OutputWarning
from vsg_sim.runtime import RunFolder
from vsg_sim.runtime.out_lock import (
    LOCK_FILE,
    LockHolder,
    OutputBusyError,
    hold_output,
    lock_path,
)

REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}

#: A process that waits for ``go``, then claims ``out`` (through RunFolder when asked, the
#: benchmark's way, else the bare helper), writes its own file into it and keeps it a while.
RACER = textwrap.dedent(
    """
    import os, sys, time
    from pathlib import Path
    from vsg_sim.runtime import RunFolder
    from vsg_sim.runtime.out_lock import OutputBusyError, hold_output
    out, go, use_run_folder = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3] == "1"
    print("ready", flush=True)
    while not go.exists():
        time.sleep(0.005)
    try:
        with RunFolder(out) if use_run_folder else hold_output(out):
            (out / f"writer-{os.getpid()}").write_text("mine")
            print("held", flush=True)
            time.sleep(1.5)
    except OutputBusyError as exc:
        print(f"busy {exc.holder.pid if exc.holder else '?'} | {exc}", flush=True)
    """
)

HOLDER = textwrap.dedent(
    """
    import sys
    from pathlib import Path
    from vsg_sim.runtime.out_lock import hold_output
    with hold_output(Path(sys.argv[1]), sys.argv[2]):
        print("held", flush=True)
        sys.stdin.read()  # until the test closes our stdin
    """
)


def start_holder(path: Path, kind: str = "folder") -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(path), kind],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == "held"
    return proc


def stop(proc: subprocess.Popen[str]) -> None:
    assert proc.stdin is not None
    proc.stdin.close()
    proc.wait(10)


def test_racing_processes_never_both_write(tmp_path: Path) -> None:
    out, go = tmp_path / "out", tmp_path / "go"
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", RACER, str(out), str(go), str(i % 2)],
            stdout=subprocess.PIPE,
            text=True,
            env=ENV,
        )
        for i in range(4)
    ]
    for p in procs:
        assert p.stdout is not None and p.stdout.readline().strip() == "ready"
    go.touch()  # all four claim the folder within milliseconds of each other
    lines = {p.pid: p.communicate(timeout=30)[0].strip() for p in procs}
    winners = [pid for pid, line in lines.items() if line == "held"]
    assert len(winners) == 1, lines
    assert [f.name for f in out.glob("writer-*")] == [f"writer-{winners[0]}"]
    for pid, line in lines.items():
        if pid != winners[0]:  # every loser names the winner, and its host
            assert line.startswith(f"busy {winners[0]} |"), line
            assert f"pid {winners[0]} on {socket.gethostname()}" in line
    assert not (out / LOCK_FILE).exists()  # the winner left no lock behind


def _write_stale_lock(lock: Path) -> int:
    """A lock file naming a process that has exited; returns its pid."""
    done = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    dead = int(done.stdout)
    holder = LockHolder(dead, socket.gethostname(), "2025-01-01T00:00:00+0000", "vsg-sim x")
    lock.parent.mkdir(parents=True, exist_ok=True)
    lock.write_text(json.dumps(holder.__dict__))
    return dead


def test_stale_lock_is_taken_over_with_a_warning(tmp_path: Path) -> None:
    dead = _write_stale_lock(tmp_path / LOCK_FILE)
    with pytest.warns(OutputWarning, match=rf"stale lock .*pid {dead} on"):
        with hold_output(tmp_path):
            record = LockHolder.parse((tmp_path / LOCK_FILE).read_text())
            assert record is not None and record.pid == os.getpid()
    assert not (tmp_path / LOCK_FILE).exists()


def test_cli_prints_the_takeover_as_one_warning_line(tmp_path: Path, capsys) -> None:
    out = tmp_path / "m.pt"
    dead = _write_stale_lock(lock_path(out, "file"))
    ran = []
    status = run_command(
        lambda a: ran.append(a.out) or 0, argparse.Namespace(out=out), "out", "file"
    )
    err = capsys.readouterr().err.splitlines()
    assert status == 0 and ran == [out]
    assert len(err) == 1 and err[0].startswith("warning: ") and f"pid {dead}" in err[0]


def test_holds_are_reentrant_in_a_process_and_a_job_twice_is_refused(tmp_path: Path) -> None:
    with hold_output(tmp_path), RunFolder(tmp_path, "experiments"):
        with RunFolder(tmp_path, "study-expected"):  # the tables and a study: one command
            assert (tmp_path / LOCK_FILE).exists()
        with pytest.raises(OutputError, match="another experiments run"):
            RunFolder(tmp_path, "experiments").__enter__()
        assert (tmp_path / LOCK_FILE).exists()
    assert not (tmp_path / LOCK_FILE).exists()


def test_library_refuses_a_folder_another_process_holds(tmp_path: Path) -> None:
    holder = start_holder(tmp_path)
    try:
        with pytest.raises(OutputBusyError, match=rf"pid {holder.pid} on ") as info:
            RunFolder(tmp_path).__enter__()
        assert info.value.holder is not None and info.value.holder.pid == holder.pid
    finally:
        stop(holder)
    with RunFolder(tmp_path):  # free again once the holder is gone
        pass


#: command line (after ``vsg-sim``) for an output ``OUT``; the output's kind
COMMANDS = [
    (["benchmark", "--quick", "--out", "OUT"], "folder"),
    (["experiments", "--quick", "--out", "OUT"], "folder"),
    (["train", "--out", "OUT"], "file"),
    (["rl", "train", "--timesteps", "64", "--out", "OUT"], "folder"),
    (["rl", "evaluate", "--episodes", "1", "--out", "OUT"], "folder"),
    (["rl", "seeds", "--seeds", "1", "--out", "OUT"], "folder"),
    (["data", "generate", "--scenes", "2", "--out", "OUT"], "tree"),
    (["demo", "--out", "OUT"], "folder"),
    (["review", "missing.rrd", "--png", "OUT"], "file"),
]


def _cli(argv: list[str], out: Path) -> list[str]:
    return [
        sys.executable,
        "-m",
        "vsg_sim.cli.main",
        *(str(out) if a == "OUT" else a for a in argv),
    ]


def test_every_command_refuses_an_output_a_live_run_holds(tmp_path: Path) -> None:
    """Each command, in a fresh process, against one holder: refused at once, naming it."""
    holders = {
        kind: start_holder(tmp_path / f"held-{kind}", kind) for kind in ("folder", "file", "tree")
    }
    try:
        for argv, kind in COMMANDS:
            t0 = time.perf_counter()
            done = subprocess.run(
                _cli(argv, tmp_path / f"held-{kind}"), capture_output=True, text=True, env=ENV
            )
            seconds = time.perf_counter() - t0
            err = done.stderr.strip().splitlines()
            assert done.returncode == 2, (argv, done.stderr)
            assert len(err) == 1 and err[0].startswith("error: "), (argv, err)
            assert f"pid {holders[kind].pid} on " in err[0], (argv, err)
            assert seconds < 5.0, (argv, seconds)  # interpreter start included; no work done
    finally:
        for h in holders.values():
            stop(h)
    assert not list(tmp_path.glob("held-folder/*.json"))  # nothing was written


def test_every_command_refuses_a_file_as_its_output_within_a_second(tmp_path: Path) -> None:
    afile = tmp_path / "afile"
    afile.write_text("x")
    for argv, kind in COMMANDS:
        out = afile if kind != "file" else afile / "m.pt"  # a file where a folder must be
        t0 = time.perf_counter()
        done = subprocess.run(_cli(argv, out), capture_output=True, text=True, env=ENV)
        seconds = time.perf_counter() - t0
        err = done.stderr.strip().splitlines()
        assert done.returncode == 2 and len(err) == 1, (argv, done.stderr)
        assert err[0] == f"error: {afile}: exists and is not a folder", (argv, err)
        assert seconds < 1.5, (argv, seconds)  # about 0.3 s of it starting Python


@pytest.mark.parametrize(
    "case", ["under a file", "read-only folder", "name too long", "a folder for a file"]
)
def test_bad_outputs_are_one_error_before_any_work(tmp_path: Path, case: str, capsys) -> None:
    kind = "folder"
    if case == "under a file":  # what a read-only HOME looks like to a root user
        (tmp_path / "f").write_text("x")
        out, expect = tmp_path / "f" / "sub" / "out", "cannot create output folder (Not a direc"
    elif case == "read-only folder":
        if os.geteuid() == 0:
            pytest.skip("root ignores permissions (the 'under a file' case emulates it)")
        (tmp_path / "ro").mkdir(mode=0o555)
        out, expect = tmp_path / "ro" / "out", "cannot create output folder (Permission denied)"
    elif case == "name too long":
        out, expect = tmp_path / ("x" * 300), "(File name too long)"
    else:
        kind, out, expect = "file", tmp_path, "is a folder; give a file path"
    ran: list[object] = []
    t0 = time.perf_counter()
    status = run_command(lambda a: ran.append(a) or 0, argparse.Namespace(out=out), "out", kind)  # type: ignore[arg-type]
    assert time.perf_counter() - t0 < 1.0
    err = capsys.readouterr().err.splitlines()
    assert status == 2 and not ran  # the command never started
    assert len(err) == 1 and err[0].startswith("error: ") and expect in err[0], err
