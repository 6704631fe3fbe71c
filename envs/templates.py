"""Per-class shape templates: recognisable furniture built from trimesh boxes, fitted to a box.

A template turns an object's oriented box (full side lengths ``extent``) and its state set into

* a :class:`trimesh.Trimesh` in the object's *canonical* frame: x = width, y = depth (the back
  of a chair or sofa, the hinge side of nothing in particular, is +y), z = up, centred on the
  box centre and inside ``[-extent / 2, extent / 2]`` (open doors may swing out of it);
* ``probe points``: (P, 3) points on solid parts of that shape, in the same frame. The change
  sensor casts its rays at them, so every probe point lies on geometry the template builds.

States are visible in the geometry or the colour: a door or cabinet ``open`` / ``closed`` /
``half open/closed`` swings its panels, a toilet ``seat up`` / ``seat down`` lifts its lid, a
bed ``messy`` gets a crumpled blanket, a lamp, light or screen ``on`` glows.

Classes without a template (:func:`template_kind` returns ``None``) are drawn as their box.
"""

from __future__ import annotations

import colorsys
import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import trimesh
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: Class label -> template kind. Every label not listed here is drawn as a box.
TEMPLATE_CLASSES: dict[str, str] = {
    **dict.fromkeys(
        ("chair", "armchair", "office chair", "desk chair", "dining chair", "sofa chair"),
        "chair",
    ),
    **dict.fromkeys(("stool", "bar stool"), "stool"),
    **dict.fromkeys(
        (
            "table",
            "coffee table",
            "dining table",
            "side table",
            "couch table",
            "office table",
            "bedside table",
        ),
        "table",
    ),
    **dict.fromkeys(("desk", "computer desk"), "desk"),
    **dict.fromkeys(("bed", "baby bed", "crib"), "bed"),
    **dict.fromkeys(("sofa", "couch"), "sofa"),
    **dict.fromkeys(
        (
            "cabinet",
            "wardrobe",
            "closet",
            "cupboard",
            "dresser",
            "nightstand",
            "kitchen cabinet",
            "file cabinet",
            "sideboard",
            "commode",
            "chest",
            "bath cabinet",
            "hanging cabinet",
            "showcase",
            "refrigerator",
        ),
        "cabinet",
    ),
    **dict.fromkeys(("shelf", "bookshelf", "shelves", "shelf unit", "rack"), "shelf"),
    **dict.fromkeys(("door", "balcony door"), "door"),
    "toilet": "toilet",
    **dict.fromkeys(("sink", "washbasin"), "sink"),
    **dict.fromkeys(("lamp", "floor lamp", "table lamp"), "lamp"),
    **dict.fromkeys(("tv", "monitor", "screen"), "screen"),
}

#: Every template kind, in a fixed order.
TEMPLATE_KINDS: tuple[str, ...] = tuple(dict.fromkeys(TEMPLATE_CLASSES.values()))

#: A state set that lights an object up (lamps, lights, screens).
LIT_STATES = frozenset({"on"})


def template_kind(label: str) -> str | None:
    """The template kind of a class label, or ``None`` when it is drawn as a box."""
    return TEMPLATE_CLASSES.get(label)


@lru_cache(maxsize=4096)
def class_rgba(
    label: str, states: frozenset[str] = frozenset()
) -> tuple[float, float, float, float]:
    """A stable colour per class label (hue from a hash), brightened when the object is on."""
    digest = hashlib.md5(label.encode("utf-8")).digest()
    hue = digest[0] / 255.0
    sat = 0.35 + 0.3 * digest[1] / 255.0
    val = 0.55 + 0.3 * digest[2] / 255.0
    r, g, b = colorsys.hsv_to_rgb(hue, sat, val)
    if states & LIT_STATES:
        r, g, b = 1.0, 0.95, 0.55
    return (r, g, b, 1.0)


def is_lit(states: frozenset[str]) -> bool:
    """Whether the object glows (emission) in this state."""
    return bool(states & LIT_STATES)


@dataclass(frozen=True)
class TemplateShape:
    """A template instance. ``V`` vertices, ``F`` faces, ``P`` probe points (canonical frame).

    Attributes:
        vertices: (V, 3) float64.
        faces: (F, 3) int32.
        probes: (P, 3) float64 points on solid parts.
    """

    vertices: FloatArray
    faces: NDArray[np.int32]
    probes: FloatArray

    def to_trimesh(self) -> trimesh.Trimesh:
        return trimesh.Trimesh(self.vertices, self.faces, process=False)


