"""Everything the benchmark logs to Rerun: one recording a person can review.

A recording holds a few benchmark episodes (one reference -> rescan pair each, all planners).
It has ONE timeline, ``episode`` (a sequence: the pair's index in the benchmark); moving its
cursor shows the selected episode everywhere at once. Entity paths (constants below)::

    world                         static, Z-up view coordinates
    world/episode                 a translation that puts the room's floor centre at the origin
    world/episode/floor           floor boxes, solid, pale (the paths are drawn on them)
    world/episode/structure       walls, door frames ... as thin wireframes (never hide objects)
    world/episode/objects         prior-map boxes coloured by the predicted change probability
                                  (pale blue 0 ... red 1); class and p appear on hover only
    world/episode/changes         gold wireframes around the objects that truly changed,
                                  labelled "chair: moved" (the only labels besides "start")
    world/episode/start           the start pose all planners share
    world/episode/paths/<p>       the path planner <p> drove, just above the floor
    world/episode/headings/<p>    the base's heading along that path (an arrow every metre)
    world/episode/believed/<p>    under odometry drift only (issue 24): the path planner <p>
                                  believed it drove (thin, pale); ``paths/<p>`` is the true one
    curves/episode/<p>            bars: distance driven when the k-th change was found
    curves/mean/<p>               static bars: the mean of those over the recorded episodes
    text/episode                  the selected episode in words (Markdown)
    text/summary                  static: the benchmark's summary tables (Markdown)

Every entity of an episode is logged at ``episode = e``, also when empty (a planner without a
path), so the latest-at view at any cursor position shows exactly one episode. The recording's
property ``vsg_sim`` (a manifest: format version, episodes, planners) lets a reader tell a
complete file from a partial one.

Determinism: no wall time enters the file (log time disabled, no start-time property, chunks
batched only at explicit flushes), so the same episodes give recordings that
``rerun rrd compare`` finds equal. The summary text passed in must hold no timings either.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from scipy.spatial.transform import Rotation

from vsg_sim.data.fileio import OutputError, atomic_write_bytes
from vsg_sim.planners.palette import planner_rgb

APP_ID = "vsg_sim"
#: Version of the layout below; readers refuse other versions.
FORMAT_VERSION = 2
#: Name of the recording property that holds the manifest.
MANIFEST = "vsg_sim"
TIMELINE = "episode"

WORLD = "world"
SCENE = "world/episode"
FLOOR = f"{SCENE}/floor"
STRUCTURE = f"{SCENE}/structure"
OBJECTS = f"{SCENE}/objects"
CHANGES = f"{SCENE}/changes"
START = f"{SCENE}/start"
PATHS = f"{SCENE}/paths"
HEADINGS = f"{SCENE}/headings"
BELIEVED = f"{SCENE}/believed"
CURVES = "curves"
CURVES_EPISODE = "curves/episode"
CURVES_MEAN = "curves/mean"
TEXT = "text"
CAPTION = "text/episode"
SUMMARY = "text/summary"

#: Height of the lowest path above the floor's top (m); each further planner 1 cm higher, so
#: overlapping paths do not flicker. Every path point stays well inside 0 ... 0.5 m.
PATH_LIFT = 0.03
PATH_STEP = 0.01
PATH_RADIUS = 0.025
#: The believed path's radius, and how much of white is mixed into the planner's colour.
BELIEVED_RADIUS = 0.012
BELIEVED_PALE = 0.5
#: Arc length between two heading arrows (m) and an arrow's length (m).
HEADING_SPACING = 1.0
HEADING_LENGTH = 0.3
#: Classes not drawn: a ceiling would hide the room from any viewpoint above it.
HIDDEN_LABELS = frozenset({"ceiling"})
CHANGE_KINDS = ("state changed", "moved", "removed")

FLOOR_RGB = (222, 219, 211)
STRUCTURE_RGB = (140, 140, 140)
CHANGE_RGB = (215, 135, 0)  # amber, dark enough for label text on white
START_RGB = (20, 20, 20)


class RecordingError(ValueError):
    """A recording cannot be read, or does not hold (all of) what it should."""


@dataclass(frozen=True)
class EpisodeRecord:
    """What one benchmark episode contributes to a recording (``N`` prior objects).

    Attributes:
        episode: the episode index (the timeline's value); ``scene_id``, ``prior_id``,
            ``realised_id`` its scans.
        centroids, extents: (N, 3) prior boxes (full extents), metres, the prior scan's frame.
        rotations: (N, 3, 3) box rotations.
        labels: N class labels.
        structural: (N,) bool, part of the room shell (walls, floor, ...).
        variability: (N,) predicted probability that the object changes, in [0, 1].
        changed: (N, 3) bool, the object truly changed (state, position, instance).
        trajectories: planner -> (T, 3) driven path as (x, y, yaw) per control tick, in the
            prior scan's frame (the env's ``info["trajectory"]``).
        distances: planner -> (K,) distance driven when the k-th change was found.
        believed: planner -> (T, 3) the path the base believed it drove, under odometry
            drift (``EpisodeResult.believed_trajectory``); empty without drift.
    """

    episode: int
    scene_id: str
    prior_id: str
    realised_id: str
    centroids: np.ndarray
    extents: np.ndarray
    rotations: np.ndarray
    labels: tuple[str, ...]
    structural: np.ndarray
    variability: np.ndarray
    changed: np.ndarray
    trajectories: Mapping[str, np.ndarray] = field(default_factory=dict)
    distances: Mapping[str, np.ndarray] = field(default_factory=dict)
    believed: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.labels)
        shapes = {
            "centroids": (np.shape(self.centroids), (n, 3)),
            "extents": (np.shape(self.extents), (n, 3)),
            "rotations": (np.shape(self.rotations), (n, 3, 3)),
            "structural": (np.shape(self.structural), (n,)),
            "variability": (np.shape(self.variability), (n,)),
            "changed": (np.shape(self.changed), (n, 3)),
        }
        for name, (got, want) in shapes.items():
            if got != want:
                raise ValueError(f"episode {self.episode}: {name} has shape {got}, expected {want}")
        for p, traj in [*self.trajectories.items(), *self.believed.items()]:
            shape = np.shape(traj)
            if len(shape) != 2 or shape[1] != 3:
                raise ValueError(
                    f"episode {self.episode}: trajectory of {p!r} has shape {shape}, "
                    "expected (T, 3) rows of x, y, yaw"
                )
        for p, dist in self.distances.items():
            if np.ndim(dist) != 1:
                raise ValueError(f"episode {self.episode}: distances of {p!r} must be 1-D")


def variability_colours(p: np.ndarray) -> np.ndarray:
    """(N,) probabilities -> (N, 3) uint8 colours from pale blue (0) to red (1)."""
    p = np.clip(np.asarray(p, dtype=np.float64), 0.0, 1.0)[:, None]
    low = np.array([170.0, 200.0, 230.0])
    high = np.array([215.0, 25.0, 28.0])
    return np.round(low + p * (high - low)).astype(np.uint8)


def entity_name(name: str) -> str:
    """An entity-path-safe version of a planner or scene name."""
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)


def _vertical_half_heights(extents: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    """(N,) half height along world z of boxes with (N, 3) extents and (N, 3, 3) rotations."""
    return (np.abs(rotations[:, 2, :]) * (extents / 2.0)).sum(axis=1)


def floor_origin(ep: EpisodeRecord) -> np.ndarray:
    """(3,) the room's floor centre: x, y of the largest floor box (else of all boxes), z of
    the floor's top (else of the lowest box bottom, the env's rule)."""
    half_z = _vertical_half_heights(ep.extents, ep.rotations)
    floors = [
        i
        for i, lab in enumerate(ep.labels)
        if ep.structural[i] and "floor" in lab and lab not in HIDDEN_LABELS
    ]
    if floors:
        k = max(floors, key=lambda i: float(ep.extents[i, 0] * ep.extents[i, 1]))
        return np.array([ep.centroids[k, 0], ep.centroids[k, 1], ep.centroids[k, 2] + half_z[k]])
    shown = [i for i, lab in enumerate(ep.labels) if lab not in HIDDEN_LABELS]
    if not shown:
        return np.zeros(3)
    c = ep.centroids[shown]
    lo, hi = c.min(axis=0), c.max(axis=0)
    return np.array(
        [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, float((c[:, 2] - half_z[shown]).min())]
    )


def _heading_poses(traj: np.ndarray, spacing: float) -> np.ndarray:
    """(M, 3) poses (x, y, yaw) of ``traj`` every ``spacing`` metres of arc length, plus the last."""
    if len(traj) == 0:
        return np.zeros((0, 3))
    steps = np.linalg.norm(np.diff(traj[:, :2], axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    marks = np.arange(0.0, arc[-1], spacing)
    idx = np.unique(np.concatenate([np.searchsorted(arc, marks), [len(traj) - 1]]))
    return traj[idx]


def _dedupe(traj: np.ndarray, tol: float = 1e-3) -> np.ndarray:
    """Drop control ticks where the base neither moved nor turned (by more than ``tol``)."""
    if len(traj) < 2:
        return traj
    keep = np.ones(len(traj), dtype=bool)
    keep[1:] = np.abs(np.diff(traj, axis=0)).max(axis=1) > tol
    keep[-1] = True
    return traj[keep]


def blueprint() -> rrb.Blueprint:
    """The selected episode's room beside its curves, the mean curves and the summary."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(
                origin=WORLD,
                name="room of the selected episode: prior map, true changes, driven paths",
                line_grid=rrb.LineGrid3D(visible=False),
                eye_controls=rrb.EyeControls3D(
                    position=(-4.0, -5.5, 6.0), look_target=(0.0, 0.0, 0.3), eye_up=(0, 0, 1)
                ),
            ),
            rrb.Vertical(
                rrb.TextDocumentView(origin=CAPTION, name="selected episode"),
                rrb.BarChartView(
                    origin=CURVES_EPISODE,
                    name="selected episode: distance (m) when the k-th change was found",
                    plot_legend=rrb.PlotLegend(visible=False),  # the same colours as below
                ),
                rrb.BarChartView(
                    origin=CURVES_MEAN,
                    name="mean over the recorded episodes (m), k = 1, 2 ...",
                    plot_legend=rrb.PlotLegend(rrb.Corner2D.LeftTop),
                ),
                rrb.TextDocumentView(origin=SUMMARY, name="benchmark summary"),
                row_shares=[1.1, 2, 2.6, 1.6],
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(state="expanded", timeline=TIMELINE),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
    )


