"""Realisation of rescans: drawing the outcomes and moving, relocating and adding objects.

Realisation: a moved object is displaced by at least :attr:`SynthConfig.min_move` (furniture
slides or turns without interpenetrating where a free pose exists; a pulled-out seat returns
to its home pose; small objects go to another surface); the rigid motion ``M`` (room frame) is
annotated as ``rigid_transform = T_scan^-1 @ M``. Non-moved objects get scan noise under
2 cm. A few new objects are ADDED per rescan (Poisson, :attr:`SynthConfig.added_per_rescan`;
new instance ids). Each rescan has its own frame: ``T_scan`` (yaw + translation) maps it to
the reference (room) frame. Test rescans are annotated in the short form, as in real 3RScan
(the ground truth sidecar still carries their transforms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from vsg_sim.data.scene import (
    BoolArray,
    FloatArray,
    ObjectSet,
    Relationships,
    RescanAnnotation,
    Scan,
    Scene,
)
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.synth.catalogue import LYING, SEATS, SUPPORT_GROUPS
from vsg_sim.synth.change import NON_NEIGHBOUR, NONRIGID_STATE_CLASSES, ChangeProbabilities
from vsg_sim.synth.config import SynthConfig
from vsg_sim.synth.drafts import SceneDraft
from vsg_sim.synth.geometry import footprint_list, rot_z
from vsg_sim.synth.graph import draw_attributes, relationships
from vsg_sim.synth.ground_truth import PairTruth
from vsg_sim.synth.layout import RoomBuilder
from vsg_sim.synth.objects import Obj, Surface, sample_on_surface, set_door_pose, surfaces_of
from vsg_sim.synth.rooms import EXTRAS


def _pose(o: Obj) -> FloatArray:
    t = np.eye(4)
    t[:3, :3] = rot_z(o.yaw)
    t[:3, 3] = o.centroid
    return t


def _copy(o: Obj) -> Obj:
    return replace(o, centroid=o.centroid.copy(), extent=o.extent.copy(), extra=dict(o.extra))


@dataclass
class Outcome:
    removed: BoolArray
    moved: BoolArray
    own_moved: BoolArray
    state_changed: BoolArray


def draw_outcome(d: SceneDraft, p: ChangeProbabilities, rng: np.random.Generator) -> Outcome:
    objs = d.builder.objs
    n = len(objs)
    u = rng.random((n, 3))
    own_removed = u[:, 0] < p.r
    own_moved = u[:, 1] < p.q
    removed = own_removed.copy()
    # supports come first in the cascade: they have no movable support themselves
    sup = np.array(
        [
            o.support if o.support >= 0 and objs[o.support].label not in NON_NEIGHBOUR else -1
            for o in objs
        ]
    )
    if p.follow < 1.0:  # context strength < 1: an object follows its support by chance
        follows = rng.random((n, 2)) < p.follow
        sup_rem = np.where(follows[:, 0], sup, -1)
        sup_move = np.where(follows[:, 1], sup, -1)
    else:  # the default path draws nothing more
        sup_rem = sup_move = sup
    for i in range(n):
        if sup_rem[i] >= 0 and removed[sup_rem[i]]:
            removed[i] = True
    own_moved &= ~removed
    moved = own_moved.copy()
    for i in range(n):
        if sup_move[i] >= 0 and moved[sup_move[i]] and not removed[i]:
            moved[i] = True
    stateful = np.array([bool(o.states) for o in objs])
    changed = stateful & ~removed & (u[:, 2] < p.s)
    door = np.array([o.label == "door" for o in objs])
    changed[door] = own_moved[door]
    return Outcome(removed, moved, own_moved, changed)


def alternative_states(o: Obj, taxonomy: Taxonomy) -> list[str]:
    """The states object ``o`` can change to (none: a drawn state change does not happen)."""
    states = taxonomy.classes[taxonomy.class_id(o.label)].states
    return [x for x in states if frozenset({x}) != o.states]


def _fits_except(b: RoomBuilder, poly: list[tuple[float, float]], skip: set[int]) -> bool:
    return b.fits(poly, ignore=tuple(skip))


def _move_furniture(
    b: RoomBuilder, i: int, rng: np.random.Generator, min_move: float, skip: set[int]
) -> bool:
    """Move floor furniture ``i`` in place (``b.objs`` is the rescan state). True if overlap-free."""
    o = b.objs[i]
    old = (float(o.centroid[0]), float(o.centroid[1]), o.yaw)
    ignore = skip | {i}
    cands: list[tuple[float, float, float]] = []
    if o.owner >= 0 and o.home is not None:
        hx, hy, hyaw = o.home
        if o.pulled and rng.random() < 0.85:
            cands.append((hx, hy, hyaw))
        ox, oy = hx - float(b.objs[o.owner].centroid[0]), hy - float(b.objs[o.owner].centroid[1])
        norm = math.hypot(ox, oy) or 1.0
        for _ in range(8):
            extra = float(rng.uniform(0.3, 0.7))
            turn = float(rng.normal(0.0, 0.4))
            cands.append((hx + ox / norm * extra, hy + oy / norm * extra, hyaw + turn))
    for _ in range(25):
        dist = float(rng.uniform(min_move, 0.9))
        if o.wall >= 0 and rng.random() < 0.7:
            _, u, _, _, _ = b.side(o.wall)
            sgn = 1.0 if rng.random() < 0.5 else -1.0
            cands.append((old[0] + sgn * u[0] * dist, old[1] + sgn * u[1] * dist, old[2]))
        else:
            ang = float(rng.uniform(0, 2 * math.pi))
            dyaw = float(rng.normal(0.0, 0.5 if o.label in SEATS else 0.25))
            cands.append(
                (old[0] + math.cos(ang) * dist, old[1] + math.sin(ang) * dist, old[2] + dyaw)
            )
    for _ in range(25):
        cands.append(
            (
                float(rng.uniform(0.3, b.W - 0.3)),
                float(rng.uniform(0.3, b.D - 0.3)),
                float(rng.uniform(0, 2 * math.pi)),
            )
        )
    first = None
    for x, y, a in cands:
        if math.hypot(x - old[0], y - old[1]) < min_move:
            continue
        first = first or (x, y, a)
        if _fits_except(b, footprint_list(x, y, float(o.extent[0]), float(o.extent[1]), a), ignore):
            o.centroid[:2] = (x, y)
            o.yaw = a
            return True
    x, y, a = first if first is not None else (old[0] + min_move, old[1], old[2])
    o.centroid[:2] = (x, y)
    o.yaw = a
    return False


def _relocate_small(
    b: RoomBuilder, i: int, rng: np.random.Generator, min_move: float, removed: BoolArray
) -> None:
    """Put small object ``i`` somewhere else: another spot of a surface of its kind, or the floor."""
    o = b.objs[i]
    ref = o.centroid.copy()
    groups = EXTRAS.get(o.label, (0.0, {}))[1] or {}
    sup_label = b.objs[o.support].label if o.support >= 0 else ""
    kinds = [g for g, labs in SUPPORT_GROUPS.items() if sup_label in labs]
    options: list[Surface] = []
    for j, s in enumerate(b.objs):
        if j == i or j >= len(removed) or removed[j]:
            continue
        for g in sorted(set(kinds) | set(groups)):
            if g in ("floor", "wall") or s.label not in SUPPORT_GROUPS[g]:
                continue
            options += surfaces_of(s, j, g)
    for _ in range(10):
        if options and (o.surface != "floor" or rng.random() < 0.5):
            surf = options[int(rng.integers(len(options)))]
            pose = sample_on_surface(rng, b.objs, surf, o.extent, exclude=i)
            if pose is None:
                continue
            c, a = pose
            if np.linalg.norm(c - ref) < min_move:
                continue
            o.centroid, o.yaw = c, a
            o.support, o.surface, o.level = surf.support, surf.kind, surf.level
            o.rel = surf.rel if not (surf.rel == "standing on" and o.label in LYING) else "lying on"
            o.floor_item = False
            return
        # floor: any free spot
        x, y = float(rng.uniform(0.3, b.W - 0.3)), float(rng.uniform(0.3, b.D - 0.3))
        a = float(rng.uniform(0, 2 * math.pi))
        poly = footprint_list(x, y, float(o.extent[0]), float(o.extent[1]), a)
        c = np.array([x, y, o.extent[2] / 2])
        if np.linalg.norm(c - ref) >= min_move and b.fits(poly, ignore=(i,), margin=0.0):
            o.centroid, o.yaw = c, a
            o.support, o.surface, o.level, o.floor_item = b.floor, "floor", 0, True
            o.rel = "lying on" if o.label in LYING else "standing on"
            return
    # last resort: a plain shift (rare; may touch a neighbour)
    o.centroid = o.centroid + np.array([min_move * 1.2, 0.0, 0.0])
    o.centroid[0] = min(max(o.centroid[0], 0.1), b.W - 0.1)
    if np.linalg.norm(o.centroid - ref) < min_move:
        o.centroid[0] = ref[0] - min_move * 1.2


def _slide_mounted(b: RoomBuilder, i: int, rng: np.random.Generator, min_move: float) -> None:
    o = b.objs[i]
    _, u, _, _length, _ = b.side(max(o.wall, 0))
    dist = float(rng.uniform(min_move, 0.8))
    for sgn in (1.0, -1.0) if rng.random() < 0.5 else (-1.0, 1.0):
        new = o.centroid[:2] + sgn * u * dist
        if 0.1 < new[0] < b.W - 0.1 or 0.1 < new[1] < b.D - 0.1:
            o.centroid[:2] = new
            return
    o.centroid[:2] = o.centroid[:2] + u * dist


@dataclass(frozen=True)
class _RealisedRescan:
    """One rescan in the room frame (``N`` reference objects).

    Attributes:
        objs: the reference's objects, changed (removed ones still in place, by row), followed
            by the added ones.
        outcome: what was drawn (``state_changed`` cleared where no other state exists).
        motions: reference row -> (4, 4) room-frame motion of every moved object.
        nonrigid: instance ids of the deformed objects; ``added``: those of the new objects.
        t_scan: (4, 4) rescan -> reference transform.
    """

    objs: list[Obj]
    outcome: Outcome
    motions: dict[int, FloatArray]
    nonrigid: list[int]
    added: list[int]
    t_scan: FloatArray


#: Floor objects a person carries (relocated like small objects, not slid like furniture).
_SMALL_FLOOR = frozenset(EXTRAS) - {"trash can", "plant"}


def _is_floor_furniture(b: RoomBuilder, o: Obj) -> bool:
    """Standing on the floor and too big to be carried (it slides or turns instead)."""
    return o.floor_item and o.support == b.floor and o.label not in _SMALL_FLOOR


@dataclass(frozen=True)
class Home:
    """Where an object of a visit sequence belongs (its pose when it entered the scene).

    ``support`` is the row of its home support in the current visit's objects (-1: none or
    gone); the other fields are :class:`~vsg_sim.synth.objects.Obj`'s.
    """

    centroid: FloatArray
    yaw: float
    support: int
    surface: str
    level: int
    rel: str
    floor_item: bool

    def distance(self, o: Obj) -> float:
        """Metres between the object's centroid and its home centroid."""
        return float(np.linalg.norm(o.centroid - self.centroid))


