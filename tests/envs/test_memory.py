"""Freed heap pages handed back now and then while worlds are rebuilt (envs/memory.py)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PROBE = """
from vsg_sim.envs import memory
calls = []
memory.release_freed_memory = lambda: calls.append(1) or True
for _ in range(2 * memory.TRIM_EVERY + 1):
    memory.world_built()
print(len(calls), memory._malloc_trim() is not None)
"""


def _probe(**env: str) -> list[str]:
    inherited = {k: v for k, v in os.environ.items() if k != "VSG_SIM_MALLOC_TRIM"}
    full = {**inherited, "PYTHONPATH": str(REPO), **env}
    out = subprocess.run(
        [sys.executable, "-c", PROBE], env=full, capture_output=True, text=True, check=True
    )
    return out.stdout.split()


def test_every_trim_every_builds_and_off_switch() -> None:
    import platform

    glibc = sys.platform.startswith("linux") and platform.libc_ver()[0] == "glibc"
    assert _probe() == ["2", str(glibc)]
    assert _probe(VSG_SIM_MALLOC_TRIM="0") == ["2", "False"]  # counted, but no trim function


def test_release_freed_memory_runs() -> None:
    from vsg_sim.envs.memory import release_freed_memory

    assert isinstance(release_freed_memory(), bool)
