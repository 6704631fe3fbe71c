"""glibc's mmap threshold is pinned once per process by every env (envs/memory.py)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PROBE = "from vsg_sim.envs.memory import pin_mmap_threshold as p; print(p(), p())"


def _probe(**env: str) -> str:
    full = {**os.environ, "PYTHONPATH": str(REPO), **env}
    for k in [k for k, v in env.items() if v == ""]:
        full.pop(k)
    return subprocess.run(
        [sys.executable, "-c", PROBE], env=full, capture_output=True, text=True, check=True
    ).stdout.split()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_pinned_once_unless_the_user_decides() -> None:
    import platform

    if platform.libc_ver()[0] != "glibc":
        pytest.skip("not glibc")
    assert _probe(VSG_SIM_MALLOC_TUNING="", MALLOC_MMAP_THRESHOLD_="") == ["True", "True"]
    assert _probe(VSG_SIM_MALLOC_TUNING="0") == ["False", "False"]
    assert _probe(MALLOC_MMAP_THRESHOLD_="262144") == ["False", "False"]
