"""The env's ``rgb_array`` frames: a top-down view of the simulated world.

One :class:`mujoco.Renderer` is kept per env and rebuilt only when the episode's world (its
compiled model) changes; a renderer holds a GL context, so it is closed explicitly and never
pickled (an unpickled :class:`TopDownRenderer` builds a new one on the next frame).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from vsg_sim.envs.world import World


class TopDownRenderer:
    """Frames of a world's ``top`` camera."""

    def __init__(self) -> None:
        self._renderer: mujoco.Renderer | None = None
        self._model: mujoco.MjModel | None = None  # the model ``_renderer`` was built for

    def render(self, world: World, size: tuple[int, int]) -> np.ndarray:
        """(height, width, 3) uint8: the world as it is now, ``size`` (width, height) when
        the renderer is (re)built."""
        w, h = size
        if self._renderer is None or self._model is not world.model:
            self.close()
            self._renderer = mujoco.Renderer(world.model, height=h, width=w)
            self._model = world.model
        self._renderer.update_scene(world.data, camera="top")
        return self._renderer.render().copy()

    def close(self) -> None:
        """Free the GL context (a later frame builds a new renderer)."""
        if self._renderer is not None:
            self._renderer.close()
        self._renderer = None
        self._model = None

    def __getstate__(self) -> dict[str, Any]:
        return {"_renderer": None, "_model": None}


__all__ = ["TopDownRenderer"]
