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
