"""A test-only kill: a real CLI subprocess that SIGKILLs itself at a chosen point of its run.

:func:`run_killed` starts ``python -c SCRIPT`` in a new session: the script wraps one function
(``module:qualname``, e.g. ``vsg_sim.runtime.journal:JournalWriter.append``) so that its Nth
call sends SIGKILL to the process, ``before`` the call runs or ``after`` it returned, then runs
the command line (``module:main`` with ``args``). The kill is the kernel's ``kill -9``: no
handler, no ``finally``, no flush; the point is exact (a poll of the output folder from outside
could miss a point that lasts milliseconds). :func:`run_cli` runs the same command uninterrupted
in a subprocess.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]

_SCRIPT = r"""
import importlib, os, signal, sys
target, nth, when, entry = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
when, _, signum = when.partition(":")
signum = int(signum or signal.SIGKILL)
if target != "-":
    mod_name, qual = target.split(":")
    owner = importlib.import_module(mod_name)
    *path, name = qual.split(".")
    for part in path:
        owner = getattr(owner, part)
    original = getattr(owner, name)
    calls = [0]

    def wrapped(*args, **kwargs):
        calls[0] += 1
        if calls[0] == nth and when == "before":
            os.kill(os.getpid(), signum)
        result = original(*args, **kwargs)
        if calls[0] == nth and when == "after":
            os.kill(os.getpid(), signum)
        return result

    setattr(owner, name, wrapped)
mod, fn = entry.split(":")
sys.exit(getattr(importlib.import_module(mod), fn)(sys.argv[5:]))
"""


@dataclass(frozen=True)
class KillPoint:
    """Where the run dies: the ``nth`` call of ``target``, ``before`` it or ``after`` it."""

    target: str
    nth: int
    when: str = "after"
    signum: int = signal.SIGKILL  #: SIGTERM / SIGINT: the run's clean stop instead

    def __str__(self) -> str:
        module, name = self.target.split(":")
        return f"{self.when}-{module.rsplit('.', 1)[-1]}.{name}-{self.nth}"


#: The points of every journalled job (:func:`vsg_sim.runtime.run_journalled`): after the
#: header line (no task finished), after the first task's line, and at the commit point (the
#: staged manifest written, nothing renamed into ``OUT`` yet).
JOURNAL_POINTS = (
    KillPoint("vsg_sim.runtime.journal:JournalWriter.append", 1, "after"),
    KillPoint("vsg_sim.runtime.journal:JournalWriter.append", 2, "after"),
    KillPoint("vsg_sim.runtime.run_folder:roll_forward", 1, "before"),
)


def first_by_default(points: tuple[KillPoint, ...]) -> list[Any]:
    """``points`` for a parametrised kill test: the first runs in ``make test``, the others
    are marked ``slow`` (``make test-slow``), which keeps the default run under its budget
    while every point stays tested."""
    import pytest

    return [points[0], *(pytest.param(p, marks=pytest.mark.slow, id=str(p)) for p in points[1:])]


def _env(extra: dict[str, str] | None = None) -> dict[str, str]:
    return {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
        **(extra or {}),
    }


def run_killed(
    entry: str,
    args: list[str],
    point: KillPoint,
    timeout: float = 120,
    env: dict[str, str] | None = None,
) -> subprocess.CompletedProcess[str]:
    """Run ``entry`` (``module:main``) with ``args`` (and ``env`` added to the environment)
    until ``point`` kills it; asserts that it died of SIGKILL (not that it finished before).
    With another ``point.signum`` the run handles the signal: its exit status is returned."""
    when = f"{point.when}:{point.signum}"
    cmd = [sys.executable, "-c", _SCRIPT, point.target, str(point.nth), when, entry, *args]
    res = subprocess.run(
        cmd, cwd=REPO, env=_env(env), capture_output=True, text=True, timeout=timeout,
        start_new_session=True,
    )  # fmt: skip
    if point.signum == signal.SIGKILL:
        assert res.returncode == -signal.SIGKILL, (point, res.returncode, res.stderr[-2000:])
    return res


def run_cli(
    entry: str, args: list[str], timeout: float = 120, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    """Run ``entry`` with ``args`` in a subprocess, uninterrupted (the ``-c`` wrapper with no
    kill point, so both runs share one interpreter set-up)."""
    cmd = [sys.executable, "-c", _SCRIPT, "-", "0", "after", entry, *args]
    return subprocess.run(
        cmd, cwd=REPO, env=_env(env), capture_output=True, text=True, timeout=timeout,
        start_new_session=True,
    )  # fmt: skip


#: Run in a user namespace with a small tmpfs at ``MNT``: fill it to leave ``ROOM`` bytes, run
#: the command (it must fail with a full disk), free the space, ``--resume``, then run it
#: again uninterrupted into another folder; prints what happened, line by line.
FULL_DISK_SCRIPT = r"""
import contextlib, importlib, io, json, os, sys
from pathlib import Path

