"""One run per output: every command that writes an ``--out`` holds it through :func:`hold_output`.

The helper checks the path before any work (a folder that can be created and written, not a
file; a file path whose folder can be; otherwise an :class:`~vsg_sim.data.fileio.OutputError`
naming it) and then takes a lock for the run's whole life:

* ``kind="folder"`` (the benchmark, the paper's tables, RL training ...): ``OUT/.vsg_sim.lock``;
* ``kind="file"`` / ``kind="tree"`` (a checkpoint; a data set folder written whole at the end):
  ``PARENT/.NAME.lock`` beside the target (``"file"`` also refuses an existing folder there).

The lock file is ``flock``'ed (the kernel frees it when its holder dies, even after ``kill
-9``) and holds the holder's pid, host, start time and command, so a second run is refused at
once naming them (:class:`OutputBusyError`). A lock file left by a dead run (the flock is free,
the file is still there) is taken over with an :class:`~vsg_sim.data.fileio.OutputWarning`
naming the dead pid. On a file system without ``flock`` (some network mounts) the recorded pid
decides: a live process on this host holds the output, anything else is stale.

Holds are re-entrant within one process (the command line claims ``--out`` first, the job's
:class:`~vsg_sim.runtime.run_folder.RunFolder` claims it again inside): the lock is released,
and its file removed, when the outermost hold ends. The descriptor is close-on-exec, so
spawned workers never inherit the lock.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import socket
import sys
import threading
import time
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

from vsg_sim.data.fileio import OutputError, OutputWarning, check_writable_dir

#: The lock file inside an output folder.
LOCK_FILE = ".vsg_sim.lock"
OutputKind = Literal["folder", "file", "tree"]

__all__ = [
    "LOCK_FILE",
    "LockHolder",
    "OutputBusyError",
    "busy_message",
    "check_output_path",
    "hold_output",
    "live_holder",
    "lock_path",
]


@dataclass(frozen=True)
class LockHolder:
    """Who holds an output: what its lock file records."""

    pid: int
    host: str
    started: str  # ISO 8601, local time
    command: str

    @classmethod
    def me(cls) -> LockHolder:
        command = " ".join(Path(sys.argv[0]).name if i == 0 else a for i, a in enumerate(sys.argv))
        return cls(
            os.getpid(), socket.gethostname(), time.strftime("%Y-%m-%dT%H:%M:%S%z"), command[:300]
        )

    @classmethod
    def parse(cls, text: str) -> LockHolder | None:
        """The holder recorded in ``text`` (``None`` for an empty or unreadable record)."""
        try:
            d = json.loads(text)
            return cls(int(d["pid"]), str(d["host"]), str(d["started"]), str(d["command"]))
        except (ValueError, KeyError, TypeError):
            return None

    def describe(self) -> str:
        return f"pid {self.pid} on {self.host}, started {self.started}: {self.command}"

    def alive_here(self) -> bool:
        """Whether the holder is a live process on this host."""
        if self.host != socket.gethostname():
            return False
        try:
            os.kill(self.pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:  # another user's live process
            return True
        return True


class OutputBusyError(OutputError):
    """Another live run holds the output; ``holder`` says which (``None`` if unreadable)."""

    def __init__(self, message: str, holder: LockHolder | None) -> None:
        super().__init__(message)
        self.holder = holder


def lock_path(path: Path, kind: OutputKind = "folder") -> Path:
    """The lock file of output ``path``: inside a folder, beside a file or tree."""
    path = Path(path)
    return path / LOCK_FILE if kind == "folder" else path.parent / f".{path.name}.lock"


def check_output_path(path: Path, kind: OutputKind = "folder") -> Path:
    """Check (and create) what ``path`` needs before any work; returns ``path``.

    Raises:
        OutputError: an invalid path, an existing file where a folder is needed (or a folder
            where a file is), or a folder that cannot be created or written; the message names
            the path.
    """
    path = Path(path)
    text = str(path)
    if not text or "\0" in text:
        raise OutputError(f"{text!r}: not a valid output path")
    try:
        if kind == "file" and path.is_dir():
            raise OutputError(f"{path}: is a folder; give a file path")
        if kind == "tree" and path.exists() and not path.is_dir():
            raise OutputError(f"{path}: exists and is not a folder")
    except OSError as exc:
        if isinstance(exc, OutputError):
            raise
        raise OutputError(f"{path}: not a valid output path ({exc.strerror})") from None
    check_writable_dir(path if kind == "folder" else path.parent)
    return path


# lock file (resolved) -> [descriptor, hold count]; one lock per output and process
_HELD: dict[str, list[int]] = {}
_HELD_MUTEX = threading.Lock()


@contextmanager
def hold_output(path: Path, kind: OutputKind = "folder") -> Iterator[Path]:
    """Check ``path`` (:func:`check_output_path`) and hold its lock while the block runs.

    Raises:
        OutputBusyError: a live run (another process) holds it; the message names its pid,
            host, start time and command.
        OutputError: the path is invalid or not writable.
    """
    path = check_output_path(Path(path), kind)
    lock = lock_path(path, kind)
    key = os.path.realpath(lock)
    with _HELD_MUTEX:
        if key in _HELD:
            _HELD[key][1] += 1
        else:
            _HELD[key] = [_acquire(path, lock), 1]
    try:
        yield path
    finally:
        with _HELD_MUTEX:
            entry = _HELD[key]
            entry[1] -= 1
            if entry[1] == 0:
                del _HELD[key]
                # unlink while still holding the flock: a waiter that opened this inode sees
                # it is gone (the inode check in _acquire) and creates a fresh file
                Path(lock).unlink(missing_ok=True)
                os.close(entry[0])


def _acquire(path: Path, lock: Path) -> int:
    """The descriptor of ``lock``, flock'ed and holding this process's record."""
    me = LockHolder.me()
    for _ in range(20):  # only a holder releasing at this very moment makes us go round
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError as exc:
            raise OutputError(f"{path}: output is not writable ({exc.strerror})") from None
        try:
            locked = _try_flock(fd)
            for _ in range(3):  # a peek (live_holder) holds a shared lock for microseconds
                if locked is not False:
                    break
                time.sleep(0.02)
                locked = _try_flock(fd)
            if locked is False:
                holder = LockHolder.parse(_read(fd))
                raise OutputBusyError(busy_message(path, holder), holder)
            try:
                same = os.fstat(fd).st_ino == os.stat(lock).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # the holder released and removed it after our open: go again
                os.close(fd)
                continue
            old = LockHolder.parse(_read(fd))
            if locked is None and old is not None and old.pid != me.pid and old.alive_here():
                raise OutputBusyError(busy_message(path, old), old)  # no flock: trust the pid
            if old is not None and old.pid != me.pid:
                warnings.warn(
                    f"{path}: taking over the stale lock of a run that is gone ({old.describe()})",
                    OutputWarning,
                    stacklevel=4,
                )
            os.ftruncate(fd, 0)
            os.pwrite(fd, (json.dumps(asdict(me)) + "\n").encode(), 0)
            return fd
        except BaseException:
            try:
                os.close(fd)
            except OSError:
                pass
            raise
    raise OutputError(f"{path}: could not take its lock {lock.name} (it keeps changing)")


def live_holder(path: Path, kind: OutputKind = "folder") -> LockHolder | None:
    """The live run holding output ``path`` (``None`` if none; never takes the lock)."""
    try:
        fd = os.open(lock_path(path, kind), os.O_RDONLY | os.O_CLOEXEC)
    except OSError:
        return None
    try:
        if _try_flock(fd, fcntl.LOCK_SH) is not False:
            return None
        return LockHolder.parse(_read(fd)) or LockHolder(-1, "?", "?", "unreadable lock file")
    finally:
        os.close(fd)  # also drops the shared flock, if it was taken


def _try_flock(fd: int, mode: int = fcntl.LOCK_EX) -> bool | None:
    """``True`` locked, ``False`` held by another, ``None`` the file system has no flock."""
    try:
        fcntl.flock(fd, mode | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError as exc:
        if exc.errno in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL):
            return None
        raise
    return True


def _read(fd: int) -> str:
    return os.pread(fd, 4096, 0).decode(errors="replace")


def busy_message(path: Path, holder: LockHolder | None) -> str:
    who = holder.describe() if holder is not None else "its lock file is unreadable"
    return (
        f"{path}: another run is writing to it ({who}); wait for it to end or choose another output"
    )
