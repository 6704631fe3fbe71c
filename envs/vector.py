"""Vector envs of ``VSGChangeDetection-v0`` that expose the action masks (the one place
that chooses between them).

``gymnasium.make_vec("VSGChangeDetection-v0", num_envs)`` (or with
``vectorization_mode="vector_entry_point"``) uses the registered ``vector_entry_point``
:func:`vsg_sim.rl.factory.make_vector_env`, which computes the model's predictions once (a
:class:`~vsg_sim.envs.observation.VariabilityTable`) and calls :func:`make_vector_env` here.
``vector_mode="batched"`` (default): a :class:`~vsg_sim.envs.batched.BatchedVectorEnv`, every
sub-episode in one process on the tables backend, stepped as arrays (its own
:meth:`~vsg_sim.envs.batched.BatchedVectorEnv.action_masks`). ``"sync"`` / ``"async"``: a
:class:`MaskedVectorEnv` around Gymnasium's ``SyncVectorEnv`` / ``AsyncVectorEnv`` (one spawned
process per env) of full envs (either ``backend``), with Gymnasium 1.x autoreset (``NEXT_STEP`` by default: the step after an episode ended returns the reset
observation and reward 0, and ignores its action). It adds :meth:`~MaskedVectorEnv.action_masks`
((num_envs, M) bool, what sb3-contrib's ``get_action_masks`` and ``is_masking_supported`` look
for). The explicit ``vectorization_mode="sync"`` / ``"async"`` of ``make_vec`` give Gymnasium's
plain vector envs; their masks are in the batched ``info["action_mask"]`` and
``call("action_masks")``.
"""

from __future__ import annotations

from typing import Any, Literal

import gymnasium
import numpy as np
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv, VectorEnv, VectorWrapper
from numpy.typing import NDArray

from vsg_sim.envs.batched import BatchedVectorEnv

BoolArray = NDArray[np.bool_]


class MaskedVectorEnv(VectorWrapper):
    """A vector env whose :meth:`action_masks` stacks the sub-envs' masks.

    The masks come from the latest ``info["action_mask"]`` of each sub-env (reset and step
    infos both carry it, so no extra round trip to async workers), falling back on
    ``call("action_masks")`` where a sub-env's info lacks one.
    """

    def __init__(self, env: VectorEnv) -> None:
        super().__init__(env)
        self._masks: BoolArray | None = None

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._remember(info)
        return obs, info

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(actions)
        self._remember(info)
        return obs, reward, terminated, truncated, info

    def _remember(self, info: dict[str, Any]) -> None:
        mask = info.get("action_mask")
        present = info.get("_action_mask")
        if mask is None or present is None or not np.all(present):
            self._masks = None
            return
        self._masks = np.asarray(mask).astype(bool)

    def action_masks(self) -> BoolArray:
        """(num_envs, max_objects) bool: the actions each sub-env accepts now."""
        if self._masks is None:
            masks = self.env.unwrapped.call("action_masks")  # type: ignore[attr-defined]
            self._masks = np.stack([np.asarray(m, dtype=bool) for m in masks])
        return self._masks.copy()

    def get_wrapper_attr(self, name: str) -> Any:
        """An attribute of this wrapper or of the vector env below (as ``Wrapper`` has it)."""
        if hasattr(self, name):
            return getattr(self, name)
        return getattr(self.env, name)


def make_vector_env(
    num_envs: int = 1,
    vector_mode: Literal["batched", "sync", "async"] = "batched",
    autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
    max_episode_steps: int | None = None,
    context: str = "spawn",
    **env_kwargs: Any,
) -> MaskedVectorEnv | BatchedVectorEnv:
    """``num_envs`` episodes of ``VSGChangeDetection-v0`` (each env made with ``env_kwargs``).

    Args:
        vector_mode: ``"batched"`` (default: arrays in one process, tables backend),
            ``"sync"`` (full envs in one process) or ``"async"`` (one worker process per env;
            it scales on 2 cores only when a worker's step is long against the pipe's round
            trip, as MuJoCo steps are, not table lookups).
        autoreset_mode: Gymnasium's autoreset mode (default ``NEXT_STEP``).
        max_episode_steps: passed to each ``gymnasium.make`` (the spec's when None).
        context: the multiprocessing start method of async workers. ``"spawn"`` (default):
            forking a process that has imported torch (the predictions) can deadlock its
            workers; scripts need an ``if __name__ == "__main__":`` guard.
    """
    from vsg_sim.envs import ENV_ID

    if not (isinstance(num_envs, int) and num_envs >= 1):
        raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
    if vector_mode not in ("batched", "sync", "async"):
        raise ValueError(f"vector_mode must be 'batched', 'sync' or 'async', got {vector_mode!r}")
    if vector_mode == "batched":
        if max_episode_steps is not None and "max_steps" not in env_kwargs:
            # the spec's time limit (make_vec passes it): the single env's TimeLimit wrapper
            env_kwargs = {**env_kwargs, "max_steps": max_episode_steps}
        return BatchedVectorEnv(num_envs, autoreset_mode=autoreset_mode, **env_kwargs)
    fns = [_EnvFactory(ENV_ID, max_episode_steps, env_kwargs) for _ in range(num_envs)]
    if vector_mode == "sync":
        return MaskedVectorEnv(SyncVectorEnv(fns, autoreset_mode=autoreset_mode))
    return MaskedVectorEnv(AsyncVectorEnv(fns, autoreset_mode=autoreset_mode, context=context))


class _EnvFactory:
    """A picklable ``gymnasium.make`` call (async workers are spawned processes)."""

    def __init__(self, env_id: str, max_episode_steps: int | None, kwargs: dict[str, Any]) -> None:
        self.env_id = env_id
        self.max_episode_steps = max_episode_steps
        self.kwargs = dict(kwargs)

    def __call__(self) -> gymnasium.Env[Any, Any]:
        return gymnasium.make(self.env_id, max_episode_steps=self.max_episode_steps, **self.kwargs)


__all__ = ["MaskedVectorEnv", "make_vector_env"]
