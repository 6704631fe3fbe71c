"""The registered factory: the env plus the shipped model's predictions, checkers on defaults."""

from __future__ import annotations

import pickle
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import vsg_sim.envs
from vsg_sim.data.scene import Dataset
from vsg_sim.rl.factory import PredictedVariability, make_env

MAX = 24


def test_make_gives_the_shipped_models_predictions_and_passes_both_checkers(
    dataset: Dataset,
) -> None:
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gymnasium.make(vsg_sim.envs.ENV_ID, dataset=dataset, max_objects=MAX)
        check_env(env.unwrapped, skip_render_check=True)
        sb3_checker.check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    n = len(env.unwrapped.object_ids)
    probs = obs["variability"].reshape(MAX, 3)
    assert probs[:n].max() > 0 and (probs[n:] == 0).all()
    # the same numbers as the model predicts on the prior scan
    ids, expected = PredictedVariability()(env.unwrapped.prior_scan)
    rows = np.searchsorted(ids, env.unwrapped.object_ids)
    np.testing.assert_allclose(probs[:n], expected[rows], rtol=1e-6)


def test_variability_can_be_switched_off_and_sources_pickle_without_the_model(
    dataset: Dataset,
) -> None:
    env = make_env(variability=None, dataset=dataset, max_objects=MAX)
    assert "variability" not in env.observation_space.spaces
    source = PredictedVariability()
    source(dataset.scenes[0].reference)  # loads the model
    clone = pickle.loads(pickle.dumps(source))
    assert clone._predictor is None and clone.checkpoint == source.checkpoint
    with pytest.raises(FileNotFoundError, match="does not exist"):
        make_env(variability="/nonexistent/model.pt", dataset=dataset)
