"""Observations of VSGChangeDetection-v0: distances, predictions, classes, the flat variant."""

from __future__ import annotations

import json

import gymnasium
import numpy as np
import pytest
from gymnasium import spaces

from vsg_sim.data.scene import Dataset, Scan
from vsg_sim.data.taxonomy import default_taxonomy
from vsg_sim.envs.change_detection import EnvConfig, EpisodeError, VSGChangeDetectionEnv
from vsg_sim.envs.config import UNREACHABLE_DISTANCE
from vsg_sim.envs.observation import (
    NUM_GROUPS,
    ClassTables,
    flat_feature_names,
    flat_object_features,
)

MAX = 24


class FixedVariability:
    """A stand-in model: probabilities that depend on the instance id only."""

    def __call__(self, scan: Scan) -> tuple[np.ndarray, np.ndarray]:
        ids = scan.objects.instance_ids
        p = (ids[:, None] % 7 + np.arange(3)[None, :]) / 10.0
        return ids, p


def test_object_distances_are_the_distance_matrix_row_of_the_last_stop(dataset: Dataset) -> None:
    env = VSGChangeDetectionEnv(dataset, max_objects=MAX)
    obs, _ = env.reset(seed=0)
    n = len(env.object_ids)
    d = env.distance_matrix()
    np.testing.assert_allclose(obs["object_distances"][:n], np.minimum(d[0, 1:], 100), rtol=1e-6)
    assert (obs["object_distances"][n:] == 0).all()
    assert obs["changes_to_find"][0] == env.reset(seed=0)[1]["n_required"]
    obs, _, _, _, info = env.step(3)
    np.testing.assert_allclose(obs["object_distances"][:n], np.minimum(d[4, 1:], 100), rtol=1e-6)
    assert obs["object_distances"][3] == pytest.approx(0.0)
    assert obs["changes_to_find"][0] == info["n_required"] - info["changes_found"]


def test_class_ids_are_categorical_and_variability_comes_from_the_source(
    dataset: Dataset,
) -> None:
    env = VSGChangeDetectionEnv(dataset, max_objects=MAX, variability=FixedVariability())
    space = env.observation_space
    assert isinstance(space["class_ids"], spaces.MultiDiscrete)
    assert (space["class_ids"].nvec == default_taxonomy().num_classes).all()
    obs, _ = env.reset(seed=0)
    n = len(env.object_ids)
    probs = obs["variability"].reshape(MAX, 3)
    expected = (env.object_ids[:, None] % 7 + np.arange(3)) / 10.0
    np.testing.assert_allclose(probs[:n], expected, rtol=1e-6)
    np.testing.assert_allclose(env.variability, expected)
    assert (probs[n:] == 0).all() and space.contains(obs)
    plain = VSGChangeDetectionEnv(dataset, max_objects=MAX)
    assert "variability" not in plain.observation_space.spaces


def test_a_broken_variability_source_is_named(dataset: Dataset) -> None:
    def short(scan: Scan) -> tuple[np.ndarray, np.ndarray]:
        ids = scan.objects.instance_ids[:2]
        return ids, np.full((2, 3), 0.5)

    with pytest.raises(EpisodeError, match="no prediction for objects"):
        VSGChangeDetectionEnv(dataset, max_objects=MAX, variability=short).reset(seed=0)

    def nan(scan: Scan) -> tuple[np.ndarray, np.ndarray]:
        ids = scan.objects.instance_ids
        return ids, np.full((len(ids), 3), np.nan)

    with pytest.raises(EpisodeError, match="finite"):
        VSGChangeDetectionEnv(dataset, max_objects=MAX, variability=nan).reset(seed=0)


def test_flat_variant_lays_out_per_object_rows_then_the_goal(dataset: Dataset) -> None:
    env = VSGChangeDetectionEnv(
        dataset, max_objects=MAX, observation="flat", variability=FixedVariability()
    )
    dict_env = VSGChangeDetectionEnv(dataset, max_objects=MAX, variability=FixedVariability())
    names = flat_feature_names(True)
    f = len(names)
    assert env.observation_space.shape == (MAX * f + 1,)
    flat, _ = env.reset(seed=2)
    full, _ = dict_env.reset(seed=2)
    assert env.observation_space.contains(flat)
    rows = flat[:-1].reshape(MAX, f)
    np.testing.assert_array_equal(rows[:, names.index("valid")], full["valid"])
    np.testing.assert_allclose(rows[:, names.index("distance")], full["object_distances"])
    np.testing.assert_allclose(rows[:, -3:], full["variability"].reshape(MAX, 3))
    groups = rows[:, names.index("group_0") : names.index("group_0") + NUM_GROUPS]
    assert (groups.sum(axis=1) == full["valid"]).all()  # one group per object
    assert flat[-1] == full["changes_to_find"][0]


def test_flat_rows_from_a_planners_arrays_match_the_env(dataset: Dataset) -> None:
    env = VSGChangeDetectionEnv(dataset, max_objects=MAX, observation="flat")
    flat, _ = env.reset(seed=1)
    flat, *_ = env.step(2)
    prior = env.prior_scan.objects
    rows = np.searchsorted(prior.instance_ids, env.object_ids)
    n = len(rows)
    visited = np.zeros(n, dtype=bool)
    visited[2] = True
    detected = flat[:-1].reshape(MAX, -1)[:n, 2].astype(bool)
    built = flat_object_features(
        MAX,
        prior.class_ids[rows],
        prior.has_state()[rows],
        visited,
        detected,
        env.distance_matrix()[3, 1:],
        None,
        ClassTables.of(default_taxonomy()),
    )
    np.testing.assert_allclose(built.ravel(), flat[:-1], rtol=1e-6)


def test_unreachable_distances_read_the_documented_cap() -> None:
    d = np.array([1.0, np.inf, 250.0])
    tables = ClassTables.of(default_taxonomy())
    rows = flat_object_features(
        4,
        np.zeros(3, np.int64),
        np.zeros(3, bool),
        np.zeros(3, bool),
        np.zeros(3, bool),
        d,
        None,
        tables,
    )
    np.testing.assert_array_equal(rows[:3, 3], [1.0, UNREACHABLE_DISTANCE, UNREACHABLE_DISTANCE])


def test_spec_with_a_config_dict_round_trips_through_json(dataset: Dataset) -> None:
    from gymnasium.envs.registration import EnvSpec

    cfg = EnvConfig(max_objects=MAX, n=2, pair=("demo0-r1", "demo0-r2"))
    assert EnvConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    env = gymnasium.make("VSGChangeDetection-v0", config=cfg.to_dict(), variability=None)
    spec = EnvSpec.from_json(env.spec.to_json())
    assert spec == env.spec
    with pytest.raises(TypeError, match="unknown EnvConfig options"):
        EnvConfig.from_dict({"max_object": 3})
    with pytest.raises(TypeError, match=r"EnvConfig\.sensor"):
        EnvConfig.from_dict({"sensor": {"rang": 3}})
