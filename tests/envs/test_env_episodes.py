"""Where episodes come from: clear errors when no pair of a split can be simulated."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from vsg_sim.data.scene import Dataset
from vsg_sim.envs.change_detection import VSGChangeDetectionEnv
from vsg_sim.envs.config import EpisodeError
from vsg_sim.envs.rooms import demo_dataset, demo_scene
from vsg_sim.synth import GROUND_TRUTH_FILE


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


def test_a_broken_ground_truth_sidecar_is_an_error_naming_it(
    synthetic_root: Path, tmp_path: Path
) -> None:
    # a sidecar that is present but unreadable must not silently mean "no transforms"
    broken = tmp_path / "data"
    shutil.copytree(synthetic_root, broken)
    (broken / GROUND_TRUTH_FILE).write_text("{not json")
    env = VSGChangeDetectionEnv(broken, max_objects=96, split="test")
    with pytest.raises(EpisodeError, match=GROUND_TRUTH_FILE):
        env.reset(seed=0)
