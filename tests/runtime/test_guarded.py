"""The guarded child write: a full disk is an error naming the file, never a hang.

The full disk is real: a small tmpfs mounted in a private user + mount namespace
(``unshare -rm``), skipped where the kernel does not allow that.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from vsg_sim.data.fileio import OutputError
from vsg_sim.runtime.guarded import GuardedWriteError, check_free_space, write_in_child

REPO = Path(__file__).resolve().parents[2]


def _write_text(path: Path, text: str) -> None:
    Path(path).write_text(text)


def _raise(path: Path) -> None:
    raise ValueError(f"bad records for {path.name}")


def test_child_write_and_child_error(tmp_path: Path) -> None:
    target = tmp_path / "a.txt"
    write_in_child(_write_text, (target, "hello"), target, timeout_s=60)
    assert target.read_text() == "hello"
    with pytest.raises(GuardedWriteError, match=r"b.txt: ValueError: bad records for b.txt"):
        write_in_child(_raise, (tmp_path / "b.txt",), tmp_path / "b.txt", timeout_s=60)


def test_timeout_kills_the_child(tmp_path: Path) -> None:
    t0 = time.monotonic()
    with pytest.raises(OutputError, match=r"slow.txt: writing it did not finish in 1 s"):
        write_in_child(time.sleep, (60,), tmp_path / "slow.txt", timeout_s=1)
    assert time.monotonic() - t0 < 15


def test_free_space_precheck(tmp_path: Path) -> None:
    free = shutil.disk_usage(tmp_path).free
    with pytest.raises(OutputError, match=r"big.rrd: not enough free space"):
        check_free_space(tmp_path / "big.rrd", free + 1)
    check_free_space(tmp_path / "small.rrd", 1000)


SCRIPT = textwrap.dedent(
    """
    import os, sys, time
    from pathlib import Path
    import numpy as np
    from vsg_sim.recording.writer import EpisodeRecord, write_recording
    from vsg_sim.runtime.guarded import write_in_child


    def main(out):
        # fill the file system but for 1.5 MB, then write a recording of a few MB
        st = os.statvfs(out)
        with open(out / "filler", "wb") as f:
            f.write(b"x" * (st.f_bavail * st.f_frsize - 1_500_000))
        rng = np.random.default_rng(0)
        n = 200
        rec = EpisodeRecord(
            episode=0, scene_id="s", prior_id="s", realised_id="r",
            centroids=rng.random((n, 3)), extents=rng.random((n, 3)) + 0.1,
            rotations=np.repeat(np.eye(3)[None], n, axis=0),
            labels=tuple(f"o{i}" for i in range(n)),
            structural=np.zeros(n, dtype=bool),
            variability=rng.random(n), changed=rng.random((n, 3)) < 0.2,
            trajectories={"coverage": rng.random((400_000, 3))},
            distances={"coverage": np.arange(3.0)},
        )
        t0 = time.monotonic()
        try:
            write_in_child(write_recording, (out / "benchmark.rrd", [rec], ["coverage"]),
                           out / "benchmark.rrd", timeout_s=120)
        except OSError as exc:
            print(f"ERROR {type(exc).__name__}: {exc} after {time.monotonic() - t0:.1f} s")
            print("LEFT", sorted(p.name for p in out.iterdir()))
        else:
            print("WROTE")


    if __name__ == "__main__":  # the spawned child imports this file as __mp_main__
        main(Path(sys.argv[1]))
    """
)


def test_full_disk_during_the_rerun_write_is_an_error(tmp_path: Path) -> None:
    if shutil.which("unshare") is None:
        pytest.skip("no unshare")
    mnt = tmp_path / "small"
    mnt.mkdir()
    script = tmp_path / "fill.py"
    script.write_text(SCRIPT)
    cmd = (
        f"mount -t tmpfs -o size=8m tmpfs {mnt} && "
        f"PYTHONPATH={REPO} exec {sys.executable} {script} {mnt}"
    )
    probe = subprocess.run(
        ["unshare", "-rm", "sh", "-c", f"mount -t tmpfs -o size=1m tmpfs {mnt}"],
        capture_output=True,
    )
    if probe.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs in a user namespace: {probe.stderr.decode().strip()}")
    t0 = time.monotonic()
    res = subprocess.run(
        ["unshare", "-rm", "sh", "-c", cmd], capture_output=True, text=True, timeout=180
    )
    assert res.returncode == 0, res.stderr
    assert "ERROR GuardedWriteError" in res.stdout, res.stdout + res.stderr
    assert "benchmark.rrd: no space left on device" in res.stdout
    assert "LEFT ['filler']" in res.stdout  # the partial temporary file was removed
    assert time.monotonic() - t0 < 120