def write_recording(
    path: Path | str,
    episodes: Sequence[EpisodeRecord],
    planners: Sequence[str],
    summary_markdown: str = "",
    recording_id: str = "vsg_sim-benchmark",
) -> Path:
    """Write ``episodes`` to an ``.rrd`` file atomically; the same inputs give the same file.

    Args:
        path: the ``.rrd`` file; its folder must exist.
        episodes: the episodes, in timeline order; their ``episode`` values must be distinct.
        planners: every planner of the run (their order sets the bar groups and path heights).
        summary_markdown: the benchmark's summary (no wall times: see the module docstring).
        recording_id: the Rerun recording id.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise OutputError(f"{path.parent}: output folder does not exist")
    ids = [ep.episode for ep in episodes]
    if len(set(ids)) != len(ids):
        raise ValueError(f"episode indices must be distinct, got {ids}")
    planners = list(dict.fromkeys([*planners, *(p for ep in episodes for p in ep.trajectories)]))
    rec = rr.RecordingStream(
        APP_ID,
        recording_id=recording_id,
        send_properties=False,  # the default properties hold the wall-clock start time
        batcher_config=rr.ChunkBatcherConfig.NEVER(),  # chunks cut at our flushes only
    )
    rr.set_log_time_enabled(False, recording=rec)
    memory = rec.memory_recording()
    rec.send_blueprint(blueprint())
    rec.send_property(
        MANIFEST,
        rr.AnyValues(
            format_version=FORMAT_VERSION,
            episodes=[int(e) for e in ids],
            planners=[entity_name(p) for p in planners],
        ),
    )
    rec.log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log(SUMMARY, rr.TextDocument(summary_markdown, media_type="text/markdown"), static=True)
    rec.flush()
    drift = any(len(t) for ep in episodes for t in ep.believed.values())
    for ep in episodes:
        _log_episode(rec, ep, planners, drift)
        rec.flush()
    _log_means(rec, episodes, planners)
    rec.flush()
    data = memory.drain_as_bytes()
    rec.disconnect()
    atomic_write_bytes(path, data)
    return path


def _bar_layout(planners: Sequence[str], k: int, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Abscissa and widths of planner ``i``'s bars for k = 1 ... ``k``: grouped per k."""
    width = 0.8 / max(len(planners), 1)
    x = np.arange(1, k + 1, dtype=np.float64) + (i - (len(planners) - 1) / 2.0) * width
    return x, np.full(k, width * 0.9)