entry, mnt, room = sys.argv[1], Path(sys.argv[2]), int(sys.argv[3])
args = json.loads(sys.argv[4])  # with {OUT} for the output
mod, fn = entry.split(":")
main = getattr(importlib.import_module(mod), fn)
run = lambda out, *extra: main([a.replace("{OUT}", str(mnt / out)) for a in args] + list(extra))
st = os.statvfs(mnt)
with open(mnt / "filler", "wb") as f:
    f.write(b"x" * (st.f_bavail * st.f_frsize - room))
err = io.StringIO()
with contextlib.redirect_stderr(err):
    rc = run("run")
print("FIRST", rc, (err.getvalue().strip().splitlines() or [""])[-1])
print("LEFT", sorted(p.name for p in mnt.rglob("*") if p.is_file() and p.name != "filler"))
(mnt / "filler").unlink()
print("RESUMED", run("run", "--resume"))
print("REFERENCE", run("ref"))
"""


def run_full_disk(
    entry: str, args: list[str], size_mb: int, room: int, mnt: Path, check: str
) -> str:
    """Run :data:`FULL_DISK_SCRIPT` on a ``size_mb`` tmpfs at ``mnt`` (``args`` with
    ``{OUT}``); then ``check`` (Python, with ``mnt``) is run in the same namespace, so that
    it can compare ``mnt/run`` with ``mnt/ref``. Returns stdout; skips where a user
    namespace cannot mount a tmpfs."""
    import json
    import shutil

    import pytest

    if shutil.which("unshare") is None:
        pytest.skip("no unshare")
    mnt.mkdir(parents=True, exist_ok=True)
    probe = subprocess.run(
        ["unshare", "-rm", "sh", "-c", f"mount -t tmpfs -o size=1m tmpfs {mnt}"],
        capture_output=True,
    )
    if probe.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs in a user namespace: {probe.stderr.decode().strip()}")
    script, checker = mnt.parent / "full_disk.py", mnt.parent / "check.py"
    script.write_text(FULL_DISK_SCRIPT)
    checker.write_text(check)
    py = f"PYTHONPATH={REPO} {sys.executable}"
    cmd = (
        f"mount -t tmpfs -o size={size_mb}m tmpfs {mnt} && "
        f"{py} {script} {entry} {mnt} {room} '{json.dumps(args)}' && {py} {checker} {mnt}"
    )
    res = subprocess.run(
        ["unshare", "-rm", "sh", "-c", cmd], capture_output=True, text=True, timeout=600
    )
    assert res.returncode == 0, res.stdout + res.stderr[-3000:]
    return res.stdout


def without_keys(obj: Any, keys: tuple[str, ...]) -> Any:
    """``obj`` (nested dicts / lists, e.g. a results JSON) with every entry named in ``keys``
    left out at any depth: what a resumed run may differ in (timings, the command)."""
    if isinstance(obj, dict):
        return {k: without_keys(v, keys) for k, v in obj.items() if k not in keys}
    if isinstance(obj, list):
        return [without_keys(v, keys) for v in obj]
    return obj
