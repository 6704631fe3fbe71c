"""A watcher process that kills this process's descendants if this process dies.

Pool workers die with their parent by themselves (:func:`~vsg_sim.runtime.workers.
die_with_parent`); processes that third-party code starts cannot be changed that way. A local
Ray instance is the case here: after ``kill -9`` of the driver, Ray's raylet and GCS follow it
at once, but its dashboard and runtime-env agents linger for a minute or more (they try to
report to the dead GCS before exiting). :func:`reap_descendants_on_death` starts a small
detached watcher (``python -m vsg_sim.runtime.reaper PID``, its own session, so it outlives a
kill of its parent) that snapshots the descendants of ``PID`` every ``poll_s`` seconds and,
once ``PID`` is gone, sends SIGKILL to every process of the last snapshot that is still the
same process (pid and start time). When the block ends normally the watcher is stopped.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager

POLL_S = 0.5


@contextmanager
def reap_descendants_on_death(poll_s: float = POLL_S) -> Iterator[subprocess.Popen[bytes]]:
    """While the block runs, a watcher kills this process's descendants if it dies."""
    watcher = subprocess.Popen(
        [sys.executable, "-m", "vsg_sim.runtime.reaper", str(os.getpid()), str(poll_s)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        yield watcher
    finally:
        watcher.terminate()
        try:
            watcher.wait(5)
        except subprocess.TimeoutExpired:
            watcher.kill()
            watcher.wait(5)


def watch(pid: int, poll_s: float = POLL_S) -> None:
    """Snapshot ``pid``'s descendants until ``pid`` ends, then kill what is left of them."""
    import psutil

    try:
        parent = psutil.Process(pid)
    except psutil.NoSuchProcess:
        return
    snapshot: dict[int, float] = {}
    while True:
        try:
            if parent.status() == psutil.STATUS_ZOMBIE:
                break
            kids = parent.children(recursive=True)
        except psutil.NoSuchProcess:
            break
        for p in kids:
            if p.pid == os.getpid():
                continue
            try:
                snapshot.setdefault(p.pid, p.create_time())
            except psutil.NoSuchProcess:
                pass
        time.sleep(poll_s)
    for child_pid, created in snapshot.items():
        try:
            p = psutil.Process(child_pid)
            if p.create_time() == created:  # not a new process that reused the pid
                p.kill()
        except psutil.NoSuchProcess:
            pass


if __name__ == "__main__":
    watch(int(sys.argv[1]), float(sys.argv[2]) if len(sys.argv) > 2 else POLL_S)