def _log_bars(
    rec: rr.RecordingStream,
    entity: str,
    values: np.ndarray,
    planners: Sequence[str],
    i: int,
    static: bool = False,
) -> None:
    if len(values) == 0:
        rec.log(entity, rr.Clear(recursive=False), static=static)
        return
    x, widths = _bar_layout(planners, len(values), i)
    chart = rr.BarChart(values, abscissa=x, widths=widths, color=planner_rgb(planners[i]))
    rec.log(entity, chart, static=static)


@dataclass(frozen=True)
class _RoomBoxes:
    """An episode's prior-map boxes and which of them each entity draws (N boxes).

    Attributes:
        centroids, sizes: (N, 3) box centres and full extents (m); ``quaternions`` (N, 4)
            their rotations as xyzw (what Rerun takes).
        shown: (N,) drawn at all (not a :data:`HIDDEN_LABELS` class); ``floor``,
            ``structure``, ``objects``: (N,) the shown floor boxes, the rest of the room
            shell, the movable objects.
    """

    centroids: np.ndarray
    sizes: np.ndarray
    quaternions: np.ndarray
    shown: np.ndarray
    floor: np.ndarray
    structure: np.ndarray
    objects: np.ndarray

    @staticmethod
    def of(ep: EpisodeRecord) -> _RoomBoxes:
        rotations = np.asarray(ep.rotations, dtype=np.float64)
        structural = np.asarray(ep.structural, dtype=bool)
        shown = np.array([lab not in HIDDEN_LABELS for lab in ep.labels], dtype=bool)
        is_floor = np.array(["floor" in lab for lab in ep.labels], dtype=bool) & structural & shown
        return _RoomBoxes(
            centroids=ep.centroids,
            sizes=ep.extents,
            quaternions=Rotation.from_matrix(rotations).as_quat(),
            shown=shown,
            floor=is_floor,
            structure=structural & shown & ~is_floor,
            objects=~structural & shown,
        )

    def boxes(self, mask: np.ndarray, scale: float = 1.0, **style: Any) -> rr.Boxes3D:
        """The boxes of ``mask`` (N,), sizes times ``scale``, drawn with ``style``."""
        return rr.Boxes3D(
            centers=self.centroids[mask],
            sizes=self.sizes[mask] * scale,
            quaternions=self.quaternions[mask],
            **style,
        )


