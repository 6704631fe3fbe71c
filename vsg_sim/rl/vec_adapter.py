"""Stable-Baselines3's ``VecEnv`` over the batched vector env (sb3-contrib's MaskablePPO).

SB3 has its own vector API (``step_async`` / ``step_wait``, observations from ``reset`` only,
one info dict per sub-env, autoreset in the same step with the last observation in
``info["terminal_observation"]``). :class:`SB3BatchedVecEnv` runs a
:class:`~vsg_sim.envs.batched.BatchedVectorEnv` in ``SAME_STEP`` autoreset mode and speaks
that API; ``action_masks`` is answered through ``env_method`` (what sb3-contrib calls).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvObs, VecEnvStepReturn

from vsg_sim.envs.batched import BatchedVectorEnv


class SB3BatchedVecEnv(VecEnv):
    """A :class:`BatchedVectorEnv` as an SB3 ``VecEnv``.

    Args:
        num_envs: sub-episodes.
        seed: the vector seed (sub-env ``i`` gets ``seed + i``, as in the batched env).
        **env_kwargs: the batched env's (data set, config, ``variability`` ...).
    """

    def __init__(self, num_envs: int, seed: int | None = None, **env_kwargs: Any) -> None:
        env_kwargs.pop("autoreset_mode", None)
        self.venv = BatchedVectorEnv(num_envs, autoreset_mode=AutoresetMode.SAME_STEP, **env_kwargs)
        super().__init__(
            num_envs, self.venv.single_observation_space, self.venv.single_action_space
        )
        self._seed = seed
        self._actions: np.ndarray | None = None

    def reset(self) -> VecEnvObs:
        obs, _ = self.venv.reset(seed=self._seed)
        self._seed = None  # later resets continue the sub-envs' generators
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs)

    def step_wait(self) -> VecEnvStepReturn:
        assert self._actions is not None  # step_async first (SB3's protocol)
        obs, reward, term, trunc, info = self.venv.step(self._actions)
        done = term | trunc
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(done):
            final = info["final_obs"]
            infos[i]["terminal_observation"] = (
                {k: v[i] for k, v in final.items()} if isinstance(final, dict) else final[i]
            )
            infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
            if "episode" in info:
                infos[i]["episode"] = {k: float(v[i]) for k, v in info["episode"].items()}
        return obs, reward.astype(np.float32), done, infos

    def action_masks(self) -> np.ndarray:
        """(B, M) bool: the current masks."""
        return self.venv.action_masks()

    def close(self) -> None:
        self.venv.close()

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        self._seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self.venv, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any
    ) -> list[Any]:
        idx = self._indices(indices)
        if method_name == "action_masks":
            masks = self.venv.action_masks()
            return [masks[i] for i in idx]
        out = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [out] * len(idx)

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def has_attr(self, attr_name: str) -> bool:
        return hasattr(self.venv, attr_name)

    def _indices(self, indices: Any) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        assert isinstance(indices, Iterable)
        return [int(i) for i in indices]


__all__ = ["SB3BatchedVecEnv"]
