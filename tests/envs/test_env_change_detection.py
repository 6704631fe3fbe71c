"""VSGChangeDetection-v0: the Gymnasium contract, determinism, vector envs and bad input."""

from __future__ import annotations

import pickle
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import vsg_sim.envs
from vsg_sim.data.scene import Dataset
from vsg_sim.envs.change_detection import (
    EnvConfig,
    EpisodeError,
    VSGChangeDetectionEnv,
    pair_transform,
)
from vsg_sim.envs.rooms import TRANSFORM_1, demo_dataset, demo_scene

MAX = 24
ROOT = Path(__file__).resolve().parents[2]


def make(dataset: Dataset, **kw) -> VSGChangeDetectionEnv:
    kw.setdefault("max_objects", MAX)
    return VSGChangeDetectionEnv(dataset, **kw)


def rollout(env: VSGChangeDetectionEnv, seed: int) -> list:
    obs, info = env.reset(seed=seed)
    out = [obs, info["prior_id"], info["realised_id"]]
    rng = np.random.default_rng(seed)
    done = False
    while not done:
        a = int(rng.choice(np.flatnonzero(env.action_masks())))
        obs, r, term, trunc, info = env.step(a)
        out += [a, obs, r, term, trunc, info["trajectory"], info["sim_steps"]]
        done = term or trunc
    return out


def assert_same(a, b) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        if isinstance(x, dict):
            assert x.keys() == y.keys()
            for k in x:
                np.testing.assert_array_equal(x[k], y[k])
        elif isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y)
        else:
            assert x == y


def test_check_env_passes_with_warnings_as_errors(dataset: Dataset) -> None:
    # check_env samples unmasked actions: padded rows and repeats become no-op steps (default)
    env = make(dataset)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)


def test_check_env_passes_on_the_strict_option_when_every_action_is_valid(
    dataset: Dataset,
) -> None:
    # one pair whose 13 objects fill the action space exactly: every sampled action is valid
    env = make(dataset, pair=("demo0", "demo0-r1"), max_objects=13, invalid_action="raise")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)


def test_masked_actions_are_penalised_no_ops_that_change_nothing(dataset: Dataset) -> None:
    env = make(dataset, invalid_action_penalty=0.5)
    obs0, info0 = env.reset(seed=0)
    n = len(env.object_ids)
    assert info0["action_mask"].dtype == np.int8
    np.testing.assert_array_equal(info0["action_mask"], env.action_masks())
    obs, r, term, _trunc, info = env.step(MAX - 1)  # a padding row
    assert info["invalid_action"] and r == -0.5 == -(info["distance"] + info["penalty"])
    assert not term
    for k in obs0:
        np.testing.assert_array_equal(obs0[k], obs[k])
    _, r, *_ = env.step(0)
    _, r, _, _, info = env.step(0)  # already visited
    assert info["invalid_action"] and r == -0.5 and info["action_mask"][0] == 0
    assert info["action_mask"][:n].sum() == n - 1
    strict = make(dataset, invalid_action="raise")
    strict.reset(seed=0)
    with pytest.raises(ValueError, match="padding row"):
        strict.step(MAX - 1)


def test_registered_with_string_entry_points_once(dataset: Dataset) -> None:
    spec = gymnasium.spec(vsg_sim.envs.ENV_ID)
    assert spec.entry_point == "vsg_sim.rl.factory:make_env"
    assert spec.vector_entry_point == "vsg_sim.rl.factory:make_vector_env"
    assert spec.max_episode_steps == EnvConfig().max_objects
    vsg_sim.envs.register()  # a second registration is a no-op
    env = gymnasium.make(vsg_sim.envs.ENV_ID, dataset=dataset, max_objects=MAX, variability=None)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert isinstance(env.unwrapped, VSGChangeDetectionEnv)
    env.close()


