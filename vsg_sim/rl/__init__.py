"""Reinforcement learning on ``VSGChangeDetection-v0``: the registered env factory (env plus
predicted variability), a MaskablePPO baseline over the object set, and a ``ppo`` planner.

The factory needs only the core dependencies; training and the planner need the optional
``rl`` extra (``pip install 'vsg-sim[rl]'``: sb3-contrib).
"""

from __future__ import annotations

from vsg_sim.rl.factory import PredictedVariability, make_env, variability_source

__all__ = ["PredictedVariability", "make_env", "variability_source"]
