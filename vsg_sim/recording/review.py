"""Reviewing a recording without a display: a text summary and a PNG of its curves.

:func:`format_recording_summary` lists the episodes, the planners, each episode's distance to its last
found change per planner and the mean distance-to-k curves; :func:`plot_summary` draws those
curves in the planners' colours (:mod:`vsg_sim.planners.palette`, as in the recording). To look
at the scene itself, serve the file in the web viewer (:mod:`vsg_sim.recording.web`).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from vsg_sim.data.fileio import atomic_write_bytes
from vsg_sim.planners.palette import planner_colour
from vsg_sim.recording.reader import RecordingSummary


def format_recording_summary(s: RecordingSummary) -> str:
    """A plain-text table of what the recording holds."""
    lines = [
        f"recording {s.recording_id} (application {s.application_id}), "
        f"blueprint: {'yes' if s.has_blueprint else 'no'}",
        f"episodes: {len(s.episodes)}   planners: {', '.join(s.planners) or '-'}",
        "",
        f"{'episode':>7} {'objects':>8} {'changes':>8}  " + "".join(f"{p:>18}" for p in s.planners),
    ]
    for ep in s.episodes:
        cells = []
        for p in s.planners:
            c = s.curves.get((ep, p))
            cells.append(
                f"{len(c):>3} in {c[-1]:>7.2f} m" if c is not None and len(c) else f"{'-':>18}"
            )
        lines.append(
            f"{ep:>7} {s.objects_per_episode.get(ep, 0):>8} {s.changes_per_episode.get(ep, 0):>8}  "
            + "".join(f"{cell:>18}" for cell in cells)
        )
    lines.append("(changes found, distance when the last was found)")
    if s.mean_curves:
        lines += ["", "mean distance (m) to the k-th change over the recorded episodes"]
        k_max = max(len(c) for c in s.mean_curves.values())
        lines.append(f"{'planner':<28}" + "".join(f"{k:>8}" for k in range(1, k_max + 1)))
        for p, c in s.mean_curves.items():
            lines.append(f"{p:<28}" + "".join(f"{v:>8.2f}" for v in c))
    return "\n".join(lines)


def plot_summary(s: RecordingSummary, out: Path) -> Path:
    """Mean distance-to-k curves (every episode's faint) as a PNG, written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    for p in s.planners:
        colour = planner_colour(p)
        for (_ep, planner), c in s.curves.items():
            if planner == p and len(c):
                ax.plot(np.arange(1, len(c) + 1), c, color=colour, alpha=0.15, linewidth=0.8)
        mean = s.mean_curves.get(p)
        if mean is not None and len(mean):
            ax.plot(
                np.arange(1, len(mean) + 1), mean, color=colour, linewidth=2.2, marker="o", label=p
            )
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("number of changes found, k")
    ax.set_ylabel("distance driven (m)")
    ax.set_title(f"{len(s.episodes)} recorded episodes of {s.recording_id}")
    ax.grid(alpha=0.3)
    if s.mean_curves:
        ax.legend()
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png")
    plt.close(fig)
    atomic_write_bytes(Path(out), buf.getvalue())
    return Path(out)
