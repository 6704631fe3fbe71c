"""Room layouts of the synthetic 3RScan generator (:mod:`vsg_sim.synth`): the RoomBuilder.

A room is an axis-aligned rectangle ``[0, W] x [0, D]`` (metres, +Z up, floor top at ``z = 0``)
with 4-6 wall segments, a floor, a ceiling, doors (with clearance zones kept free), windows
with curtains, furniture groups (a desk with its chair and devices, a table with chairs, a sofa
with a coffee table and armchairs, a bed with nightstands, a kitchen row, a bathroom set) and
small objects on support surfaces (tops, shelf levels, cabinet interiors, beds and sofas) or on
the floor. Every object is an oriented box (centroid, FULL extents, yaw about +Z).

Floor-standing furniture never interpenetrates: each footprint (a yawed rectangle) is checked
against all others with the separating-axis test before it is accepted
(:meth:`RoomBuilder.fits`); a member of a group that does not fit is dropped.

Objects keep the structure the change process needs: their support (``support``, ``rel``),
the support kind that scales their change rates (``surface``), the desk or table a seat belongs
to and the seat's home pose (``owner``, ``home``), identical sets (``group``)
(:class:`~vsg_sim.synth.objects.Obj`). Sizes and kinds of objects live in
:mod:`vsg_sim.synth.catalogue`, footprints and their overlap test in
:mod:`vsg_sim.synth.geometry`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from vsg_sim.data.scene import FloatArray
from vsg_sim.synth.catalogue import LYING, SIZES, SUPPORT_GROUPS
from vsg_sim.synth.geometry import Poly, as_poly, footprint_list, polygons_overlap
from vsg_sim.synth.objects import Obj, Surface, sample_on_surface, set_door_pose, surfaces_of


@dataclass(frozen=True)
class _Window:
    """Where a window sits, for the objects placed around it (metres, the room frame).

    ``side`` (0 S, 1 E, 2 N, 3 W) and ``wall``, the wall segment object it is in; ``pos`` (2,)
    its centre on the wall line; ``along``, ``normal`` (2,) the side's direction and inward
    normal, ``yaw`` its yaw; ``extent`` (3,) the window's full extents; ``bottom`` the height
    of its bottom edge above the floor.
    """

    side: int
    wall: int
    pos: FloatArray
    along: FloatArray
    normal: FloatArray
    yaw: float
    extent: FloatArray
    bottom: float


# ---------------------------------------------------------------------------------------------
# Room builder
# ---------------------------------------------------------------------------------------------
class RoomBuilder:
    """Places objects in one room; all randomness from ``rng``."""

    def __init__(
        self, rng: np.random.Generator, room_type: str, width: float, depth: float, height: float
    ) -> None:
        self.rng = rng
        self.room_type = room_type
        self.W, self.D, self.H = width, depth, height
        self.objs: list[Obj] = []
        self.obstacles: list[Poly] = []  # door clearance zones
        self.openings: dict[int, list[tuple[float, float]]] = {k: [] for k in range(4)}
        self.mounted: dict[int, list[tuple[float, float, float, float]]] = {k: [] for k in range(4)}
        self.wall_segments: dict[int, list[int]] = {}
        self.floor = -1
        self.ceiling = -1
        self.groups = 0

    # -- geometry of the four sides ---------------------------------------------------------
    def side(self, k: int) -> tuple[FloatArray, FloatArray, FloatArray, float, float]:
        """Corner, along-direction, inward normal, length and yaw of side ``k`` (0 S, 1 E, 2 N, 3 W)."""
        corners = [(0.0, 0.0), (self.W, 0.0), (self.W, self.D), (0.0, self.D)]
        yaw = k * math.pi / 2.0
        u = np.array([math.cos(yaw), math.sin(yaw)])
        n = np.array([-math.sin(yaw), math.cos(yaw)])
        length = self.W if k % 2 == 0 else self.D
        return np.array(corners[k]), u, n, length, yaw

    def wall_of(self, k: int, t: float) -> int:
        """The wall segment object of side ``k`` at distance ``t`` along it."""
        segs = self.wall_segments[k]
        if len(segs) == 1:
            return segs[0]
        corner, u, _, _, _ = self.side(k)
        for s in segs:
            o = self.objs[s]
            along = float((o.centroid[:2] - corner) @ u)
            if abs(t - along) <= o.extent[0] / 2.0 + 1e-9:
                return s
        return segs[-1]

    def add(self, obj: Obj) -> int:
        self.objs.append(obj)
        return len(self.objs) - 1

    def new_group(self) -> int:
        self.groups += 1
        return self.groups

    def size(self, label: str, jitter: float = 0.12) -> FloatArray:
        base = np.array(SIZES[label], dtype=np.float64)
        return base * self.rng.uniform(1.0 - jitter, 1.0 + jitter, size=3)

    # -- checks ------------------------------------------------------------------------------
    def fits(
        self, poly: FloatArray | Poly, ignore: tuple[int, ...] = (), margin: float = 0.01
    ) -> bool:
        """``poly`` lies inside the room and overlaps no floor item nor door clearance zone."""
        pl = as_poly(poly)
        xs, ys = [x for x, _ in pl], [y for _, y in pl]
        if min(xs) < 0.0 or min(ys) < 0.0 or max(xs) > self.W or max(ys) > self.D:
            return False
        poly = pl
        for zone in self.obstacles:
            if polygons_overlap(poly, zone, 0.0):
                return False
        for i, o in enumerate(self.objs):
            if o.floor_item and i not in ignore and polygons_overlap(poly, o.fp(), -margin):
                return False
        return True

    # -- structure ---------------------------------------------------------------------------
    def build_shell(self, split_prob: float) -> None:
        """Floor, ceiling and 4-6 wall segments (a side is split in two with ``split_prob``)."""
        w, d, h = self.W, self.D, self.H
        self.floor = self.add(
            Obj("floor", np.array([w / 2, d / 2, -0.025]), np.array([w, d, 0.05]), 0.0, "", -1)
        )
        self.ceiling = self.add(
            Obj("ceiling", np.array([w / 2, d / 2, h + 0.025]), np.array([w, d, 0.05]), 0.0)
        )
        thick = 0.1
        for k in range(4):
            corner, u, n, length, yaw = self.side(k)
            cuts = [0.0, length]
            if self.rng.random() < split_prob and length > 2.5:
                cuts = [0.0, float(self.rng.uniform(0.35, 0.65) * length), length]
            segs = []
            for a, b in itertools.pairwise(cuts):
                mid = corner + u * (a + b) / 2 - n * thick / 2
                segs.append(
                    self.add(
                        Obj(
                            "wall",
                            np.array([mid[0], mid[1], h / 2]),
                            np.array([b - a, thick, h]),
                            yaw,
                            wall=k,
                        )
                    )
                )
            self.wall_segments[k] = segs

    def free_interval(
        self, k: int, width: float, busy: list[tuple[float, float]], tries: int = 20
    ) -> float | None:
        """A position ``t`` on side ``k`` whose ``width`` interval misses the ``busy`` ones."""
        _, _, _, length, _ = self.side(k)
        if width + 0.2 > length:
            return None
        for _ in range(tries):
            t = float(self.rng.uniform(width / 2 + 0.1, length - width / 2 - 0.1))
            if all(t + width / 2 <= a or t - width / 2 >= b for a, b in busy):
                return t
        return None

    def add_door(self) -> int | None:
        """A door on a random side, with a doorframe (50%) and a clearance zone kept free."""
        k = int(self.rng.integers(4))
        ext = self.size("door", 0.05)
        t = self.free_interval(k, ext[0] + 0.2, self.openings[k])
        if t is None:
            return None
        corner, u, n, _, yaw = self.side(k)
        self.openings[k].append((t - ext[0] / 2 - 0.1, t + ext[0] / 2 + 0.1))
        pos = corner + u * t
        state = self.rng.choice(["closed", "open", "half open/closed"], p=[0.5, 0.3, 0.2])
        door = Obj(
            "door",
            np.zeros(3),
            ext,
            yaw,
            rel="hanging on",
            support=self.wall_of(k, t),
            surface="wall",
            wall=k,
            states=frozenset({str(state)}),
        )
        # hinge at the -u edge; an open door swings into the room
        door.extra = {
            "hx": float(pos[0] - u[0] * ext[0] / 2),
            "hy": float(pos[1] - u[1] * ext[0] / 2),
        }
        door.extra.update({"nx": float(n[0]), "ny": float(n[1]), "z": float(ext[2] / 2)})
        set_door_pose(door, str(state))
        i = self.add(door)
        zone_c = pos + n * 0.55
        self.obstacles.append(footprint_list(zone_c[0], zone_c[1], ext[0] + 0.2, 1.1, yaw))
        if self.rng.random() < 0.5:
            fext = np.array([ext[0] + 0.12, 0.15, ext[2] + 0.06])
            self.add(
                Obj(
                    "doorframe",
                    np.array([pos[0], pos[1], fext[2] / 2]),
                    fext,
                    yaw,
                    rel="attached to",
                    support=self.wall_of(k, t),
                    surface="wall",
                    wall=k,
                )
            )
        return i

    def add_window(self, curtain_prob: float, sill_prob: float, radiator_prob: float) -> None:
        """A window with optional curtains, windowsill and radiator/heater below it."""
        k = int(self.rng.integers(4))
        ext = self.size("window", 0.25)
        ext[2] = min(ext[2], self.H - 1.2)
        t = self.free_interval(k, ext[0] + 0.3, self.openings[k])
        if t is None:
            return
        corner, u, n, _, yaw = self.side(k)
        self.openings[k].append((t - ext[0] / 2 - 0.15, t + ext[0] / 2 + 0.15))
        z0 = float(self.rng.uniform(0.8, 1.0))
        win = _Window(k, self.wall_of(k, t), corner + u * t, u, n, yaw, ext, z0)
        state = self.rng.choice(["closed", "open"], p=[0.8, 0.2])
        self.add(
            Obj(
                "window",
                np.array([win.pos[0], win.pos[1], z0 + ext[2] / 2]),
                ext,
                yaw,
                rel="attached to",
                support=win.wall,
                surface="wall",
                wall=k,
                states=frozenset({str(state)}),
            )
        )
        if self.rng.random() < sill_prob:
            self._add_windowsill(win)
        if self.rng.random() < curtain_prob:
            self._add_curtains(win)
        if self.rng.random() < radiator_prob:
            self._add_radiator(win)

    def _add_windowsill(self, win: _Window) -> None:
        """A sill along the window's bottom edge, sticking 0.22 m into the room."""
        sext = np.array([win.extent[0] + 0.1, 0.22, 0.04])
        c = win.pos + win.normal * 0.11
        self.add(
            Obj(
                "windowsill",
                np.array([c[0], c[1], win.bottom - 0.02]),
                sext,
                win.yaw,
                rel="attached to",
                support=win.wall,
                surface="wall",
                wall=win.side,
            )
        )

    def _add_curtains(self, win: _Window) -> None:
        """A pair of curtains (60%) or one on a random side, sharing one state; a closed
        curtain is drawn wider (it covers the window)."""
        both = self.rng.random() < 0.6
        cstate = str(self.rng.choice(["open", "closed", "half open/closed"], p=[0.6, 0.2, 0.2]))
        cw = float(self.rng.uniform(0.4, 0.7)) * (1.0 if cstate != "closed" else 1.6)
        for sign in (-1.0, 1.0) if both else (float(self.rng.choice([-1.0, 1.0])),):
            c = win.pos + win.along * sign * (win.extent[0] / 2) + win.normal * 0.12
            cext = np.array([cw, 0.08, self.H - 0.25])
            self.add(
                Obj(
                    "curtain",
                    np.array([c[0], c[1], cext[2] / 2 + 0.05]),
                    cext,
                    win.yaw,
                    rel="hanging on",
                    support=win.wall,
                    surface="wall",
                    wall=win.side,
                    states=frozenset({cstate}),
                )
            )

    def _add_radiator(self, win: _Window) -> None:
        """A radiator or heater on the floor below the window, no wider than it, if it fits."""
        label = "radiator" if self.rng.random() < 0.5 else "heater"
        rext = self.size(label)
        rext[0] = min(rext[0], win.extent[0])
        c = win.pos + win.normal * (rext[1] / 2 + 0.03)
        poly = footprint_list(c[0], c[1], rext[0], rext[1], win.yaw)
        if not self.fits(poly):
            return
        states: frozenset[str] = frozenset()
        if label == "heater":
            states = frozenset({str(self.rng.choice(["on", "off"], p=[0.3, 0.7]))})
        self.add(
            Obj(
                label,
                np.array([c[0], c[1], 0.1 + rext[2] / 2]),
                rext,
                win.yaw,
                rel="attached to",
                support=win.wall,
                surface="wall",
                floor_item=True,
                wall=win.side,
                states=states,
            )
        )

    def mount(
        self, label: str, z_range: tuple[float, float], rel: str = "hanging on"
    ) -> int | None:
        """A wall-mounted object (picture, clock, mirror, tv, ...) clear of openings and others."""
        ext = self.size(label)
        for _ in range(6):
            k = int(self.rng.integers(4))
            busy = list(self.openings[k]) + [(a, b) for a, b, _, _ in self.mounted[k]]
            t = self.free_interval(k, ext[0] + 0.1, busy, tries=8)
            if t is None:
                continue
            corner, u, n, _, yaw = self.side(k)
            z = float(self.rng.uniform(*z_range))
            z = min(z, self.H - ext[2] / 2 - 0.05)
            c = corner + u * t + n * (ext[1] / 2 + 0.005)
            self.mounted[k].append((t - ext[0] / 2 - 0.05, t + ext[0] / 2 + 0.05, 0.0, 0.0))
            return self.add(
                Obj(
                    label,
                    np.array([c[0], c[1], z]),
                    ext,
                    yaw,
                    rel=rel,
                    support=self.wall_of(k, t),
                    surface="wall",
                    wall=k,
                )
            )
        return None

    def ceiling_light(self, label: str = "light") -> int:
        ext = self.size(label)
        x = float(self.rng.uniform(0.25, 0.75) * self.W)
        y = float(self.rng.uniform(0.25, 0.75) * self.D)
        state = str(self.rng.choice(["on", "off"], p=[0.35, 0.65]))
        return self.add(
            Obj(
                label,
                np.array([x, y, self.H - ext[2] / 2]),
                ext,
                0.0,
                rel="attached to",
                support=self.ceiling,
                surface="wall",
                states=frozenset({state}),
            )
        )

    # -- floor furniture ---------------------------------------------------------------------
    def against_wall(
        self, label: str, side: int | None = None, t: float | None = None, gap: float = 0.02
    ) -> int | None:
        """Floor furniture with its back to a wall (front = box +y into the room)."""
        ext = self.size(label)
        for attempt in range(25):
            k = int(self.rng.integers(4)) if side is None else side
            corner, u, n, length, yaw = self.side(k)
            if ext[0] + 0.05 > length:
                continue
            tt = t if (t is not None and attempt == 0) else None
            if tt is None:
                tt = float(self.rng.uniform(ext[0] / 2 + 0.02, length - ext[0] / 2 - 0.02))
            c = corner + u * tt + n * (ext[1] / 2 + gap)
            poly = footprint_list(c[0], c[1], ext[0], ext[1], yaw)
            if self.fits(poly):
                return self.add(
                    Obj(
                        label,
                        np.array([c[0], c[1], ext[2] / 2]),
                        ext,
                        yaw,
                        rel="standing on",
                        support=self.floor,
                        floor_item=True,
                        wall=k,
                    )
                )
        return None

    def free_standing(
        self,
        label: str,
        center: tuple[float, float] | None = None,
        yaw: float | None = None,
        tries: int = 25,
        ext: FloatArray | None = None,
    ) -> int | None:
        """Floor furniture anywhere in the room (or exactly at ``center`` if given)."""
        ext = self.size(label) if ext is None else ext
        for _ in range(1 if center is not None else tries):
            if center is None:
                r = 0.5 * math.hypot(ext[0], ext[1])
                if 2 * r + 0.1 >= min(self.W, self.D):
                    r = 0.5 * max(ext[0], ext[1])
                lo_x, hi_x = r + 0.05, self.W - r - 0.05
                lo_y, hi_y = r + 0.05, self.D - r - 0.05
                if lo_x >= hi_x or lo_y >= hi_y:
                    return None
                cx, cy = float(self.rng.uniform(lo_x, hi_x)), float(self.rng.uniform(lo_y, hi_y))
            else:
                cx, cy = center
            a = yaw
            if a is None:
                a = float(self.rng.integers(4)) * math.pi / 2 + float(self.rng.normal(0.0, 0.12))
            poly = footprint_list(cx, cy, ext[0], ext[1], a)
            if self.fits(poly):
                return self.add(
                    Obj(
                        label,
                        np.array([cx, cy, ext[2] / 2]),
                        ext,
                        a,
                        rel="standing on",
                        support=self.floor,
                        floor_item=True,
                    )
                )
        return None

    def relative(
        self, anchor: int, label: str, local: tuple[float, float], dyaw: float
    ) -> int | None:
        """Floor furniture at ``local`` offset in the anchor's frame, yawed by ``dyaw``."""
        a = self.objs[anchor]
        c, s = math.cos(a.yaw), math.sin(a.yaw)
        x = float(a.centroid[0] + c * local[0] - s * local[1])
        y = float(a.centroid[1] + s * local[0] + c * local[1])
        return self.free_standing(label, center=(x, y), yaw=a.yaw + dyaw)

    def seats_at(
        self, table: int, count: int, label: str, pull_prob: float, side_only: bool
    ) -> list[int]:
        """Seats around (or, ``side_only``, in front of) a table/desk, tucked in or pulled out."""
        t = self.objs[table]
        w, d = float(t.extent[0]), float(t.extent[1])
        slots: list[tuple[float, float, float]] = []  # local x, local y of the edge, facing yaw
        if side_only:
            slots.append((0.0, d / 2, math.pi))
        else:
            per_side = max(1, int(w // 0.6))
            for k in range(per_side):
                x = -w / 2 + w * (k + 0.5) / per_side
                slots += [(x, d / 2, math.pi), (x, -d / 2, 0.0)]
            slots += [(w / 2, 0.0, math.pi / 2), (-w / 2, 0.0, -math.pi / 2)]
        order = self.rng.permutation(len(slots))[:count]
        group = self.new_group()
        out = []
        ext0 = self.size(label, 0.04)
        for k in order:
            lx, ly, face = slots[int(k)]
            ext = ext0.copy()
            # outward unit vector of the slot in the table frame
            ox, oy = (0.0, math.copysign(1.0, ly)) if ly != 0.0 else (math.copysign(1.0, lx), 0.0)
            gap = 0.03 + ext[1] / 2
            home = (lx + ox * gap, ly + oy * gap)
            pulled = self.rng.random() < pull_prob
            if pulled:
                extra = float(self.rng.uniform(0.3, 0.6))
                turn = float(self.rng.choice([-1.0, 1.0]) * self.rng.uniform(0.3, 0.8))
            else:
                extra, turn = 0.0, 0.0
            pos = (home[0] + ox * extra, home[1] + oy * extra)
            yaw_local = face + math.pi  # chair front (+y) points to the table
            idx = self.relative(table, label, pos, yaw_local + turn - math.pi)
            if idx is None and pulled:
                pulled = False
                idx = self.relative(table, label, home, yaw_local - math.pi)
            if idx is None:
                continue
            o = self.objs[idx]
            c, s = math.cos(t.yaw), math.sin(t.yaw)
            hx = float(t.centroid[0] + c * home[0] - s * home[1])
            hy = float(t.centroid[1] + s * home[0] + c * home[1])
            o.home = (hx, hy, t.yaw + yaw_local - math.pi)
            o.owner, o.pulled, o.group = table, pulled, group
            out.append(idx)
        return out

    # -- small objects ---------------------------------------------------------------------
    def surfaces(self, groups: dict[str, float]) -> list[tuple[Surface, float]]:
        """Candidate surfaces of the room for the given support groups (with weights)."""
        out: list[tuple[Surface, float]] = []
        for i, o in enumerate(self.objs):
            for g, wgt in groups.items():
                if g in ("floor", "wall") or o.label not in SUPPORT_GROUPS[g]:
                    continue
                for s in surfaces_of(o, i, g):
                    out.append((s, wgt))
        return out

    def place_small(
        self, label: str, groups: dict[str, float], states: frozenset[str]
    ) -> int | None:
        """A small object on one of the allowed support groups (or on the floor / a wall)."""
        cands = self.surfaces(groups)
        weights = [w for _, w in cands]
        floor_w = groups.get("floor", 0.0)
        wall_w = groups.get("wall", 0.0)
        total = sum(weights) + floor_w + wall_w
        if total <= 0:
            return None
        r = self.rng.random() * total
        if r < floor_w or (not cands and floor_w > 0 and r < floor_w + sum(weights)):
            return self.small_on_floor(label, states)
        if r < floor_w + wall_w or not cands:
            i = self.mount(label, (1.0, 1.9))
            if i is not None:
                self.objs[i].states = states
            return i
        r -= floor_w + wall_w
        acc = 0.0
        chosen = cands[-1][0]
        for s, w in cands:
            acc += w
            if r < acc:
                chosen = s
                break
        return self.small_on(label, chosen, states)

    def small_on_floor(self, label: str, states: frozenset[str], tries: int = 15) -> int | None:
        ext = self.size(label)
        for _ in range(tries):
            near = 0
            if self.rng.random() < 0.6:  # near a wall, like most floor clutter
                k = int(self.rng.integers(4))
                corner, u, n, length, yaw = self.side(k)
                t = float(self.rng.uniform(0.3, length - 0.3))
                off = float(self.rng.uniform(0.02, 0.3))
                c = corner + u * t + n * (ext[1] / 2 + off)
                a = yaw
                near = k + 1 if off < 0.08 else 0
            else:
                c = np.array(
                    [self.rng.uniform(0.3, self.W - 0.3), self.rng.uniform(0.3, self.D - 0.3)]
                )
                a = float(self.rng.uniform(0, 2 * math.pi))
            poly = footprint_list(float(c[0]), float(c[1]), ext[0], ext[1], a)
            if self.fits(poly, margin=0.0):
                rel = "lying on" if label in LYING else "standing on"
                return self.add(
                    Obj(
                        label,
                        np.array([c[0], c[1], ext[2] / 2]),
                        ext,
                        a,
                        rel=rel,
                        support=self.floor,
                        floor_item=True,
                        states=states,
                        extra={"near_wall": float(near)},
                    )
                )
        return None

    def small_on(self, label: str, surf: Surface, states: frozenset[str]) -> int | None:
        """Place ``label`` on surface ``surf`` without overlapping its neighbours there."""
        ext = self.size(label)
        pose = sample_on_surface(self.rng, self.objs, surf, ext)
        if pose is None:
            return None
        c, a = pose
        rel = surf.rel
        if rel == "standing on" and label in LYING:
            rel = "lying on"
        return self.add(
            Obj(
                label,
                c,
                ext,
                a,
                rel=rel,
                support=surf.support,
                surface=surf.kind,
                level=surf.level,
                states=states,
            )
        )
