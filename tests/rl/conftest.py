"""Fixtures of the RL tests: the hand-built demo rooms (as in tests/envs)."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported anywhere

import pytest

from vsg_sim.data.scene import Dataset
from vsg_sim.envs.rooms import demo_dataset


@pytest.fixture(scope="session")
def dataset() -> Dataset:
    return demo_dataset(2)