@dataclass(frozen=True)
class PutBack:
    """Displaced objects of a visit sequence that move are put back home with ``probability``
    (``homes``: row -> home of every displaced object)."""

    homes: dict[int, Home]
    probability: float


def _put_back(
    b: RoomBuilder, i: int, home: Home, skip: set[int], min_move: float, removed: BoolArray
) -> bool:
    """Put object ``i`` back at its home pose if it is far enough (a move the labels see) and
    its home is free: floor furniture where its footprint fits, a small object where its home
    support still stands at its own home."""
    o = b.objs[i]
    if home.distance(o) < min_move:
        return False
    if _is_floor_furniture(b, o):
        x, y = float(home.centroid[0]), float(home.centroid[1])
        poly = footprint_list(x, y, float(o.extent[0]), float(o.extent[1]), home.yaw)
        if not _fits_except(b, poly, skip | {i}):
            return False
    elif home.support >= 0 and (home.support >= len(removed) or removed[home.support]):
        return False
    o.centroid = home.centroid.copy()
    o.yaw = home.yaw
    o.support, o.surface, o.level, o.rel = home.support, home.surface, home.level, home.rel
    o.floor_item = home.floor_item
    return True


def _apply_moves(
    b: RoomBuilder,
    ref_objs: list[Obj],
    out: Outcome,
    rng: np.random.Generator,
    min_move: float,
    put_back: PutBack | None = None,
) -> None:
    """Move the objects of ``b.objs`` (the rescan's) that moved: furniture and mounted objects
    first, then the objects riding along on a moved support, then small objects to new places
    (they need the furniture's new poses). ``put_back`` (visit sequences only; ``None`` draws
    nothing more) sends displaced objects home first."""
    objs = b.objs
    skip = {i for i in range(len(objs)) if out.removed[i]}
    for i in skip:
        objs[i].floor_item = False  # removed furniture frees its footprint
    n = len(objs)
    back: set[int] = set()
    if put_back is not None:
        for i in sorted(put_back.homes):
            o = objs[i]
            if not out.own_moved[i] or o.label == "door" or rng.random() >= put_back.probability:
                continue
            small = not _is_floor_furniture(b, o) and o.surface != "wall"
            sup = put_back.homes[i].support
            if small and (sup in put_back.homes or (sup >= 0 and out.moved[sup])):
                continue  # its home support is itself displaced, or moves now
            if _put_back(b, i, put_back.homes[i], skip, min_move, out.removed):
                back.add(i)
    for i in range(n):
        o = objs[i]
        if not out.own_moved[i] or o.label == "door" or i in back:
            continue
        if _is_floor_furniture(b, o):
            _move_furniture(b, i, rng, min_move, skip)
        elif o.surface == "wall" and o.label != "door":
            _slide_mounted(b, i, rng, min_move)
    for i in range(n):  # children ride along with their moved support
        o = objs[i]
        s = o.support
        if out.moved[i] and not out.own_moved[i] and s >= 0:
            m = _pose(objs[s]) @ np.linalg.inv(_pose(ref_objs[s]))
            o.centroid = m[:3, :3] @ o.centroid + m[:3, 3]
            o.yaw += math.atan2(m[1, 0], m[0, 0])
    for i in range(n):
        o = objs[i]
        if (
            out.own_moved[i]
            and i not in back
            and o.label != "door"
            and not (o.surface == "wall")
            and not _is_floor_furniture(b, o)
        ):
            _relocate_small(b, i, rng, min_move, out.removed)