def _log_episode(
    rec: rr.RecordingStream, ep: EpisodeRecord, planners: Sequence[str], drift: bool = False
) -> None:
    """Every entity of episode ``ep`` at ``episode = ep.episode`` (empty ones cleared;
    ``drift``: the recording shows believed paths, so every episode logs or clears them)."""
    rec.set_time(TIMELINE, sequence=ep.episode)
    origin = floor_origin(ep)
    rec.log(SCENE, rr.Transform3D(translation=-origin))
    room = _RoomBoxes.of(ep)
    _log_prior_map(rec, ep, room)
    _log_changes(rec, ep, room)
    _log_start(rec, ep, origin)
    for i in range(len(planners)):
        _log_planner(rec, ep, planners, i, origin)
        if drift:
            _log_believed(rec, ep, planners, i, origin)
    rec.log(CAPTION, rr.TextDocument(_caption(ep, planners, origin), media_type="text/markdown"))


def _log_prior_map(rec: rr.RecordingStream, ep: EpisodeRecord, room: _RoomBoxes) -> None:
    """The floor (solid), the rest of the shell (wireframes) and the objects coloured by the
    predicted change probability (class and p on hover)."""
    rec.log(FLOOR, room.boxes(room.floor, colors=[FLOOR_RGB], fill_mode="solid"))
    rec.log(
        STRUCTURE,
        room.boxes(room.structure, colors=[STRUCTURE_RGB], radii=0.008, fill_mode="majorwireframe"),
    )
    text = [
        f"{lab} p={p:.2f}"
        for lab, p, keep in zip(ep.labels, ep.variability, room.objects, strict=True)
        if keep
    ]
    rec.log(
        OBJECTS,
        room.boxes(
            room.objects,
            colors=variability_colours(np.asarray(ep.variability)[room.objects]),
            fill_mode="solid",
            labels=text,
            show_labels=False,  # on hover only: 30 labels would hide the room
        ),
    )


