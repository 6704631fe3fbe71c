"""vsg-sim: an active change detection testbed for 3D Variable Scene Graphs.

Importing ``vsg_sim`` registers the Gymnasium environment ``VSGChangeDetection-v0`` (through
the ``envs`` package, with a string entry point: MuJoCo is imported only when an env is made).
"""

from __future__ import annotations

import vsg_sim.envs as _envs  # noqa: F401  (registers VSGChangeDetection-v0)

__version__ = "0.1.0"
