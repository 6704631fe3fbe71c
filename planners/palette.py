"""One colour per planner, the same in every figure: the benchmark plot, the review PNG and
the Rerun recording all take their colours from :func:`planner_colour`.

Known planners have fixed colours (Matplotlib's tab10 / tab20 hues, colour-blind friendlier than
a cycle); any other name gets a stable colour from a hash of the name, so a new planner never
shifts the colours of the others.
"""

from __future__ import annotations

import hashlib

#: Fixed colours (hex RGB) of the planners the project ships. Ground-truth rows share a hue
#: family with the planner they bound (``vsg`` / ``vsg_true_prob``, ``expected_distance`` /
#: ``expected_distance_true_prob``), lighter.
PLANNER_COLOURS: dict[str, str] = {
    "coverage": "#7f7f7f",  # grey: the baseline
    "vsg": "#1f77b4",  # blue
    "vsg_true_prob": "#aec7e8",  # light blue
    "class_prior": "#ff7f0e",  # orange
    "expected_distance": "#2ca02c",  # green
    "expected_distance_true_prob": "#98df8a",  # light green
    "oracle": "#000000",  # black: the lower bound
    "adaptive": "#d62728",  # red
    "ppo": "#9467bd",  # purple
    "random": "#8c564b",  # brown
    "greedy": "#e377c2",  # pink
}

_FALLBACK = ("#17becf", "#bcbd22", "#c5b0d5", "#c49c94", "#f7b6d2", "#dbdb8d", "#9edae5", "#ff9896")


def planner_colour(name: str) -> str:
    """Hex colour ``#rrggbb`` of a planner (stable across runs and figures)."""
    if name in PLANNER_COLOURS:
        return PLANNER_COLOURS[name]
    digest = hashlib.sha256(name.encode()).digest()
    return _FALLBACK[digest[0] % len(_FALLBACK)]


def planner_rgb(name: str) -> tuple[int, int, int]:
    """``(r, g, b)`` in 0..255 of :func:`planner_colour` (what Rerun takes)."""
    h = planner_colour(name).lstrip("#")
    return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)