#: Unit cube corners (8, 3) and its 12 outward-facing triangles (trimesh's box winding).
_CUBE_VERTS = np.array(
    [[sx, sy, sz] for sx in (-0.5, 0.5) for sy in (-0.5, 0.5) for sz in (-0.5, 0.5)],
    dtype=np.float64,
)
_CUBE_FACES = np.array(
    [[1, 3, 0], [4, 1, 0], [0, 3, 2], [2, 4, 0], [1, 7, 3], [5, 1, 4],
     [5, 7, 1], [3, 7, 2], [6, 4, 2], [2, 7, 6], [6, 5, 4], [7, 5, 6]],
    dtype=np.int32,
)  # fmt: skip


class _Builder:
    """Collects axis-aligned (optionally z-rotated) boxes in the canonical frame (plain numpy:
    building trimesh objects per part is 20x slower and templates are built at every reset)."""

    def __init__(self, extent: FloatArray) -> None:
        self.e = extent
        self.h = extent / 2.0
        self.parts: list[FloatArray] = []  # (8, 3) corner arrays
        self.probes: list[tuple[float, float, float]] = []

    def box(
        self,
        lo: tuple[float, float, float],
        hi: tuple[float, float, float],
        *,
        yaw: float = 0.0,
        pivot: tuple[float, float] | None = None,
        probe: bool = False,
        decor: bool = False,
    ) -> None:
        """Add the box ``[lo, hi]``, rotated by ``yaw`` about the vertical line through ``pivot``
        (default: its own centre). A ``decor`` part is clipped to the object's box."""
        lo_a, hi_a = np.asarray(lo, float), np.asarray(hi, float)
        size = np.maximum(hi_a - lo_a, 1e-3)
        centre = (lo_a + hi_a) / 2.0
        tf = np.eye(4)
        tf[:3, 3] = centre
        if yaw:
            c, s = math.cos(yaw), math.sin(yaw)
            rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            p = centre * np.array([1.0, 1.0, 0.0]) if pivot is None else np.array([*pivot, 0.0])
            tf[:3, :3] = rot
            tf[:3, 3] = rot @ (centre - p) + p
        part = (_CUBE_VERTS * size) @ tf[:3, :3].T + tf[:3, 3]
        if decor:
            part = np.clip(part, -self.h, self.h)
        self.parts.append(part)
        if probe:
            self.probes.append((float(tf[0, 3]), float(tf[1, 3]), float(tf[2, 3])))

    def shape(self) -> TemplateShape:
        verts = np.concatenate(self.parts)
        faces = (_CUBE_FACES[None, :, :] + 8 * np.arange(len(self.parts))[:, None, None]).reshape(
            -1, 3
        )
        probes = np.array(self.probes, dtype=np.float64).reshape(-1, 3)
        return TemplateShape(verts, faces.astype(np.int32), probes)


def _open_angle(states: frozenset[str]) -> float:
    if "open" in states:
        return math.radians(80.0)
    if "half open/closed" in states:
        return math.radians(40.0)
    return 0.0


def _chair(b: _Builder, states: frozenset[str]) -> None:
    hx, hy, hz = b.h
    seat_z = -hz + 0.45 * b.e[2]
    t = min(0.06, 0.15 * b.e[2])
    leg = min(0.05, 0.15 * min(b.e[0], b.e[1]))
    back = min(0.08, 0.2 * b.e[1])
    b.box((-hx, -hy, seat_z - t), (hx, hy, seat_z), probe=True)
    for sx in (-1, 1):
        for sy in (-1, 1):
            x0 = hx - leg if sx > 0 else -hx
            y0 = hy - leg if sy > 0 else -hy
            b.box((x0, y0, -hz), (x0 + leg, y0 + leg, seat_z - t))
    b.box((-hx, hy - back, seat_z), (hx, hy, hz), probe=True)


def _stool(b: _Builder, states: frozenset[str]) -> None:
    hx, hy, hz = b.h
    t = min(0.06, 0.2 * b.e[2])
    leg = min(0.05, 0.2 * min(b.e[0], b.e[1]))
    b.box((-hx, -hy, hz - t), (hx, hy, hz), probe=True)
    for sx in (-1, 1):
        for sy in (-1, 1):
            x0 = hx - leg if sx > 0 else -hx
            y0 = hy - leg if sy > 0 else -hy
            b.box((x0, y0, -hz), (x0 + leg, y0 + leg, hz - t))


