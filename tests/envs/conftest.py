"""Fixtures of the env tests: the hand-built demo room and small worlds built from it."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported anywhere

import numpy as np
import pytest

from vsg_sim.data.scene import Dataset, Scene
from vsg_sim.envs.robot import RobotConfig
from vsg_sim.envs.rooms import demo_dataset, demo_scene


@pytest.fixture(scope="session")
def scene() -> Scene:
    return demo_scene()


@pytest.fixture(scope="session")
def dataset() -> Dataset:
    return demo_dataset(2)


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


@pytest.fixture(scope="session")
def robot_config() -> RobotConfig:
    return RobotConfig()