def test_the_env_package_never_imports_the_learning_code() -> None:
    code = (
        "import sys, vsg_sim.envs.change_detection, vsg_sim.envs.vector, vsg_sim.envs.observation; "
        "bad = [m for m in sys.modules if m.startswith(('vsg_sim.learning', 'torch'))]; "
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_same_seed_rollouts_are_identical(dataset: Dataset) -> None:
    assert_same(rollout(make(dataset), 3), rollout(make(dataset), 3))
    env = make(dataset)
    first = rollout(env, 5)
    assert_same(first, rollout(env, 5))  # also when the episode's world comes from the cache


def test_reward_is_minus_the_distance_driven_and_episode_ends(dataset: Dataset) -> None:
    env = make(dataset)
    obs, info = env.reset(seed=1)
    total, term, trunc = 0.0, False, False
    while not (term or trunc):
        a = int(np.flatnonzero(env.action_masks())[0])
        obs, r, term, trunc, info = env.step(a)
        assert r == -(info["distance"] + info["penalty"]) and info["distance"] >= 0
        traj = np.asarray(info["trajectory"])
        steps = np.linalg.norm(np.diff(traj[:, :2], axis=0), axis=1).sum()
        assert info["distance"] == pytest.approx(steps)
        total += info["distance"]
        assert obs["distance"][0] == pytest.approx(total, rel=1e-6)
        assert info["sim_steps"] > 0 or info["distance"] == 0
    assert info["total_distance"] == pytest.approx(total)
    if term:
        assert info["changes_found"] >= info["n_required"]
    else:
        assert trunc and obs["visited"][: len(env.object_ids)].all()


def test_noise_free_episode_finds_every_change_when_all_objects_are_visited(
    dataset: Dataset,
) -> None:
    env = make(dataset)
    _, info = env.reset(seed=0, options={"pair": ("demo0-r1", "demo0-r2")})
    assert info["num_changes"] == 6
    for a in range(len(env.object_ids)):
        _obs, _r, term, _trunc, info = env.step(a)
        if term:
            break
    assert term and info["changes_found"] == 6 and info["false_detections"] == 0


def test_pickle_round_trip_continues_identically(dataset: Dataset) -> None:
    env = make(dataset)
    env.reset(seed=2)
    env.step(int(np.flatnonzero(env.action_masks())[0]))
    clone = pickle.loads(pickle.dumps(env))
    a = int(np.flatnonzero(env.action_masks())[0])
    o1, r1, *_ = env.step(a)
    o2, r2, *_ = clone.step(a)
    assert r1 == r2
    for k in o1:
        np.testing.assert_array_equal(o1[k], o2[k])


def test_render_rgb_array_top_down(dataset: Dataset) -> None:
    env = make(dataset, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame is not None and frame.shape == (320, 320, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # not a blank image
    env.close()


def test_planner_view_of_the_prior_map(dataset: Dataset) -> None:
    env = make(dataset)
    obs, _ = env.reset(seed=0)
    n = len(env.object_ids)
    assert obs["valid"].sum() == n and env.action_masks().sum() == n
    d = env.distance_matrix()
    assert d.shape == (n + 1, n + 1) and np.isfinite(d).all()
    np.testing.assert_allclose(d, d.T)
    assert env.viewpoints().shape == (n, 2)
    ids = env.prior_scan.objects.instance_ids
    assert set(env.object_ids) <= set(ids)


def test_bad_episode_requests_raise_clear_errors(dataset: Dataset) -> None:
    env = make(dataset)
    with pytest.raises(EpisodeError, match="n=99 is larger"):
        env.reset(seed=0, options={"pair": ("demo0", "demo0-r1"), "n": 99})
    with pytest.raises(EpisodeError, match="at least 99 changes"):
        env.reset(seed=0, options={"n": 99})
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(seed=0, options={"scene": "demo0"})
    with pytest.raises(EpisodeError, match="no 'test' scenes"):
        make(demo_dataset(1, split="train")).reset(seed=0)
    with pytest.raises(EpisodeError, match="more than max_objects=4"):
        make(dataset, max_objects=4).reset(seed=0)
    env = make(dataset, max_objects=4, too_many_objects="truncate", n=1)
    obs, info = env.reset(seed=0, options={"pair": ("demo0-r1", "demo0-r2")})
    assert info["num_objects"] == 4 and obs["valid"].sum() == 4
    with pytest.raises(TypeError, match="unknown VSGChangeDetectionEnv options"):
        make(dataset, max_object=3)
    with pytest.raises(ValueError, match="max_objects"):
        EnvConfig(max_objects=0)
    with pytest.raises(ValueError, match="epsilon"):
        EnvConfig(sensor=EnvConfig().sensor.__class__(epsilon=0.2))


def test_n_option_sets_the_termination(dataset: Dataset) -> None:
    env = make(dataset)
    _, info = env.reset(seed=0, options={"pair": ("demo0-r1", "demo0-r2"), "n": 1})
    assert info["n_required"] == 1
    term = False
    for a in range(len(env.object_ids)):
        _, _, term, trunc, info = env.step(a)
        if term or trunc:
            break
    assert term and info["changes_found"] == 1


def test_frames_without_transforms_need_an_explicit_choice() -> None:
    short = Dataset((demo_scene("demo0", with_transforms=False),), demo_dataset(1).taxonomy_digest)
    with pytest.raises(EpisodeError, match="no transform to the reference"):
        make(short).reset(seed=0, options={"pair": ("demo0", "demo0-r1")})
    env = make(short, n=1)
    env_tf = VSGChangeDetectionEnv(
        short, max_objects=MAX, scan_transforms={"demo0-r1": TRANSFORM_1}
    )
    _, info = env_tf.reset(seed=0, options={"pair": ("demo0", "demo0-r1"), "n": 1})
    assert info["realised_id"] == "demo0-r1"
    t = pair_transform(short.scenes[0], "demo0", "demo0-r1", {"demo0-r1": TRANSFORM_1})
    np.testing.assert_allclose(t, TRANSFORM_1)
    assert env.config.unknown_transform == "error"


def test_reads_a_3rscan_folder(tiny_root: Path) -> None:
    env = VSGChangeDetectionEnv(
        tiny_root, max_objects=MAX, split="train", unknown_transform="identity"
    )
    try:
        obs, info = env.reset(seed=0)
    except EpisodeError as exc:  # the tiny fixture may hold no pair with a change
        pytest.skip(str(exc))
    assert obs["valid"].sum() == info["num_objects"]


def test_synthetic_test_split_places_short_form_rescans_with_the_sidecar(
    synthetic_root: Path,
) -> None:
    # test rescans carry no transform in 3RScan.json; the generator's sidecar supplies it
    env = gymnasium.make(
        vsg_sim.envs.ENV_ID, dataset=synthetic_root, max_objects=96, variability=None
    ).unwrapped
    agree = observed = 0
    for seed in range(3):
        _, info = env.reset(seed=seed)
        assert info["num_changes"] >= 1
        truth = env._layout.true_changed
        env._n_required = 10**6  # visit every object
        for a in range(len(env.object_ids)):
            _, _, _, trunc, info = env.step(a)
            r = info["reading"]
            if r.observed:
                observed += 1
                agree += r.changed == truth[a]
            if trunc:
                break
    assert observed >= 30
    assert agree / observed >= 0.95  # the sensor decides from what it sees, not from labels


def test_detectable_changes_are_found_by_visiting_them(synthetic_root: Path) -> None:
    """Detectable changes are true changes, and driving to each one detects (nearly) all."""
    env = gymnasium.make(
        vsg_sim.envs.ENV_ID, dataset=synthetic_root, max_objects=96, variability=None
    ).unwrapped
    found = total = 0
    for seed in range(4):
        env.reset(seed=seed)
        detectable = env.detectable_changes()
        assert not (detectable & ~env._layout.true_changed).any()
        env._n_required = 10**6
        for a in np.flatnonzero(detectable):
            _, _, _, _, info = env.step(int(a))
            found += bool(info["reading"].changed)
            total += 1
    assert total >= 4
    assert found / total >= 0.9


def test_viewpoint_sensing_senses_everything_in_sight_and_counts_each_change_once(
    dataset: Dataset,
) -> None:
    pair = ("demo0-r1", "demo0-r2")
    single = make(dataset)
    camera = make(dataset, sensing="viewpoint")
    single.reset(seed=0, options={"pair": pair})
    camera.reset(seed=0, options={"pair": pair})
    steps = {}
    for name, env in (("object", single), ("viewpoint", camera)):
        done, count = False, 0
        while not done:
            a = int(np.flatnonzero(env.action_masks())[0])
            obs, _r, term, trunc, info = env.step(a)
            done, count = term or trunc, count + 1
            sensed = info["sensed"]
            assert sensed[0][0] == a and sensed[0][1] is info["reading"]
            if name == "object":
                assert len(sensed) == 1
            for j, reading in sensed[1:]:
                assert reading.observed and obs["visited"][j] == 1
                assert obs["detected"][j] == int(reading.changed)
        truth = env._layout.true_changed
        n = len(truth)
        detected = obs["detected"][:n].astype(bool)
        assert info["changes_found"] == int((detected & truth).sum())
        assert info["false_detections"] == int((detected & ~truth).sum())
        assert term and info["changes_found"] == 6
        steps[name] = count
    # a camera sees neighbours on the way: fewer stops for the same six changes
    assert steps["viewpoint"] < steps["object"]
    with pytest.raises(ValueError, match="sensing"):
        EnvConfig(sensing="camera")  # type: ignore[arg-type]


def test_line_of_sight_is_the_viewpoints_visible_probes_on_the_prior_map(dataset: Dataset) -> None:
    from vsg_sim.envs.inspection import planning_problem

    env = VSGChangeDetectionEnv(dataset, pair=("demo0", "demo0-r1"), max_objects=24)
    env.reset(seed=0)
    los = env.line_of_sight()
    layout = env._require_layout()
    assert los.shape == (len(env.object_ids),) and los.dtype == np.int64 and (los >= 0).all()
    for k, count in enumerate(los):
        vp = layout.viewpoint(k, env._plan_xy, env.config)
        assert count == (0 if vp is None else max(vp.visible, 0))
    assert los.max() > 0  # the demo room's objects are in sight
    problem = planning_problem(env, env.distance_matrix(), 1, 0)
    np.testing.assert_array_equal(problem.line_of_sight, los)
