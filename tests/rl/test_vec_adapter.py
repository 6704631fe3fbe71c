"""MaskablePPO learns on the batched vector env through the SB3 adapter."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vsg_sim.rl.vec_adapter import SB3BatchedVecEnv


def test_maskable_ppo_learns_a_few_hundred_steps_on_the_batched_env(synthetic_root: Path) -> None:
    contrib = pytest.importorskip("sb3_contrib")
    from sb3_contrib.common.maskable.utils import get_action_masks, is_masking_supported

    venv = SB3BatchedVecEnv(4, seed=0, dataset=synthetic_root, n=1, observation="flat")
    assert is_masking_supported(venv)
    obs = venv.reset()
    masks = get_action_masks(venv)
    assert masks.shape == (4, venv.action_space.n) and masks.any(axis=1).all()
    model = contrib.MaskablePPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0)
    model.learn(total_timesteps=256)
    assert model.num_timesteps >= 256
    action, _ = model.predict(obs, action_masks=get_action_masks(venv), deterministic=True)
    assert get_action_masks(venv)[np.arange(4), action].all()  # only allowed actions
    venv.close()
