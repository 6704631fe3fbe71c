"""A file write in a child process that cannot hang its caller: full disk, timeouts.

Some writers block for ever when the disk fills up (the Rerun file sink retries its flush
until the device has room, also at interpreter exit). :func:`write_in_child` runs such a writer
in a spawned child process and watches it: the child's own error comes back as a
:class:`GuardedWriteError` (an :class:`~vsg_sim.data.fileio.OutputError`) naming the file; a disk that stays full
(free space under :data:`FULL_BYTES` and the partial file no longer growing) while the child
still runs, or a write that exceeds its time limit, kills the child and raises. Before that,
:func:`check_free_space` refuses to start a write that cannot fit.
"""

from __future__ import annotations

import errno
import multiprocessing
import os
import shutil
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from vsg_sim.data.fileio import OutputError
from vsg_sim.runtime.workers import init_worker_process

#: Free bytes under which a file system counts as full.
FULL_BYTES = 1 << 20
#: Seconds a full disk and a file that stopped growing are tolerated before the child is killed.
FULL_GRACE_S = 2.0


class GuardedWriteError(OutputError):
    """The guarded write failed (the message names the file); ``errno`` is ENOSPC when full."""

    def __init__(self, code: int, message: str) -> None:
        super().__init__(message)
        self.errno = code


def check_free_space(path: Path, needed_bytes: int) -> None:
    """Raise :class:`GuardedWriteError` (ENOSPC) if ``path``'s file system lacks the room."""
    free = shutil.disk_usage(path.parent).free
    if free < needed_bytes:
        raise GuardedWriteError(
            errno.ENOSPC,
            f"{path}: not enough free space to write it (about {needed_bytes / 1e6:.1f} MB "
            f"needed, {free / 1e6:.1f} MB free)",
        )


def _child(conn: Any, parent_pid: int) -> None:
    init_worker_process(parent_pid)
    try:
        fn, args = conn.recv()
        fn(*args)
        conn.send(None)
    except BaseException as exc:  # everything goes back to the parent as text
        code = exc.errno if isinstance(exc, OSError) else None
        try:
            conn.send((type(exc).__name__, str(exc), code))
        except OSError:
            pass
    finally:
        conn.close()
    os._exit(0)  # skip atexit flushes, which are what hang on a full disk


def _send(conn: Any, payload: Any) -> None:
    try:
        conn.send(payload)
    except OSError:  # the child died first; the watchdog reports it
        pass


def _partial_bytes(path: Path) -> int:
    """Bytes written so far: the target and its temporary siblings (``.name.*.tmp``)."""
    total = 0
    for p in [path, *path.parent.glob(f".{path.name}.*")]:
        try:
            total += p.stat().st_size
        except OSError:
            pass
    return total


def write_in_child(
    fn: Callable[..., Any],
    args: tuple[Any, ...],
    path: Path,
    timeout_s: float = 600.0,
    poll_s: float = 0.25,
) -> None:
    """``fn(*args)`` (which writes ``path``) in a spawned child, never hanging the caller.

    Raises:
        GuardedWriteError: the child failed (its message), the disk stayed full, the write
            timed out, or the child died; the message names ``path``. Temporary siblings of
            ``path`` left by a killed child are removed.
    """
    path = Path(path)
    ctx = multiprocessing.get_context("spawn")
    parent_conn, child_conn = ctx.Pipe()
    proc = ctx.Process(target=_child, args=(child_conn, os.getpid()), daemon=True)
    proc.start()
    child_conn.close()
    # the payload can be large: a thread sends it, so a child that never reads cannot block us
    sender = threading.Thread(target=_send, args=(parent_conn, (fn, args)), daemon=True)
    sender.start()
    t0 = time.monotonic()
    full_since: float | None = None
    last_size = -1
    failure: GuardedWriteError | None = None
    message: Any = "none"
    try:
        while True:
            if parent_conn.poll(poll_s):
                try:
                    message = parent_conn.recv()
                except EOFError:
                    message = "died"
                break
            if not proc.is_alive():
                message = "died"
                break
            now = time.monotonic()
            size = _partial_bytes(path)
            if shutil.disk_usage(path.parent).free < FULL_BYTES and size == last_size:
                full_since = full_since or now
                if now - full_since > FULL_GRACE_S:
                    failure = GuardedWriteError(
                        errno.ENOSPC, f"{path}: no space left on device (the write stalled)"
                    )
                    break
            else:
                full_since = None
            last_size = size
            if now - t0 > timeout_s:
                failure = GuardedWriteError(
                    errno.ETIMEDOUT, f"{path}: writing it did not finish in {timeout_s:.0f} s"
                )
                break
    finally:
        if proc.is_alive():
            proc.join(2.0 if failure is None else 0.0)
        if proc.is_alive():
            proc.kill()
            proc.join(5.0)
        parent_conn.close()
    if failure is None and message is not None:
        if message == "died":
            failure = GuardedWriteError(
                errno.EIO, f"{path}: the writer process died (exit code {proc.exitcode})"
            )
        else:
            name, text, code = message
            if code == errno.ENOSPC or "No space left" in text:
                failure = GuardedWriteError(errno.ENOSPC, f"{path}: no space left on device")
            else:
                failure = GuardedWriteError(code or errno.EIO, f"{path}: {name}: {text}")
    if failure is not None:
        for p in path.parent.glob(f".{path.name}.*.tmp"):
            p.unlink(missing_ok=True)
        raise failure
