"""The tables backend against the MuJoCo path with ``episodic_drives=True``: the same episodes,
bit for bit, on many pairs (the default MuJoCo path, not episodic, is pinned by the golden
benchmark results instead)."""

from __future__ import annotations

import math
import pickle
import time
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from vsg_sim.data.scene import Dataset
from vsg_sim.envs.change_detection import VSGChangeDetectionEnv
from vsg_sim.envs.sensing import Reading, SensorConfig


def _same(a: Any, b: Any, where: str) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _same(a[k], b[k], f"{where}/{k}")
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b, err_msg=where)
    elif isinstance(a, Reading):
        for f in fields(Reading):
            x, y = getattr(a, f.name), getattr(b, f.name)
            assert x == y or (math.isnan(x) and math.isnan(y)), (where, f.name, x, y)
    elif isinstance(a, tuple | list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{where}[{i}]")
    else:
        assert a == b, (where, a, b)


def _twin_rollouts(ref: VSGChangeDetectionEnv, tab: VSGChangeDetectionEnv, seed: int) -> int:
    """Step both envs with the same masked random actions; compare everything; steps taken."""
    _same(ref.reset(seed=seed), tab.reset(seed=seed), f"reset {seed}")
    _same(ref.distance_matrix(), tab.distance_matrix(), "distance_matrix")
    _same(ref.detectable_changes(), tab.detectable_changes(), "detectable")
    _same(ref.viewpoints(), tab.viewpoints(), "viewpoints")
    _same(ref.line_of_sight(), tab.line_of_sight(), "line_of_sight")
    rng = np.random.default_rng(seed)
    steps, done = 0, False
    while not done:
        _same(ref.action_masks(), tab.action_masks(), "mask")
        a = int(rng.choice(np.flatnonzero(ref.action_masks())))
        if rng.random() < 0.1:  # now and then a masked action: a no-op on both
            a = int(rng.integers(ref.config.max_objects))
        out = ref.step(a)
        _same(out, tab.step(a), f"seed {seed} step {steps}")
        _same(ref.robot_pose, tab.robot_pose, "pose")
        done = out[2] or out[3]
        steps += 1
    return steps


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"sensing": "viewpoint", "observation": "flat"},
        {"sensor": SensorConfig(false_positive_rate=0.1, false_negative_rate=0.2)},
    ],
    ids=["default", "viewpoint-flat", "noisy"],
)
def test_tables_give_the_mujoco_episodes_on_many_pairs(
    synthetic_root: Path, options: dict[str, Any]
) -> None:
    kw = {"n": 3, "table_cache_size": 4, **options}
    ref = VSGChangeDetectionEnv(synthetic_root, backend="mujoco", episodic_drives=True, **kw)
    tab = VSGChangeDetectionEnv(synthetic_root, backend="tables", **kw)
    assert tab.config.episodic_drives  # forced on by the tables backend
    pairs, steps = set(), 0
    for seed in range(8 if not options else 4):
        steps += _twin_rollouts(ref, tab, seed)
        assert tab._tables is not None
        pairs.add(tab._tables.key)
    assert len(pairs) >= 3 and steps > 10  # several pairs, real episodes


def test_cached_tables_replay_the_same_pair_and_reset_fast(dataset: Dataset) -> None:
    pair = ("demo0-r1", "demo0-r2")
    ref = VSGChangeDetectionEnv(
        dataset, backend="mujoco", pair=pair, max_objects=24, episodic_drives=True
    )
    tab = VSGChangeDetectionEnv(dataset, backend="tables", pair=pair, max_objects=24)
    for seed in range(5):  # every start pose of the pair in turn, from one table
        _twin_rollouts(ref, tab, seed)
    cache = tab._table_cache
    assert cache.misses == 1 and cache.hits == 4
    t0 = time.perf_counter()
    for seed in range(50):
        tab.reset(seed=seed)
    assert (time.perf_counter() - t0) / 50 < 5e-3  # generous: ~0.1 ms on a quiet core
    clone = pickle.loads(pickle.dumps(tab))  # plain arrays: the tables pickle
    _same(clone.step(0), tab.step(0), "pickled")


def test_bad_backend_and_rendering_on_tables_raise_naming_the_argument(dataset: Dataset) -> None:
    with pytest.raises(ValueError, match="backend must be one of"):
        VSGChangeDetectionEnv(dataset, backend="physx")
    with pytest.raises(ValueError, match="needs backend='mujoco'"):
        VSGChangeDetectionEnv(dataset, backend="tables", render_mode="rgb_array")
    with pytest.raises(ValueError, match="start_poses"):
        VSGChangeDetectionEnv(dataset, start_poses=0)
    with pytest.raises(ValueError, match="needs episodic_drives=True"):
        VSGChangeDetectionEnv(dataset, backend="tables", episodic_drives=False)
    with pytest.raises(ValueError, match="needs episodic_drives=True"):
        VSGChangeDetectionEnv(dataset, config={"episodic_drives": False}, backend="tables")
    with pytest.raises(ValueError, match="episodic_drives must be a bool"):
        VSGChangeDetectionEnv(dataset, episodic_drives=1)


def test_default_mujoco_path_is_not_episodic(dataset: Dataset) -> None:
    """Without the opt-in the base drives on from where it stopped: no rest-pose row."""
    env = VSGChangeDetectionEnv(dataset, max_objects=24)
    assert not env.config.episodic_drives
    env.reset(seed=0)
    _, _, _, _, info = env.step(int(np.flatnonzero(env.action_masks())[0]))
    traj = np.asarray(info["trajectory"])
    steps = np.linalg.norm(np.diff(traj[:, :2], axis=0), axis=1).sum()
    assert info["distance"] == pytest.approx(steps)
    np.testing.assert_array_equal(env.robot_pose, env._require_layout().base.pose())


def test_table_cache_is_bounded(dataset: Dataset) -> None:
    tab = VSGChangeDetectionEnv(dataset, backend="tables", table_cache_size=1, max_objects=24)
    tab.reset(seed=0, options={"pair": ("demo0-r1", "demo0-r2")})
    tab.reset(seed=0, options={"pair": ("demo0-r2", "demo0-r1")})
    assert len(tab._table_cache) == 1
    assert ("demo0", "demo0-r2", "demo0-r1") in tab._table_cache


def test_episodic_drives_end_at_the_rest_pose(dataset: Dataset) -> None:
    """With the opt-in the trajectory is the drive's ticks, then the rest pose it settles on."""
    env = VSGChangeDetectionEnv(dataset, max_objects=24, episodic_drives=True)
    env.reset(seed=0)
    for _ in range(3):
        _, _, term, trunc, info = env.step(int(np.flatnonzero(env.action_masks())[0]))
        traj = np.asarray(info["trajectory"])
        steps = np.linalg.norm(np.diff(traj[:-1, :2], axis=0), axis=1).sum()
        assert info["distance"] == pytest.approx(steps)
        assert np.linalg.norm(traj[-1, :2] - traj[-2, :2]) < 0.1  # a cell centre, < 1 cell
        np.testing.assert_array_equal(traj[-1], env.robot_pose)
        if term or trunc:
            break