def _apply_state_changes(
    objs: list[Obj], out: Outcome, rng: np.random.Generator, taxonomy: Taxonomy
) -> list[int]:
    """Give every object drawn to change state another state (a door swings to its pose, a
    curtain or blanket deforms); returns the ids of the deformed (nonrigid) objects. An object
    without another state keeps its own: ``out.state_changed`` is cleared for it."""
    nonrigid: list[int] = []
    for i in range(len(objs)):
        o = objs[i]
        if not out.state_changed[i]:
            continue
        others = alternative_states(o, taxonomy)
        if not others:
            out.state_changed[i] = False
            continue
        new = others[int(rng.integers(len(others)))]
        o.states = frozenset({new})
        if o.label == "door":
            set_door_pose(o, new)
        elif o.label in NONRIGID_STATE_CLASSES:
            o.extent = o.extent * np.array([rng.uniform(0.6, 1.4), 1.0, rng.uniform(0.9, 1.05)])
            nonrigid.append(o.iid)
    return nonrigid


def _scan_frame(rng: np.random.Generator) -> FloatArray:
    """(4, 4) a rescan's own frame -> the reference frame: a yaw and a translation."""
    theta = float(rng.uniform(0, 2 * math.pi))
    t_scan = np.eye(4)
    t_scan[:3, :3] = rot_z(theta)
    t_scan[:3, 3] = [
        float(rng.uniform(-2, 2)),
        float(rng.uniform(-2, 2)),
        float(rng.normal(0, 0.02)),
    ]
    return t_scan


