"""Reading a benchmark recording back with Rerun's own reader, and telling whether it is whole.

A file is refused (:class:`~vsg_sim.recording.writer.RecordingError`) when it is not a
Rerun file, was cut short (no Rerun footer: an interrupted copy or write), lacks the
``vsg_sim`` manifest or has another layout version, or misses episodes or planners the
manifest lists (a partial recording). The message says how much of it could be read.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vsg_sim.recording.writer import (
    BELIEVED,
    CAPTION,
    CHANGES,
    CURVES_EPISODE,
    CURVES_MEAN,
    FORMAT_VERSION,
    MANIFEST,
    OBJECTS,
    PATHS,
    SCENE,
    SUMMARY,
    TIMELINE,
    RecordingError,
)


@dataclass(frozen=True)
class RecordingSummary:
    """What a recording holds.

    Attributes:
        application_id, recording_id: of the recording store.
        episodes: sorted episode indices (the manifest's, all present).
        planners: planner entity names, in the recording's order.
        objects_per_episode: episode -> number of (non-structural) prior boxes.
        changes_per_episode: episode -> number of truly changed objects.
        origins: episode -> (3,) the floor centre the view is shifted to (scan frame).
        trajectories: (episode, planner) -> (T, 3) path points as stored (scan frame, z the
            drawing height just above the floor).
        believed: (episode, planner) -> (T, 3) the believed paths (odometry drift; empty
            for a recording without drift), stored as ``trajectories``.
        curves: (episode, planner) -> (K,) distance when the k-th change was found.
        mean_curves: planner -> (K,) mean over the recorded episodes.
        summary_markdown: the benchmark summary text.
        has_blueprint: the file carries a default blueprint.
    """

    application_id: str
    recording_id: str
    episodes: tuple[int, ...]
    planners: tuple[str, ...]
    objects_per_episode: dict[int, int]
    changes_per_episode: dict[int, int]
    origins: dict[int, np.ndarray]
    trajectories: dict[tuple[int, str], np.ndarray]
    curves: dict[tuple[int, str], np.ndarray]
    believed: dict[tuple[int, str], np.ndarray]
    mean_curves: dict[str, np.ndarray]
    summary_markdown: str
    has_blueprint: bool


def _columns(batch: Any) -> dict[str, list[Any]]:
    names = batch.schema.names
    return {n: batch.column(i).to_pylist() for i, n in enumerate(names)}


def _tensor(cell: Any) -> np.ndarray:
    """A BarChart ``values`` cell ([{'shape', 'buffer'}]) as a 1-D array."""
    if not cell:
        return np.zeros(0)
    return np.asarray(cell[0]["buffer"], dtype=np.float64)


@dataclass
class _Contents:
    """Accumulates what the chunks hold (rows keyed by episode)."""

    manifest: dict[str, Any] | None = None
    summary: str = ""

    def __post_init__(self) -> None:
        self.objects: dict[int, int] = {}
        self.changes: dict[int, int] = {}
        self.origins: dict[int, np.ndarray] = {}
        self.captions: set[int] = set()
        self.paths_logged: set[tuple[int, str]] = set()
        self.trajectories: dict[tuple[int, str], np.ndarray] = {}
        self.believed: dict[tuple[int, str], np.ndarray] = {}
        self.curves: dict[tuple[int, str], np.ndarray] = {}
        self.means: dict[str, np.ndarray] = {}

    def add(self, entity: str, cols: dict[str, list[Any]]) -> None:
        if entity == f"/__properties/{MANIFEST}":
            self.manifest = {k: v[0] for k, v in cols.items() if not k.startswith("rerun.")}
            return
        if entity == f"/{SUMMARY}":
            for text in cols.get("TextDocument:text", []):
                self.summary = (text[0] if isinstance(text, list) and text else text) or ""
            return
        if entity.startswith(f"/{CURVES_MEAN}/"):
            for cell in cols.get("BarChart:values", []):
                self.means[entity.rsplit("/", 1)[1]] = _tensor(cell)
            return
        if TIMELINE not in cols:
            return
        episodes = [int(e) for e in cols[TIMELINE]]

        def rows(component: str) -> list[tuple[int, Any]]:
            values = cols.get(component, [None] * len(episodes))
            return list(zip(episodes, values, strict=True))

        if entity == f"/{SCENE}":
            for e, t in rows("Transform3D:translation"):
                if t is not None:
                    self.origins[e] = -np.asarray(t, dtype=np.float64).reshape(3)
        elif entity == f"/{OBJECTS}":
            for e, c in rows("Boxes3D:centers"):
                self.objects[e] = len(c or [])
        elif entity == f"/{CHANGES}":
            for e, c in rows("Boxes3D:centers"):
                self.changes[e] = len(c or [])
        elif entity == f"/{CAPTION}":
            self.captions.update(e for e, t in rows("TextDocument:text") if t is not None)
        elif entity.startswith(f"/{PATHS}/"):
            planner = entity.rsplit("/", 1)[1]
            for e, strips in rows("LineStrips3D:strips"):
                self.paths_logged.add((e, planner))
                if strips:
                    self.trajectories[(e, planner)] = np.asarray(strips[0], dtype=np.float64)
            for e, _ in rows("Clear:is_recursive"):
                self.paths_logged.add((e, planner))
        elif entity.startswith(f"/{BELIEVED}/"):
            planner = entity.rsplit("/", 1)[1]
            for e, strips in rows("LineStrips3D:strips"):
                if strips:
                    self.believed[(e, planner)] = np.asarray(strips[0], dtype=np.float64)
        elif entity.startswith(f"/{CURVES_EPISODE}/"):
            planner = entity.rsplit("/", 1)[1]
            for e, cell in rows("BarChart:values"):
                if cell is not None:
                    self.curves[(e, planner)] = _tensor(cell)


def _open(path: Path) -> tuple[Any, Any, bool]:
    """(reader, recording store entry, whether the file has its footer)."""
    from rerun.chunk import RrdReader

    try:
        with warnings.catch_warnings():
            # a missing footer is reported below, as an error naming the file
            warnings.simplefilter("ignore")
            reader = RrdReader(path)
        stores = reader.recordings()
    except Exception as exc:  # the reader raises several types for damaged files
        raise RecordingError(f"{path}: not a readable Rerun recording ({exc})") from None
    if not stores:
        raise RecordingError(f"{path}: holds no Rerun recording")
    try:
        reader.store(store=stores[0])  # reads the footer's manifest; absent when cut short
        whole = True
    except (RuntimeError, ValueError):
        whole = False
    return reader, stores[0], whole


def read_recording(path: Path | str) -> RecordingSummary:
    """Read an ``.rrd`` file written by :func:`~vsg_sim.recording.writer.write_recording`.

    Raises:
        RecordingError: missing, unreadable, truncated or partial file (see the module doc).
    """
    path = Path(path)
    if not path.exists():
        raise RecordingError(f"{path}: recording not found")
    if not path.is_file():
        raise RecordingError(f"{path}: not a regular file")
    reader, store, whole = _open(path)
    contents = _Contents()
    try:
        for chunk in reader.stream(store=store):
            contents.add(str(chunk.entity_path), _columns(chunk.to_record_batch()))
        has_blueprint = bool(reader.blueprints())
    except Exception as exc:
        raise RecordingError(f"{path}: not a readable Rerun recording ({exc})") from None
    manifest = contents.manifest
    readable = sorted(e for e in contents.objects if e in contents.origins)
    if not whole:
        total = f" of {len(manifest['episodes'])}" if manifest else ""
        raise RecordingError(
            f"{path}: truncated recording (no Rerun footer: the file was cut short); "
            f"{len(readable)}{total} episodes readable. Write it again (rerun the benchmark)."
        )
    if manifest is None:
        raise RecordingError(
            f"{path}: not a vsg_sim benchmark recording (no '{MANIFEST}' manifest; files of "
            "vsg_sim before format 2 have none: rerun the benchmark)"
        )
    version = (manifest.get("format_version") or [None])[0]
    if version != FORMAT_VERSION:
        raise RecordingError(
            f"{path}: recording layout version {version}, this vsg_sim reads {FORMAT_VERSION}"
        )
    episodes = tuple(sorted(int(e) for e in manifest.get("episodes") or []))
    planners = tuple(str(p) for p in manifest.get("planners") or [])
    missing = [e for e in episodes if e not in contents.objects or e not in contents.origins]
    missing += [e for e in episodes if e not in contents.captions and e not in missing]
    if missing:
        raise RecordingError(
            f"{path}: partial recording: episodes {sorted(missing)} of the {len(episodes)} its "
            "manifest lists are missing"
        )
    absent = sorted({p for e in episodes for p in planners if (e, p) not in contents.paths_logged})
    if absent:
        raise RecordingError(f"{path}: partial recording: no paths of planners {absent}")
    return RecordingSummary(
        application_id=store.application_id,
        recording_id=store.recording_id,
        episodes=episodes,
        planners=planners,
        objects_per_episode={e: contents.objects[e] for e in episodes},
        changes_per_episode={e: contents.changes.get(e, 0) for e in episodes},
        origins={e: contents.origins[e] for e in episodes},
        trajectories=dict(sorted(contents.trajectories.items())),
        curves=dict(sorted(contents.curves.items())),
        believed=dict(sorted(contents.believed.items())),
        mean_curves={p: contents.means[p] for p in planners if p in contents.means},
        summary_markdown=contents.summary,
        has_blueprint=has_blueprint,
    )
