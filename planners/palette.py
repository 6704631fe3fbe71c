"""One colour per planner, the same in every figure: the benchmark plot, the review PNG and
the Rerun recording all take their colours from :func:`planner_colour`.

A registered planner's colour is its class's ``colour`` (the shipped ones use Matplotlib's
tab10 / tab20 hues, colour-blind friendlier than a cycle; a ground-truth planner shares a hue
family with the planner it bounds, lighter). A planner without one, or a name that is not
registered (an old recording), gets a stable colour from a hash of the name, so a new planner
never shifts the colours of the others.
"""

from __future__ import annotations

import hashlib

_FALLBACK = ("#17becf", "#bcbd22", "#c5b0d5", "#c49c94", "#f7b6d2", "#dbdb8d", "#9edae5", "#ff9896")


def planner_colour(name: str) -> str:
    """Hex colour ``#rrggbb`` of a planner (stable across runs and figures)."""
    from vsg_sim.planners.registry import PLANNERS, planner_class

    if name in PLANNERS:
        colour = planner_class(name).colour
        if colour:
            return colour
    digest = hashlib.sha256(name.encode()).digest()
    return _FALLBACK[digest[0] % len(_FALLBACK)]


def planner_rgb(name: str) -> tuple[int, int, int]:
    """``(r, g, b)`` in 0..255 of :func:`planner_colour` (what Rerun takes)."""
    h = planner_colour(name).lstrip("#")
    return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)