def _table(b: _Builder, states: frozenset[str], pedestal: bool = False) -> None:
    hx, hy, hz = b.h
    t = min(0.05, 0.2 * b.e[2])
    leg = min(0.06, 0.15 * min(b.e[0], b.e[1]))
    b.box((-hx, -hy, hz - t), (hx, hy, hz), probe=True)
    b.probes.extend(
        [(0.5 * sx * hx, 0.5 * sy * hy, hz - t / 2) for sx in (-1, 1) for sy in (-1, 1)]
    )
    for sx in (-1, 1):
        for sy in (-1, 1):
            if pedestal and sx > 0:
                continue
            x0 = hx - leg if sx > 0 else -hx
            y0 = hy - leg if sy > 0 else -hy
            b.box((x0, y0, -hz), (x0 + leg, y0 + leg, hz - t))
    if pedestal:
        b.box((hx - 0.4 * b.e[0], -hy, -hz), (hx, hy, hz - t), probe=True)
    if "messy" in states:
        b.box((-0.3 * hx, -0.3 * hy, hz - 0.01), (0.1 * hx, 0.2 * hy, hz), yaw=0.4, decor=True)


def _desk(b: _Builder, states: frozenset[str]) -> None:
    _table(b, states, pedestal=True)


def _bed(b: _Builder, states: frozenset[str]) -> None:
    hx, hy, hz = b.h
    frame_top = -hz + 0.3 * b.e[2]
    mattress_top = -hz + 0.55 * b.e[2]
    head = min(0.08, 0.1 * b.e[1])
    b.box((-hx, -hy, -hz), (hx, hy - head, frame_top), probe=True)
    b.box((-hx, -hy, frame_top), (hx, hy - head, mattress_top), probe=True)
    b.box((-hx, hy - head, -hz), (hx, hy, hz), probe=True)
    # pillows and blankets are objects of their own in 3RScan; a messy bed gets a thin
    # crumpled sheet only, so it never hides an object lying on it
    if "messy" in states:
        sheet = min(0.03, 0.5 * (hz - mattress_top))
        b.box(
            (-0.7 * hx, -0.6 * hy, mattress_top),
            (0.5 * hx, 0.1 * hy, mattress_top + sheet),
            yaw=0.5,
            decor=True,
        )


def _sofa(b: _Builder, states: frozenset[str]) -> None:
    hx, hy, hz = b.h
    seat_top = -hz + 0.45 * b.e[2]
    back = min(0.25, 0.3 * b.e[1])
    arm = min(0.2, 0.12 * b.e[0])
    arm_top = -hz + 0.7 * b.e[2]
    b.box((-hx, -hy, -hz), (hx, hy, seat_top), probe=True)
    b.box((-hx, hy - back, seat_top), (hx, hy, hz), probe=True)
    b.box((-hx, -hy, seat_top), (-hx + arm, hy - back, arm_top), probe=True)
    b.box((hx - arm, -hy, seat_top), (hx, hy - back, arm_top), probe=True)


def _cabinet(b: _Builder, states: frozenset[str]) -> None:
    hx, hy, hz = b.h
    door = min(0.03, 0.1 * b.e[1])
    b.box((-hx, -hy + door, -hz), (hx, hy, hz), probe=True)
    b.probes.extend([(0.5 * sx * hx, 0.0, 0.5 * sz * hz) for sx in (-1, 1) for sz in (-1, 1)])
    angle = _open_angle(states)
    y0 = -hy
    # two doors hinged at the outer edges of the front face, swinging outwards (-y)
    b.box((-hx, y0, -hz), (0.0, y0 + door, hz), yaw=-angle, pivot=(-hx, y0))
    b.box((0.0, y0, -hz), (hx, y0 + door, hz), yaw=angle, pivot=(hx, y0))


def _shelf(b: _Builder, states: frozenset[str]) -> None:
    hx, hy, hz = b.h
    t = min(0.03, 0.1 * min(b.e[0], b.e[1]))
    b.box((-hx, -hy, -hz), (-hx + t, hy, hz), probe=True)
    b.box((hx - t, -hy, -hz), (hx, hy, hz), probe=True)
    b.box((-hx, hy - t, -hz), (hx, hy, hz), probe=True)
    boards = max(2, min(6, round(b.e[2] / 0.35) + 1))
    for k in range(boards):
        z = -hz + k * (b.e[2] - t) / (boards - 1)
        b.box((-hx, -hy, z), (hx, hy, z + t), probe=True)


def _door(b: _Builder, states: frozenset[str]) -> None:
    hx, hy, hz = b.h
    jamb = min(0.06, 0.1 * b.e[0])
    b.box((-hx, -hy, -hz), (-hx + jamb, hy, hz), probe=True)
    b.box((hx - jamb, -hy, -hz), (hx, hy, hz), probe=True)
    b.box((-hx, -hy, hz - jamb), (hx, hy, hz), probe=True)
    panel = min(0.04, b.e[1])
    angle = _open_angle(states)
    b.box(
        (-hx + jamb, -panel / 2, -hz),
        (hx - jamb, panel / 2, hz - jamb),
        yaw=angle,
        pivot=(-hx + jamb, 0.0),
        probe=angle == 0.0,
    )