def _log_changes(rec: rr.RecordingStream, ep: EpisodeRecord, room: _RoomBoxes) -> None:
    """Gold wireframes, slightly larger than the box, around the objects that truly changed,
    labelled with their class and what changed."""
    changed = np.asarray(ep.changed, dtype=bool)
    any_change = changed.any(axis=1) & room.shown
    change_text = [
        f"{ep.labels[i]}: "
        + ", ".join(k for k, c in zip(CHANGE_KINDS, changed[i], strict=True) if c)
        for i in np.flatnonzero(any_change)
    ]
    rec.log(
        CHANGES,
        room.boxes(
            any_change,
            scale=1.08,
            colors=[CHANGE_RGB],
            radii=0.015,
            fill_mode="majorwireframe",
            labels=change_text,
            show_labels=True,
        ),
    )


def _log_start(rec: rr.RecordingStream, ep: EpisodeRecord, origin: np.ndarray) -> None:
    """The start pose all planners share: the first point of the first non-empty path."""
    starts = [np.asarray(t, dtype=np.float64)[0] for t in ep.trajectories.values() if len(t)]
    if starts:
        s = starts[0]
        z = origin[2] + PATH_LIFT
        rec.log(
            START,
            rr.Points3D([[s[0], s[1], z]], radii=0.09, colors=[START_RGB], labels=["start"]),
        )
    else:
        rec.log(START, rr.Clear(recursive=False))


def _log_planner(
    rec: rr.RecordingStream,
    ep: EpisodeRecord,
    planners: Sequence[str],
    i: int,
    origin: np.ndarray,
) -> None:
    """Planner ``planners[i]``'s driven path and headings, at its own height above the floor
    (cleared when it has none), and its bars of the distance to the k-th change."""
    p = planners[i]
    name = entity_name(p)
    traj = _dedupe(np.asarray(ep.trajectories.get(p, np.zeros((0, 3))), dtype=np.float64))
    z = origin[2] + PATH_LIFT + i * PATH_STEP
    colour = planner_rgb(p)
    if len(traj):
        xyz = np.column_stack([traj[:, 0], traj[:, 1], np.full(len(traj), z)])
        rec.log(
            f"{PATHS}/{name}",
            rr.LineStrips3D([xyz.astype(np.float32)], radii=PATH_RADIUS, colors=[colour]),
        )
        poses = _heading_poses(traj, HEADING_SPACING)
        rec.log(
            f"{HEADINGS}/{name}",
            rr.Arrows3D(
                origins=np.column_stack([poses[:, :2], np.full(len(poses), z)]),
                vectors=HEADING_LENGTH
                * np.column_stack([np.cos(poses[:, 2]), np.sin(poses[:, 2]), np.zeros(len(poses))]),
                radii=0.015,
                colors=[colour],
            ),
        )
    else:
        rec.log(f"{PATHS}/{name}", rr.Clear(recursive=False))
        rec.log(f"{HEADINGS}/{name}", rr.Clear(recursive=False))
    dist = np.asarray(ep.distances.get(p, np.zeros(0)), dtype=np.float64)
    _log_bars(rec, f"{CURVES_EPISODE}/{name}", dist, planners, i)


