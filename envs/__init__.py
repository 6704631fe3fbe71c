"""The Gymnasium environment ``VSGChangeDetection-v0`` and its MuJoCo parts.

Importing this package registers the environment (a string entry point, so MuJoCo is imported
only when an env is made)::

    import gymnasium
    import vsg_sim.envs  # or: import vsg_sim

    env = gymnasium.make("VSGChangeDetection-v0", dataset="path/to/3rscan-format-root")
    venv = gymnasium.make_vec("VSGChangeDetection-v0", 2)  # with action_masks()

Without a display and without ``MUJOCO_GL`` set, importing this package sets ``MUJOCO_GL=egl``.
"""

from __future__ import annotations

import os

import gymnasium

# Headless machines render with EGL; MuJoCo reads MUJOCO_GL once, when it is first imported
# (envs imports it lazily, so this runs first unless the user imported mujoco already).
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

ENV_ID = "VSGChangeDetection-v0"
#: The factory above the env and the learning code: it adds the shipped model's predictions
#: (``envs`` itself never imports ``vsg_sim.learning``; the class is
#: ``vsg_sim.envs.change_detection:VSGChangeDetectionEnv``).
ENTRY_POINT = "vsg_sim.rl.factory:make_env"
VECTOR_ENTRY_POINT = "vsg_sim.rl.factory:make_vector_env"
#: The registered time limit: the default ``max_objects`` (the env truncates itself at
#: ``max_steps`` too); pass ``max_episode_steps=`` to ``make`` with a larger ``max_objects``.
MAX_EPISODE_STEPS = 96
#: The multi-visit env (``visits=`` visits to one place per episode, :mod:`vsg_sim.envs.long_term`).
LONG_TERM_ID = "VSGLongTerm-v0"
LONG_TERM_ENTRY_POINT = "vsg_sim.rl.factory:make_long_term_env"


def register() -> None:
    """Register ``VSGChangeDetection-v0`` and ``VSGLongTerm-v0`` once (safe to call again)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID,
            entry_point=ENTRY_POINT,
            vector_entry_point=VECTOR_ENTRY_POINT,
            max_episode_steps=MAX_EPISODE_STEPS,
        )
    if LONG_TERM_ID not in gymnasium.registry:
        # no registered step limit: an episode is ``visits`` single-visit episodes, each of
        # which truncates itself at its own limit
        gymnasium.register(id=LONG_TERM_ID, entry_point=LONG_TERM_ENTRY_POINT)


register()

__all__ = [
    "ENTRY_POINT",
    "ENV_ID",
    "LONG_TERM_ENTRY_POINT",
    "LONG_TERM_ID",
    "MAX_EPISODE_STEPS",
    "VECTOR_ENTRY_POINT",
    "register",
]
