"""The Gymnasium environment ``VSGChangeDetection-v0`` and its MuJoCo parts.

Importing this package registers the environment (a string entry point, so MuJoCo is imported
only when an env is made)::

    import gymnasium
    import envs  # or: import vsg_sim

    env = gymnasium.make("VSGChangeDetection-v0", dataset="path/to/3rscan-format-root")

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
ENTRY_POINT = "envs.change_detection:VSGChangeDetectionEnv"


def register() -> None:
    """Register ``VSGChangeDetection-v0`` once (safe to call again)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point=ENTRY_POINT)


register()

__all__ = ["ENTRY_POINT", "ENV_ID", "register"]