def _toilet(b: _Builder, states: frozenset[str]) -> None:
    hx, hy, hz = b.h
    bowl_top = -hz + 0.55 * b.e[2]
    tank = 0.3 * b.e[1]
    b.box((-0.7 * hx, -hy, -hz), (0.7 * hx, hy - tank, bowl_top), probe=True)
    b.box((-hx, hy - tank, -hz + 0.3 * b.e[2]), (hx, hy, hz), probe=True)
    lid = 0.03
    if "seat up" in states:
        b.box((-0.7 * hx, hy - tank - lid, bowl_top), (0.7 * hx, hy - tank, hz))
    else:
        b.box((-0.7 * hx, -hy, bowl_top), (0.7 * hx, hy - tank, bowl_top + lid))


def _sink(b: _Builder, states: frozenset[str]) -> None:
    hx, hy, hz = b.h
    basin_bottom = hz - 0.35 * b.e[2]
    rim = min(0.04, 0.15 * min(b.e[0], b.e[1]))
    b.box((-hx, -hy, basin_bottom), (hx, hy, basin_bottom + rim), probe=True)
    b.box((-hx, -hy, basin_bottom), (-hx + rim, hy, hz), probe=True)
    b.box((hx - rim, -hy, basin_bottom), (hx, hy, hz), probe=True)
    b.box((-hx, -hy, basin_bottom), (hx, -hy + rim, hz))
    b.box((-hx, hy - rim, basin_bottom), (hx, hy, hz), probe=True)
    col = 0.3 * min(b.e[0], b.e[1]) / 2
    b.box((-col, -col, -hz), (col, col, basin_bottom), probe=True)
    if "dirty" in states:
        b.box(
            (-0.3 * hx, -0.3 * hy, basin_bottom + rim), (0.2 * hx, 0.1 * hy, basin_bottom + 2 * rim)
        )


def _lamp(b: _Builder, states: frozenset[str]) -> None:
    hx, hy, hz = b.h
    base = min(0.04, 0.1 * b.e[2])
    pole = 0.15 * min(b.e[0], b.e[1]) / 2 + 0.005
    shade_lo = hz - 0.35 * b.e[2]
    b.box((-hx, -hy, -hz), (hx, hy, -hz + base))
    b.box((-pole, -pole, -hz + base), (pole, pole, shade_lo), probe=True)
    b.box((-0.8 * hx, -0.8 * hy, shade_lo), (0.8 * hx, 0.8 * hy, hz), probe=True)


def _screen(b: _Builder, states: frozenset[str]) -> None:
    hx, hy, hz = b.h
    t = min(0.04, b.e[1])
    panel_lo = -hz + 0.25 * b.e[2]
    b.box((-hx, -t / 2, panel_lo), (hx, t / 2, hz), probe=True)
    b.box((-0.1 * hx, -t / 2, -hz), (0.1 * hx, t / 2, panel_lo), probe=True)
    b.box((-0.3 * hx, -hy, -hz), (0.3 * hx, hy, -hz + 0.02))


_TEMPLATES: dict[str, Callable[[_Builder, frozenset[str]], None]] = {
    "chair": _chair,
    "stool": _stool,
    "table": _table,
    "desk": _desk,
    "bed": _bed,
    "sofa": _sofa,
    "cabinet": _cabinet,
    "shelf": _shelf,
    "door": _door,
    "toilet": _toilet,
    "sink": _sink,
    "lamp": _lamp,
    "screen": _screen,
}

#: Extents are rounded to this (metres) so the shape cache hits across near-equal boxes.
_EXTENT_QUANTUM = 0.005


@lru_cache(maxsize=4096)
def _cached_shape(
    kind: str, extent: tuple[float, float, float], states: frozenset[str]
) -> TemplateShape:
    b = _Builder(np.array(extent, dtype=np.float64))
    _TEMPLATES[kind](b, states)
    return b.shape()


def build_template(
    kind: str, extent: np.ndarray, states: frozenset[str] = frozenset()
) -> TemplateShape:
    """The shape of template ``kind`` fitted to ``extent`` (3,) in state ``states`` (cached).

    Raises:
        KeyError: an unknown kind (the message lists the known ones).
    """
    if kind not in _TEMPLATES:
        raise KeyError(f"unknown template kind {kind!r}; known kinds: {list(TEMPLATE_KINDS)}")
    e = np.maximum(np.asarray(extent, dtype=np.float64), 0.02)
    q = (np.round(e / _EXTENT_QUANTUM) * _EXTENT_QUANTUM).tolist()
    return _cached_shape(kind, (q[0], q[1], q[2]), frozenset(states))
