"""Shared fixtures: the hand-built tiny 3RScan folder and the real public metadata in ../shared."""

from __future__ import annotations

from pathlib import Path

import pytest

RESOURCES = Path(__file__).resolve().parent / "resources"
TINY_ROOT = RESOURCES / "tiny3rscan"
# The real public 3RScan / 3DSSG metadata lives beside the repository, never inside it.
SHARED_PUBLIC = Path(__file__).resolve().parents[2] / "shared" / "reference" / "3rscan_public"


@pytest.fixture(scope="session")
def tiny_root() -> Path:
    return TINY_ROOT


@pytest.fixture(scope="session")
def shared_public() -> Path:
    if not (SHARED_PUBLIC / "3RScan.json").exists():
        pytest.skip(f"real 3RScan metadata not found at {SHARED_PUBLIC}")
    return SHARED_PUBLIC


@pytest.fixture(scope="session")
def synthetic_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small synthetic 3RScan folder (12 scenes, seed 3), shared by env and benchmark tests."""
    from vsg_sim.synth import SynthConfig, write_synthetic

    return write_synthetic(
        tmp_path_factory.mktemp("synth") / "data", SynthConfig(num_scenes=12, seed=3)
    )


@pytest.fixture(scope="session")
def ray_instance():  # type: ignore[no-untyped-def]
    """ONE real local Ray instance (2 CPUs) for every Ray test; skipped without Ray.

    The workers inherit ``PYTHONPATH`` with this checkout first, so they import this code."""
    import os

    ray = pytest.importorskip("ray")
    if ray.is_initialized():
        yield ray
        return
    repo = str(Path(__file__).resolve().parents[1])
    old = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (repo, old) if p)
    try:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    finally:
        if old is None:
            os.environ.pop("PYTHONPATH", None)
        else:
            os.environ["PYTHONPATH"] = old
    yield ray
    ray.shutdown()
