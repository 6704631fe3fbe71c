"""Where episodes come from: clear errors when no pair of a split can be simulated."""

from __future__ import annotations

import pytest

from envs.change_detection import VSGChangeDetectionEnv
from envs.rooms import demo_dataset, demo_scene
from vsg_sim.data.scene import Dataset


def test_a_split_without_transforms_says_what_is_missing_not_lower_n() -> None:
    short = Dataset((demo_scene("demo0", with_transforms=False),), demo_dataset(1).taxonomy_digest)
    env = VSGChangeDetectionEnv(short, max_objects=24)
    with pytest.raises(Exception, match="no transform to the reference frame") as err:
        env.reset(seed=0)
    assert "lower n" not in str(err.value) and "scan_transforms" in str(err.value)
    with pytest.raises(Exception, match="no transform to the reference frame"):
        env.reset(seed=1)  # also when every pair is already known to be unusable
    ok = VSGChangeDetectionEnv(short, max_objects=24, unknown_transform="identity")
    ok.reset(seed=0)