def _realise_rescan(
    d: SceneDraft,
    p: ChangeProbabilities,
    config: SynthConfig,
    taxonomy: Taxonomy,
    rng: np.random.Generator,
    put_back: PutBack | None = None,
) -> _RealisedRescan:
    """One rescan, in the room frame: draw the outcome, move, change, jitter and add objects
    (in that order: the random draws are the generator's), then the rescan's frame.
    ``put_back``: a visit sequence's displaced objects (:func:`_apply_moves`)."""
    b = d.builder
    ref_objs = b.objs
    out = draw_outcome(d, p, rng)
    objs = [_copy(o) for o in ref_objs]
    saved_objs, saved_rng = b.objs, b.rng
    b.objs, b.rng = objs, rng  # the builder places into the rescan's objects
    try:
        _apply_moves(b, ref_objs, out, rng, config.min_move, put_back)
        nonrigid = _apply_state_changes(objs, out, rng, taxonomy)
        motions: dict[int, FloatArray] = {}
        for i in range(len(objs)):
            if out.moved[i]:
                motions[i] = _pose(objs[i]) @ np.linalg.inv(_pose(ref_objs[i]))
            elif not out.removed[i]:
                _jitter(objs[i], rng, config.scan_noise)
        added = _add_objects(d, rng, config, taxonomy, out.removed)
    finally:
        b.objs, b.rng = saved_objs, saved_rng
    t_scan = _scan_frame(rng)
    return _RealisedRescan(objs, out, motions, nonrigid, [o.iid for o in added], t_scan)


