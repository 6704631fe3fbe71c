"""Localisation and sensing errors (issue 24, part 3): odometry drift and the sensor's false
positive / false negative rates.

Zero noise is the env before issue 24: the default and an explicit zero give the same
episodes and infos, nothing is drawn or spawned; the golden benchmark results pin the figures
(``tests/benchmark/test_golden.py``). With drift the believed pose leaves the true one with the
documented statistics, the sensor reads from the true pose, and the tables backend refuses it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from tests.envs.test_env_tables import _same
from vsg_sim.data.scene import Dataset
from vsg_sim.envs.change_detection import VSGChangeDetectionEnv
from vsg_sim.envs.config import EnvConfig
from vsg_sim.envs.odometry import OdometryConfig
from vsg_sim.envs.sensing import SensorConfig, noise_flip

DRIFT = OdometryConfig(translation_noise=0.05, rotation_noise=0.02)
ODOMETRY_KEYS = {"true_pose", "believed_pose", "believed_trajectory", "odometry_error"}


def _rollout(env: VSGChangeDetectionEnv, seed: int) -> list[Any]:
    """Every reset and step output of one seeded episode with masked random actions."""
    out: list[Any] = [env.reset(seed=seed)]
    rng = np.random.default_rng(seed)
    done = False
    while not done:
        step = env.step(int(rng.choice(np.flatnonzero(env.action_masks()))))
        out.append(step)
        done = step[2] or step[3]
    return out


@pytest.mark.parametrize("episodic", [False, True], ids=["default", "episodic"])
def test_zero_noise_is_the_env_before(dataset: Dataset, episodic: bool) -> None:
    """An explicit zero odometry takes the default path: same episodes, no extra info keys,
    the env's generator where a noise-free env leaves it (nothing drawn or spawned)."""
    kw = {"max_objects": 32, "episodic_drives": episodic}
    plain = VSGChangeDetectionEnv(dataset, **kw)
    zero = VSGChangeDetectionEnv(dataset, odometry=OdometryConfig(0.0, 0.0), **kw)
    for seed in range(3):
        a, b = _rollout(plain, seed), _rollout(zero, seed)
        _same(a, b, f"seed {seed}")
        assert not ODOMETRY_KEYS & set(a[-1][4])
        np.testing.assert_array_equal(zero.robot_pose, zero.true_robot_pose)
        assert zero._odometry is None
        assert plain.np_random.bit_generator.state == zero.np_random.bit_generator.state


def test_drift_does_not_advance_the_env_generator(dataset: Dataset) -> None:
    """The drift's generator is spawned, not drawn from: after reset the env's stream is
    where a noise-free env leaves it."""
    plain = VSGChangeDetectionEnv(dataset, max_objects=32)
    noisy = VSGChangeDetectionEnv(dataset, max_objects=32, odometry=DRIFT)
    for seed in range(3):
        plain.reset(seed=seed)
        noisy.reset(seed=seed)
        assert plain.np_random.bit_generator.state == noisy.np_random.bit_generator.state


@pytest.mark.parametrize("episodic", [False, True], ids=["default", "episodic"])
def test_drift_statistics_and_believed_pose(dataset: Dataset, episodic: bool) -> None:
    """Each drive adds N(0, (rate * metres driven)^2) per axis to the error; the observation
    and ``robot_pose`` are the believed pose (true + error), the truth is ``true_robot_pose``."""
    env = VSGChangeDetectionEnv(dataset, max_objects=32, odometry=DRIFT, episodic_drives=episodic)
    z: list[np.ndarray] = []
    for seed in range(40):
        obs, _ = env.reset(seed=seed)
        np.testing.assert_array_equal(env.robot_pose, env.true_robot_pose)  # no drift yet
        before = np.zeros(3)
        done = False
        rng = np.random.default_rng(seed)
        while not done:
            obs, _, term, trunc, info = env.step(
                int(rng.choice(np.flatnonzero(env.action_masks())))
            )
            done = term or trunc
            err = info["odometry_error"]
            d = info["distance"]
            if d > 0.05:
                scale = np.array([DRIFT.translation_noise] * 2 + [DRIFT.rotation_noise]) * d
                z.append((err - before) / scale)
            before = err
            diff = env.robot_pose - env.true_robot_pose
            diff[2] = (diff[2] + math.pi) % (2 * math.pi) - math.pi
            want = err.copy()
            want[2] = (want[2] + math.pi) % (2 * math.pi) - math.pi
            np.testing.assert_allclose(diff, want, atol=1e-9)
            np.testing.assert_allclose(obs["robot_pose"], env.robot_pose, atol=1e-5)
            np.testing.assert_array_equal(info["true_pose"], env.true_robot_pose)
            assert len(info["believed_trajectory"]) == len(info["trajectory"])
            np.testing.assert_allclose(info["believed_trajectory"][-1], env.robot_pose, atol=1e-9)
    zs = np.array(z)
    k = len(zs)
    assert k > 150
    # standard normals: mean within 4 standard errors, variance within 4 of its s.e.
    assert np.all(np.abs(zs.mean(axis=0)) < 4 / math.sqrt(k))
    assert np.all(np.abs(zs.var(axis=0) - 1.0) < 4 * math.sqrt(2 / k))