def _log_believed(
    rec: rr.RecordingStream,
    ep: EpisodeRecord,
    planners: Sequence[str],
    i: int,
    origin: np.ndarray,
) -> None:
    """Planner ``planners[i]``'s believed path (odometry drift), thin and pale at its path's
    height (cleared when it has none)."""
    p = planners[i]
    name = entity_name(p)
    traj = _dedupe(np.asarray(ep.believed.get(p, np.zeros((0, 3))), dtype=np.float64))
    if not len(traj):
        rec.log(f"{BELIEVED}/{name}", rr.Clear(recursive=False))
        return
    z = origin[2] + PATH_LIFT + i * PATH_STEP
    colour = tuple(int(c + BELIEVED_PALE * (255 - c) + 0.5) for c in planner_rgb(p))
    xyz = np.column_stack([traj[:, 0], traj[:, 1], np.full(len(traj), z)])
    rec.log(
        f"{BELIEVED}/{name}",
        rr.LineStrips3D([xyz.astype(np.float32)], radii=BELIEVED_RADIUS, colors=[colour]),
    )


def _caption(ep: EpisodeRecord, planners: Sequence[str], origin: np.ndarray) -> str:
    """The selected episode in a few Markdown lines (the caption view is small)."""
    changed = np.asarray(ep.changed, dtype=bool)
    counts = ", ".join(f"{int(changed[:, j].sum())} {kind}" for j, kind in enumerate(CHANGE_KINDS))
    found = []
    for p in planners:
        d = np.asarray(ep.distances.get(p, np.zeros(0)), dtype=np.float64)
        found.append(f"{p} {len(d)} ({d[-1]:.2f} m)" if len(d) else f"{p} 0")
    return "\n\n".join(
        [
            f"**Episode {ep.episode}**: {int(changed.any(axis=1).sum())} objects truly changed "
            f"({counts}): gold boxes. Found (distance at the last): {', '.join(found)}.",
            "Boxes: the prior map coloured by the predicted change probability (pale blue 0, "
            f"red 1). Scene `{ep.scene_id}`, prior scan `{ep.prior_id}`, realised scan "
            f"`{ep.realised_id}`, drawn with the floor centre at the origin (shifted by "
            f"{-origin[0]:.2f}, {-origin[1]:.2f}, {-origin[2]:.2f} m).",
        ]
    )


def mean_curves(episodes: Sequence[EpisodeRecord], planner: str) -> np.ndarray:
    """(K,) mean distance to the k-th change over the episodes in which ``planner`` found k."""
    curves = [
        np.asarray(ep.distances[planner], dtype=np.float64)
        for ep in episodes
        if planner in ep.distances
    ]
    curves = [c for c in curves if len(c)]
    if not curves:
        return np.zeros(0)
    k_max = max(len(c) for c in curves)
    return np.array([np.mean([c[k] for c in curves if len(c) > k]) for k in range(k_max)])


def _log_means(
    rec: rr.RecordingStream, episodes: Sequence[EpisodeRecord], planners: Sequence[str]
) -> None:
    for i, p in enumerate(planners):
        mean = mean_curves(episodes, p)
        if len(mean):
            _log_bars(rec, f"{CURVES_MEAN}/{entity_name(p)}", mean, planners, i, static=True)