def _jitter(o: Obj, rng: np.random.Generator, sigma: float) -> None:
    """Scan noise of a non-moved object (centroid < 1.5 cm, yaw ~0.3 degrees, extents ~1%)."""
    if sigma <= 0:
        return
    o.centroid = o.centroid + np.clip(rng.normal(0.0, sigma, 3), -0.015, 0.015)
    o.yaw += float(np.clip(rng.normal(0.0, 0.005), -0.02, 0.02))
    o.extent = o.extent * (1.0 + np.clip(rng.normal(0.0, 0.005, 3), -0.02, 0.02))


def _add_objects(
    d: SceneDraft,
    rng: np.random.Generator,
    config: SynthConfig,
    taxonomy: Taxonomy,
    removed: BoolArray,
) -> list[Obj]:
    """New objects of a rescan (placed in ``d.builder.objs``, which holds the rescan state)."""
    b = d.builder
    labels = list(EXTRAS)
    w = np.array([EXTRAS[x][0] for x in labels])
    added: list[Obj] = []
    k = int(rng.poisson(config.added_per_rescan))
    for _ in range(k):
        lab = labels[int(rng.choice(len(labels), p=w / w.sum()))]
        states = taxonomy.classes[taxonomy.class_id(lab)].states
        st = frozenset({states[int(rng.integers(len(states)))]}) if states else frozenset()
        groups = {g: v for g, v in EXTRAS[lab][1].items() if g != "wall"}
        i = b.place_small(lab, groups, st) if groups else None
        if i is None:
            continue
        o = b.objs[i]
        if o.support >= 0 and o.support < len(removed) and removed[o.support]:
            b.objs.pop()
            continue
        o.iid = d.next_id
        d.next_id += 1
        o.attributes = draw_attributes(rng, o)
        added.append(o)
    return added