def test_the_sensor_reads_from_the_true_pose(dataset: Dataset) -> None:
    """Episodic drives under drift: each reading is the noise-free sensor's at the TRUE rest
    pose, and the true stops leave the noise-free ones (the drift moves what is sensed)."""
    kw: dict[str, Any] = {"max_objects": 32, "episodic_drives": True}
    env = VSGChangeDetectionEnv(dataset, odometry=OdometryConfig(0.2, 0.05), **kw)
    clean = VSGChangeDetectionEnv(dataset, **kw)
    moved = 0.0
    for seed in range(4):
        env.reset(seed=seed)
        clean.reset(seed=seed)
        for k in np.flatnonzero(env.action_masks())[:4]:
            if env._done or clean._done:
                break
            info = env.step(int(k))[4]
            clean.step(int(k))
            layout = env._require_layout()
            origin = layout.sensor_origin(env.true_robot_pose)
            want = layout.sensor.read(origin, int(layout.prior_rows[int(k)]))
            _same(info["reading"], want, f"seed {seed} object {k}")
            moved = max(
                moved, float(np.linalg.norm(env.true_robot_pose[:2] - clean.robot_pose[:2]))
            )
    assert moved > 0.05


def test_noisy_episodes_are_reproducible(dataset: Dataset) -> None:
    a = VSGChangeDetectionEnv(dataset, max_objects=32, odometry=DRIFT)
    b = VSGChangeDetectionEnv(dataset, max_objects=32, odometry=DRIFT)
    for seed in range(2):
        _same(_rollout(a, seed), _rollout(b, seed), f"seed {seed}")


def test_false_positive_and_negative_rates_over_many_readings(dataset: Dataset) -> None:
    """Observed readings are reported changed at the given rates (binomial, 4 s.e.)."""
    fp, fn = 0.15, 0.35
    env = VSGChangeDetectionEnv(
        dataset,
        max_objects=32,
        sensing="viewpoint",
        sensor=SensorConfig(false_positive_rate=fp, false_negative_rate=fn),
    )
    counts = {True: [0, 0], False: [0, 0]}  # true_changed -> [reported changed, readings]
    for seed in range(60):
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        done = False
        while not done:
            _, _, term, trunc, info = env.step(int(rng.choice(np.flatnonzero(env.action_masks()))))
            done = term or trunc
            for _, r in info["sensed"]:
                if r.observed:
                    counts[r.true_changed][0] += int(r.changed)
                    counts[r.true_changed][1] += 1
    for truth, rate in ((False, fp), (True, 1.0 - fn)):
        hits, n = counts[truth]
        assert n > 60, (truth, n)
        assert abs(hits / n - rate) < 4 * math.sqrt(rate * (1 - rate) / n), (truth, hits, n)


def test_noise_flip_rates_exactly_binomial() -> None:
    cfg = SensorConfig(false_positive_rate=0.1, false_negative_rate=0.25)
    rng = np.random.default_rng(0)
    n = 20_000
    fp = sum(noise_flip(True, False, cfg, rng) for _ in range(n)) / n
    kept = sum(noise_flip(True, True, cfg, rng) for _ in range(n)) / n
    assert abs(fp - 0.1) < 4 * math.sqrt(0.1 * 0.9 / n)
    assert abs(kept - 0.75) < 4 * math.sqrt(0.75 * 0.25 / n)
    state = rng.bit_generator.state
    assert noise_flip(False, True, cfg, rng) is True  # not observed: no draw, no flip
    clean = SensorConfig()
    assert noise_flip(True, True, clean, rng) is True  # noise-free: no draw
    assert rng.bit_generator.state == state


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"translation_noise": -0.1}, "translation_noise"),
        ({"translation_noise": math.nan}, "translation_noise"),
        ({"rotation_noise": math.inf}, "rotation_noise"),
        ({"rotation_noise": True}, "rotation_noise"),
        ({"rotation_noise": "0.1"}, "rotation_noise"),
    ],
)
def test_bad_odometry_rates_are_refused(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=f"OdometryConfig.{match}"):
        OdometryConfig(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"false_positive_rate": 1.5}, "false_positive_rate"),
        ({"false_negative_rate": -0.1}, "false_negative_rate"),
        ({"false_negative_rate": math.nan}, "false_negative_rate"),
        ({"false_positive_rate": True}, "false_positive_rate"),
    ],
)
def test_bad_sensor_rates_are_refused(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=f"SensorConfig.{match}"):
        SensorConfig(**kwargs)


def test_odometry_config_round_trips_and_bad_parts_are_refused(dataset: Dataset) -> None:
    cfg = EnvConfig(odometry=DRIFT)
    assert EnvConfig.from_dict(cfg.to_dict()) == cfg
    assert cfg.to_dict()["odometry"] == {"translation_noise": 0.05, "rotation_noise": 0.02}
    with pytest.raises(ValueError, match=r"EnvConfig\.odometry must be of type OdometryConfig"):
        EnvConfig(odometry=0.1)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"backend='tables' cannot run odometry noise"):
        VSGChangeDetectionEnv(dataset, backend="tables", odometry=DRIFT)
    VSGChangeDetectionEnv(dataset, backend="tables", odometry=OdometryConfig())  # zero: fine
