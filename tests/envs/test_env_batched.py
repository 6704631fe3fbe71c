"""The batched vector env against single tables envs: the same episodes, masks and statistics."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import vsg_sim.envs
from vsg_sim.envs.batched import BatchedVectorEnv
from vsg_sim.envs.change_detection import VSGChangeDetectionEnv
from vsg_sim.envs.sensing import SensorConfig

B = 3


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"sensing": "viewpoint", "observation": "flat"},
        {"sensor": SensorConfig(false_positive_rate=0.1, false_negative_rate=0.2)},
    ],
    ids=["default", "viewpoint-flat", "noisy"],
)
def test_sub_env_i_is_the_single_env_seeded_seed_plus_i(
    synthetic_root: Path, options: dict[str, Any]
) -> None:
    kw = {"n": 2, **options}
    venv = BatchedVectorEnv(B, dataset=synthetic_root, **kw)
    singles = [VSGChangeDetectionEnv(synthetic_root, backend="tables", **kw) for _ in range(B)]
    for env in singles:  # one table build per pair for the test (the tables are read-only)
        env._table_cache = venv.host._table_cache
    obs, info = venv.reset(seed=10)
    pending = [False] * B
    for i, env in enumerate(singles):
        o, inf = env.reset(seed=10 + i)
        _check_row(obs, o, i)
        np.testing.assert_array_equal(info["action_mask"][i], inf["action_mask"])
    rng = np.random.default_rng(0)
    returns = [0.0] * B
    ended_episodes = 0
    for _ in range(40):
        masks = venv.action_masks()
        actions = np.array([int(rng.choice(np.flatnonzero(m))) for m in masks])
        obs, reward, term, trunc, info = venv.step(actions)
        for i, env in enumerate(singles):
            if pending[i]:  # NEXT_STEP: this step was the reset
                o, inf = env.reset()
                r, te, tr = 0.0, False, False
                pending[i], returns[i] = False, 0.0
            else:
                o, r, te, tr, inf = env.step(int(actions[i]))
                returns[i] += float(r)
            _check_row(obs, o, i)
            assert (reward[i], term[i], trunc[i]) == (r, te, tr)
            np.testing.assert_array_equal(info["action_mask"][i], inf["action_mask"])
            assert info["changes_found"][i] == inf.get("changes_found", 0)
            if te or tr:
                pending[i] = True
                ended_episodes += 1
                assert info["_episode"][i] and info["episode"]["r"][i] == pytest.approx(returns[i])
                assert info["episode"]["l"][i] == env.unwrapped._steps
    assert ended_episodes >= B  # autoreset was exercised


def _check_row(batch: Any, single: Any, i: int) -> None:
    if isinstance(single, dict):
        assert batch.keys() == single.keys()
        for k in single:
            np.testing.assert_array_equal(batch[k][i], single[k], err_msg=k)
    else:
        np.testing.assert_array_equal(batch[i], single)


def test_make_vec_vector_entry_point_gives_the_batched_env(synthetic_root: Path) -> None:
    venv = gymnasium.make_vec(
        vsg_sim.envs.ENV_ID,
        num_envs=4,
        vectorization_mode="vector_entry_point",
        dataset=synthetic_root,
        variability=None,
        n=1,
    )
    assert isinstance(venv, BatchedVectorEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, info = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    again = BatchedVectorEnv(4, dataset=synthetic_root, n=1, max_steps=96)
    again.host._table_cache = venv.unwrapped.host._table_cache  # type: ignore[attr-defined]
    obs2, _ = again.reset(seed=0)
    for k in obs:  # same seed, same episodes
        np.testing.assert_array_equal(obs[k], obs2[k])
    o, r, _, _, info = venv.step(np.argmax(info["action_mask"], axis=1))
    assert venv.observation_space.contains(o) and r.shape == (4,) and (r <= 0).all()


def test_same_step_autoreset_reports_the_final_observation(synthetic_root: Path) -> None:
    venv = BatchedVectorEnv(2, autoreset_mode=AutoresetMode.SAME_STEP, dataset=synthetic_root, n=1)
    venv.reset(seed=3)
    for _ in range(60):
        _, _, term, trunc, info = venv.step(np.argmax(venv.action_masks(), axis=1))
        if (term | trunc).any():
            i = int(np.flatnonzero(term | trunc)[0])
            assert info["_final_obs"][i] and info["final_obs"]["visited"][i].any()
            assert info["episode"]["l"][i] >= 1
            return
    pytest.fail("no episode ended")


def test_bad_arguments_raise(synthetic_root: Path) -> None:
    with pytest.raises(ValueError, match="num_envs"):
        BatchedVectorEnv(0, dataset=synthetic_root)
    with pytest.raises(ValueError, match="render_mode"):
        BatchedVectorEnv(2, dataset=synthetic_root, render_mode="rgb_array")
    venv = BatchedVectorEnv(2, dataset=synthetic_root, n=1)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="one object index per sub-env"):
        venv.step(np.zeros(3, np.int64))
    with pytest.raises(ValueError, match="outside the action space"):
        venv.step(np.array([0, 10_000]))
