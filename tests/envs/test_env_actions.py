"""Actions of VSGChangeDetection-v0: outside the space is an error, masked ones a no-op."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vsg_sim.data.scene import Dataset
from vsg_sim.envs.actions import InvalidActionError, parse_action
from vsg_sim.envs.change_detection import VSGChangeDetectionEnv

MAX = 24


@pytest.mark.parametrize(
    ("action", "expected"),
    [(3, 3), (np.int64(5), 5), (np.int32(0), 0), (2.0, 2), (np.array(7), 7), (np.array([1]), 1)],
)
def test_integers_of_the_space_are_read(action: object, expected: int) -> None:
    assert parse_action(action, MAX) == expected


@pytest.mark.parametrize(
    ("action", "match"),
    [
        (MAX, "outside the action space"),
        (-1, "outside the action space"),
        (10**30, "outside the action space"),
        (0.5, "integer object index"),
        (np.array(2.5), "integer object index"),
        (math.inf, "integer object index"),
        (-math.inf, "integer object index"),
        (math.nan, "integer object index"),
        (np.float64("inf"), "integer object index"),
        ("3", "integer object index"),
        (None, "integer object index"),
        (True, "integer object index"),
        (np.array([1, 2]), "one object index"),
        (np.zeros((0,)), "one object index"),
        (1 + 2j, "integer object index"),
    ],
)
def test_anything_outside_the_space_is_a_clear_error(action: object, match: str) -> None:
    with pytest.raises(InvalidActionError, match=match):
        parse_action(action, MAX)
    assert issubclass(InvalidActionError, ValueError)


def test_env_steps_check_the_space_in_both_modes(dataset: Dataset) -> None:
    for mode in ("noop", "raise"):
        env = VSGChangeDetectionEnv(dataset, max_objects=MAX, invalid_action=mode)
        with pytest.raises(RuntimeError, match="reset"):
            env.step(0)
        env.reset(seed=0)
        for bad in (math.inf, 0.5, np.array(1.5), MAX, -1):
            with pytest.raises(InvalidActionError):
                env.step(bad)
        env.step(0)
        if mode == "raise":
            with pytest.raises(InvalidActionError, match="already visited"):
                env.step(0)
        else:
            _, _, _, _, info = env.step(0)
            assert info["invalid_action"]


def test_a_step_after_the_end_raises_until_reset(dataset: Dataset) -> None:
    env = VSGChangeDetectionEnv(dataset, max_objects=MAX, n=1)
    env.reset(seed=0, options={"pair": ("demo0-r1", "demo0-r2")})
    term = trunc = False
    while not (term or trunc):
        _, _, term, trunc, info = env.step(int(np.flatnonzero(env.action_masks())[0]))
    assert term and info["changes_found"] == 1
    assert env.action_masks().any()  # never all False: the next action is spent on reset
    with pytest.raises(RuntimeError, match="episode ended"):
        env.step(int(np.flatnonzero(env.action_masks())[0]))
    env.reset(seed=1)
    env.step(int(np.flatnonzero(env.action_masks())[0]))  # fine again


@pytest.fixture(scope="module")
def fuzz_env(dataset: Dataset) -> VSGChangeDetectionEnv:
    env = VSGChangeDetectionEnv(dataset, max_objects=MAX, max_steps=10**6)
    env.reset(seed=0)
    return env


ACTIONS = st.one_of(
    st.integers(),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-5, MAX + 5).map(np.int64),
    st.floats(-5, MAX + 5).map(np.float32),
    st.lists(st.integers(-2, MAX + 2), max_size=3).map(np.array),
    st.text(max_size=3),
    st.none(),
    st.booleans(),
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(action=ACTIONS)
def test_fuzzed_actions_raise_only_the_documented_errors(
    fuzz_env: VSGChangeDetectionEnv, action: object
) -> None:
    env = fuzz_env
    try:
        obs, r, term, trunc, _info = env.step(action)
    except InvalidActionError:
        return
    except RuntimeError as exc:  # the episode ended (documented): start another
        assert "episode ended" in str(exc)
        env.reset(seed=0)
        return
    assert env.observation_space.contains(obs)
    assert math.isfinite(float(r)) and r <= 0
    if term or trunc:
        env.reset(seed=0)
