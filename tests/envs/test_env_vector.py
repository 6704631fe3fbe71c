"""Vector envs of VSGChangeDetection-v0: masks, batching and Gymnasium 1.x autoreset."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import vsg_sim.envs
from vsg_sim.data.scene import Dataset
from vsg_sim.envs.vector import MaskedVectorEnv

MAX = 24


def _run_until_an_episode_ends(venv: gymnasium.vector.VectorEnv, limit: int = 60) -> None:
    """Step with masked actions; after an episode ends, the next step must be its reset."""
    obs, info = venv.reset(seed=[0, 1])
    ended = np.zeros(2, dtype=bool)
    seen_end = False
    for _ in range(limit):
        masks = venv.action_masks() if hasattr(venv, "action_masks") else info["action_mask"]
        masks = np.asarray(masks, dtype=bool)
        assert masks.shape == (2, MAX) and masks.any(axis=1).all()  # never all False
        actions = np.array([int(np.flatnonzero(m)[0]) for m in masks])
        obs, reward, term, trunc, info = venv.step(actions)
        assert info["action_mask"].shape == (2, MAX)
        for i in np.flatnonzero(ended):  # NEXT_STEP autoreset: a fresh episode, reward 0
            assert reward[i] == 0.0 and obs["visited"][i].sum() == 0
            seen_end = True
        ended = term | trunc
        if seen_end:
            return
    pytest.fail("no episode ended")


@pytest.mark.parametrize(
    ("mode", "variability"),
    [
        ("sync", None),
        ("async", None),
        # async with the model's predictions, from a process that has imported torch: forked
        # workers of such a process can deadlock, so the vector entry point spawns them
        # (slow: each spawned worker imports torch and loads the model)
        pytest.param("async", "default", marks=pytest.mark.slow),
    ],
)
def test_make_vec_default_exposes_action_masks_and_autoresets(
    dataset: Dataset, mode: str, variability: str | None
) -> None:
    import torch  # noqa: F401

    venv = gymnasium.make_vec(
        vsg_sim.envs.ENV_ID,
        2,
        vector_mode=mode,
        dataset=dataset,
        max_objects=MAX,
        variability=variability,
        n=2,
    )
    try:
        assert isinstance(venv, MaskedVectorEnv)
        obs, _ = venv.reset(seed=[0, 1])
        assert obs["centroids"].shape == (2, 3 * MAX) and obs["valid"].shape == (2, MAX)
        assert ("variability" in obs) == (variability is not None)
        _run_until_an_episode_ends(venv)
    finally:
        venv.close()


def test_sb3_contrib_sees_masks_on_make_vec(dataset: Dataset) -> None:
    utils = pytest.importorskip("sb3_contrib.common.maskable.utils")
    venv = gymnasium.make_vec(
        vsg_sim.envs.ENV_ID, 2, dataset=dataset, max_objects=MAX, variability=None
    )
    try:
        venv.reset(seed=0)
        assert utils.is_masking_supported(venv)
        assert utils.get_action_masks(venv).shape == (2, MAX)
        single = gymnasium.make(
            vsg_sim.envs.ENV_ID, dataset=dataset, max_objects=MAX, variability=None
        )
        single.reset(seed=0)
        assert utils.is_masking_supported(single)  # through make's wrappers
        assert utils.get_action_masks(single).shape == (MAX,)
    finally:
        venv.close()


def test_plain_sync_vector_mode_batches_the_info_masks(dataset: Dataset) -> None:
    venv = gymnasium.make_vec(
        vsg_sim.envs.ENV_ID,
        2,
        vectorization_mode="sync",
        dataset=dataset,
        max_objects=MAX,
        variability=None,
    )
    try:
        _, info = venv.reset(seed=[3, 4])
        np.testing.assert_array_equal(
            np.stack(venv.call("action_masks")).astype(np.int8), info["action_mask"]
        )
        _run_until_an_episode_ends(venv)
    finally:
        venv.close()