def _to_scan(
    scan_id: str, objs: list[Obj], taxonomy: Taxonomy, to_frame: FloatArray | None
) -> Scan:
    """Freeze objects (room frame) into a Scan in the frame ``to_frame`` @ room."""
    n = len(objs)
    order = sorted(range(n), key=lambda i: objs[i].iid)
    pos = {orig: k for k, orig in enumerate(order)}
    centroids = np.array([objs[i].centroid for i in order]).reshape(n, 3)
    yaws = np.array([objs[i].yaw for i in order])
    if to_frame is not None:
        centroids = centroids @ to_frame[:3, :3].T + to_frame[:3, 3]
        yaws = yaws + math.atan2(to_frame[1, 0], to_frame[0, 0])
    attrs = np.zeros((n, taxonomy.num_attributes), dtype=bool)
    for k, i in enumerate(order):
        o = objs[i]
        for cat, v in o.attributes:
            attrs[k, taxonomy.attribute_id(cat, v)] = True
        for v in o.states:
            attrs[k, taxonomy.attribute_id("state", v)] = True
    obj_set = ObjectSet(
        instance_ids=np.array([objs[i].iid for i in order], dtype=np.int64),
        class_ids=np.array([taxonomy.class_id(objs[i].label) for i in order], dtype=np.int64),
        labels=tuple(objs[i].label for i in order),
        attributes=attrs,
        states=tuple(objs[i].states for i in order),
        centroids=np.round(centroids, 6),
        extents=np.round(np.array([objs[i].extent for i in order]).reshape(n, 3), 6),
        rotations=np.array([rot_z(float(a)) for a in yaws]).reshape(n, 3, 3),
    )
    triples = sorted(
        {
            (objs[a].iid, objs[b].iid, taxonomy.relationship_id(name))
            for a, b, name in relationships(objs)
        }
    )
    del pos
    rels = Relationships(
        np.array([t[0] for t in triples], dtype=np.int64),
        np.array([t[1] for t in triples], dtype=np.int64),
        np.array([t[2] for t in triples], dtype=np.int64),
    )
    return Scan(scan_id, obj_set, rels)


def _compact(objs: list[Obj], keep: list[int]) -> list[Obj]:
    """The kept objects with support/owner indices remapped (dropped ones become -1)."""
    remap = {old: new for new, old in enumerate(keep)}
    out = []
    for old in keep:
        o = _copy(objs[old])
        o.support = remap.get(o.support, -1)
        o.owner = remap.get(o.owner, -1)
        out.append(o)
    return out


def realise_scene(
    d: SceneDraft, p: ChangeProbabilities, config: SynthConfig, taxonomy: Taxonomy
) -> tuple[Scene, list[PairTruth]]:
    ref_objs = d.builder.objs
    n = len(ref_objs)
    reference = _to_scan(d.scene_id, _compact(ref_objs, list(range(n))), taxonomy, None)
    order = np.argsort([o.iid for o in ref_objs], kind="stable")
    ids = np.array([ref_objs[i].iid for i in order], dtype=np.int64)
    has_state = np.array([bool(ref_objs[i].states) for i in order])
    probs = np.stack([np.where(has_state, p.s[order], 0.0), p.Q[order], p.R[order]], axis=1)
    rescans, annotations, truths = [], [], []
    for rescan_id in d.rescan_ids:
        rrng = d.rng.spawn(1)[0]
        realised = _realise_rescan(d, p, config, taxonomy, rrng)
        out, objs, t_scan = realised.outcome, realised.objs, realised.t_scan
        # the added objects were appended to ``objs`` by the placement
        keep = [i for i in range(n) if not out.removed[i]] + list(range(n, len(objs)))
        inv = np.asarray(np.linalg.inv(t_scan), dtype=np.float64)
        rescans.append(_to_scan(rescan_id, _compact(objs, keep), taxonomy, inv))
        moved_ids = sorted(ref_objs[i].iid for i in realised.motions)
        by_id = {ref_objs[i].iid: inv @ m for i, m in realised.motions.items()}
        removed_ids = sorted(ref_objs[i].iid for i in range(n) if out.removed[i])
        if d.split == "test":
            ann = RescanAnnotation(
                rescan_id, "short", None, np.array(moved_ids, dtype=np.int64), None,
                np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64),
            )  # fmt: skip
        else:
            ann = RescanAnnotation(
                rescan_id,
                "full",
                t_scan,
                np.array(moved_ids, dtype=np.int64),
                np.array([by_id[i] for i in moved_ids]).reshape(len(moved_ids), 4, 4),
                np.array(sorted(realised.nonrigid), dtype=np.int64),
                np.array(removed_ids, dtype=np.int64),
            )
        annotations.append(ann)
        outcome = np.stack(
            [out.state_changed[order] & has_state, out.moved[order], out.removed[order]], axis=1
        )
        truths.append(
            PairTruth(
                d.scene_id,
                rescan_id,
                ids,
                probs,
                has_state,
                outcome,
                np.array(sorted(realised.added), dtype=np.int64),
                t_scan,
            )
        )
    scene = Scene(d.scene_id, d.split, reference, tuple(rescans), tuple(annotations))
    return scene, truths
