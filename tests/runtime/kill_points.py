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

REPO = Path(__file__).resolve().parents[2]

_SCRIPT = r"""
import importlib, os, signal, sys
target, nth, when, entry = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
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
            os.kill(os.getpid(), signal.SIGKILL)
        result = original(*args, **kwargs)
        if calls[0] == nth and when == "after":
            os.kill(os.getpid(), signal.SIGKILL)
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


def _env() -> dict[str, str]:
    return {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
    }


def run_killed(
    entry: str, args: list[str], point: KillPoint, timeout: float = 120
) -> subprocess.CompletedProcess[str]:
    """Run ``entry`` (``module:main``) with ``args`` until ``point`` kills it; asserts that it
    died of SIGKILL (not that it finished before the point)."""
    cmd = [sys.executable, "-c", _SCRIPT, point.target, str(point.nth), point.when, entry, *args]
    res = subprocess.run(
        cmd, cwd=REPO, env=_env(), capture_output=True, text=True, timeout=timeout,
        start_new_session=True,
    )  # fmt: skip
    assert res.returncode == -signal.SIGKILL, (point, res.returncode, res.stderr[-2000:])
    return res


def run_cli(entry: str, args: list[str], timeout: float = 120) -> subprocess.CompletedProcess[str]:
    """Run ``entry`` with ``args`` in a subprocess, uninterrupted (the ``-c`` wrapper with a
    point never reached, so both runs share one interpreter set-up)."""
    cmd = [sys.executable, "-c", _SCRIPT, "-", "0", "after", entry, *args]
    return subprocess.run(
        cmd, cwd=REPO, env=_env(), capture_output=True, text=True, timeout=timeout,
        start_new_session=True,
    )  # fmt: skip
