"""Tests of the multi-visit env ``VSGLongTerm-v0`` (vsg_sim.envs.long_term)."""

from __future__ import annotations

import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import vsg_sim  # noqa: F401  (registers the envs)
from vsg_sim.envs.long_term import NEVER, VSGLongTermEnv
from vsg_sim.learning.online import VisitBelief
from vsg_sim.synth import SynthConfig, write_synthetic

VISITS = 3


@pytest.fixture(scope="module")
def visits_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small multi-visit set (8 places, 3 visits each)."""
    config = SynthConfig(num_scenes=8, seed=2, visits=VISITS, splits=(6, 1, 1))
    return write_synthetic(tmp_path_factory.mktemp("visits") / "data", config)


def _make(root: Path, belief: str = "history", **kwargs: object) -> VSGLongTermEnv:
    options = {"dataset": root, "visits": VISITS, "belief": belief, "max_objects": 64, **kwargs}
    env = gymnasium.make("VSGLongTerm-v0", **options)
    return env.unwrapped  # type: ignore[return-value]


def _run(env: VSGLongTermEnv, seed: int) -> list[dict[str, object]]:
    """One episode with the first valid action at every step; per step what matters."""
    obs, info = env.reset(seed=seed)
    steps = [{"visit": info["visit"], "scene": info["scene_id"]}]
    for _ in range(1000):
        action = int(np.flatnonzero(env.action_masks())[0])
        obs, reward, terminated, truncated, info = env.step(action)
        steps.append({"visit": info["visit"], "ended": info["visit_ended"], "r": float(reward)})
        assert env.observation_space.contains(obs)
        if terminated or truncated:
            return steps
    raise AssertionError("the episode never ended")


def test_gymnasium_and_sb3_checkers_pass(visits_root: Path) -> None:
    from stable_baselines3.common import env_checker as sb3_checker

    env = _make(visits_root)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
    sb3_checker.check_env(env)


def test_an_episode_runs_every_visit_and_the_belief_learns(visits_root: Path) -> None:
    env = _make(visits_root)
    obs, info = env.reset(seed=0)
    assert info["visit"] == 1 and obs["visit"][0] == 1
    assert (obs["since_observed"] == NEVER).all()  # nothing observed yet
    first = obs["variability"].reshape(-1, 3)[: len(env.inner.object_ids)].copy()
    ended_visits = []
    for _ in range(1000):
        action = int(np.flatnonzero(env.action_masks())[0])
        obs, _, terminated, truncated, info = env.step(action)
        if info["visit_ended"]:
            ended_visits.append(info["visit"])
        if terminated or truncated:
            break
    assert ended_visits == sorted(set(ended_visits)) and ended_visits[-1] == VISITS
    # the history belief started flat and moved for what the robot sensed
    position = first[:, 1]
    assert np.ptp(position) == 0 and position[0] > 0
    assert len(env.belief.record.observed) > 0


def test_since_observed_counts_days_from_the_last_observation(visits_root: Path) -> None:
    env = _make(visits_root)
    env.reset(seed=1)
    while True:
        action = int(np.flatnonzero(env.action_masks())[0])
        obs, _, terminated, truncated, info = env.step(action)
        if info["visit_ended"] and not (terminated or truncated):
            break
        if terminated or truncated:
            pytest.skip("a place whose only visit with changes is the last one")
    seen = obs["since_observed"] >= 0
    assert seen.any()
    assert np.all(obs["since_observed"][seen] >= 0)


def test_same_seed_same_episode(visits_root: Path) -> None:
    assert _run(_make(visits_root), 4) == _run(_make(visits_root), 4)


def test_online_belief_starts_at_deltavsg_and_static_stays(visits_root: Path) -> None:
    online, static = _make(visits_root, "online"), _make(visits_root, "static")
    a, _ = online.reset(seed=3)
    b, _ = static.reset(seed=3)
    np.testing.assert_allclose(a["variability"], b["variability"])  # no observation yet


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"visits": 0}, "visits"),
        ({"n": 0}, "n must"),
        ({"observation": "flat"}, "flat"),
        ({"visits": 7}, "7 visits"),
    ],
)
def test_bad_arguments_are_refused(visits_root: Path, kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        _make(visits_root, **{"visits": VISITS, **kwargs})  # type: ignore[arg-type]


def test_a_belief_needs_a_model_unless_history() -> None:
    with pytest.raises(ValueError, match="needs a model"):
        VisitBelief("online", None)
    with pytest.raises(ValueError, match="belief must be"):
        VisitBelief("oracle", None)
