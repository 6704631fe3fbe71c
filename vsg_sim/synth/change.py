r"""The change process of the synthetic generator: known per-object change probabilities.

Change process
--------------
For reference object ``i`` of class ``c`` in scene ``s`` with support ``p(i)`` (the object it
stands on / is inside of, when that one can move), three OWN probabilities are drawn per rescan,
independently across objects and rescans::

    r_i = min(0.95, k^rem_c   * F^rem_i)      own removal
    q_i = min(0.95, k^move_c  * F^move_i)     own move, given the object survives
    s_i = min(0.95, k^state_c * F^state_i)    state change, given it survives (stateful classes)

with multiplicative context factors (constants in this module)::

    F^move_i  = B[room] * a_s * S^move[support kind] * C_i * L_i * N_i
    F^rem_i   = B[room] * a_s * S^rem[support kind] * N_i
    F^state_i = sqrt(B[room] * a_s) * W_i * V_i

* ``B[room]``: room busyness (:data:`ROOM_BUSYNESS`: meeting room, kitchen > ... > bathroom);
* ``a_s``: per-scene activity, log-normal with mean 1 (busy scenes are also more cluttered:
  the scene's object count scales with ``a_s ** 0.3`` and seats are pulled out more often);
* ``S[kind]``: support kind (:data:`SUPPORT_FACTORS`): on a table/desk/counter ("work") far more
  than on storage furniture, on a shelf, a high shelf (> 1.3 m) or inside a cabinet;
* ``C_i``: a seat that belongs to a desk/table and is pulled out or turned is put back
  (:data:`PULLED_OUT_FACTOR`), a tucked-in one rarely moves (:data:`TUCKED_FACTOR`);
* ``L_i = 1 / (1 + 0.25 n_children)``: loaded furniture moves less;
* ``N_i = 1 + 0.08 min(n_neighbours, 6)``: movable objects within 1.5 m make a busy corner;
* ``W_i``: devices (monitor, pc, laptop, lamp, printer) on a desk laid out for work (monitor
  and keyboard) change state more (:data:`WORKSTATION_FACTOR`);
* ``V_i``: "undone" states (messy, open, on, dirty, full, written on, seat up, half open)
  revert more often than settled ones (:data:`REVERT_FACTOR`).

The per-class scales ``k_c`` are solved by bisection over ALL generated reference objects so
that the rescan-weighted mean EFFECTIVE probability of class ``c`` equals its base rate: the
real 3RScan ``per_class_rates`` (:data:`REAL_CLASS_RATES`) or a category default
(:func:`base_rates`). So the class marginals match the real data while, within a class, the
context decides: a graph model can learn the factors, a class prior cannot.

Context strength ``s`` (:attr:`SynthConfig.context_strength`, default 1): every factor
product above is raised to the power ``s`` (``F -> F^s``, the scene activity included) and the
per-class scales are solved again, so the class marginals stay matched at every ``s``; above 1
every factor is stronger. Below 1 an object also follows its support's removal or move (the
two rules below) with probability ``s`` only, so that ``s = 0`` leaves nothing but the class
rates (an object whose support vanished or moved without it stays where it was: the price of
a context-free null set). ``s = 1`` is the calibrated default, bit for bit.

Consistency rules (exact, reflected in the ground truth):

* removal cascades: an object whose support is removed is removed too,
  ``R_i = 1 - (1 - r_i)(1 - R_p(i))``;
* an object rides along with a moved support (and is listed in ``rigid``),
  ``Q_i = 1 - (1 - q_i)(1 - Q_p(i))`` is its probability of a position change given survival;
* a door's state change IS its move (it swings about its hinge: 0/45/90 degrees), so its state
  and position probabilities are the same event;
* state changes of curtains, blankets, towels and bags are deformations, listed in
  ``nonrigid`` (their centroid stays, the extents change); classes whose state change
  probability is not anchored to a real rate are scaled together so that about
  :attr:`SynthConfig.state_change_rate` (21%, the paper's figure) of the objects that carry a
  state in both scans change it.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from vsg_sim.data.scene import BoolArray, FloatArray, IntArray
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.synth.catalogue import SUPPORT_GROUPS
from vsg_sim.synth.config import REAL_CLASS_RATES
from vsg_sim.synth.drafts import SceneDraft

# -- context factors (documented in the module docstring) --------------------------------------
ROOM_BUSYNESS: dict[str, float] = {
    "meeting room": 1.45, "kitchen": 1.3, "living room": 1.15, "office": 1.1, "studio": 1.0,
    "bedroom": 0.8, "bathroom": 0.65,
}  # fmt: skip
#: support kind -> (move factor, removal factor)
SUPPORT_FACTORS: dict[str, tuple[float, float]] = {
    "floor": (1.0, 1.0), "work": (2.0, 1.6), "storage": (0.8, 0.8), "shelf": (0.6, 0.7),
    "high shelf": (0.3, 0.4), "inside": (0.25, 0.3), "soft": (1.2, 1.0), "wall": (1.0, 1.0),
}  # fmt: skip
PULLED_OUT_FACTOR = 3.0
TUCKED_FACTOR = 0.6
WORKSTATION_FACTOR = 2.5
WORKSTATION_DEVICES = frozenset({"monitor", "pc", "laptop", "lamp", "printer"})
REVERT_FACTOR = (1.5, 0.8)  # (undone state, settled state)
UNDONE_STATES = frozenset(
    {"messy", "open", "on", "dirty", "full", "written on", "seat up", "half open/closed"}
)
#: classes whose state change is a deformation (listed in ``nonrigid``).
NONRIGID_STATE_CLASSES = frozenset(
    {"curtain", "shower curtain", "blanket", "towel", "kitchen towel", "bag", "backpack", "sack"}
)
#: per-class state change probabilities (given survival) before the global scaling; classes
#: marked anchored keep their value (it is the real nonrigid rate).
STATE_BASE: dict[str, float] = {
    "curtain": 0.245, "blanket": 0.222, "towel": 0.667, "bag": 0.103,
    "bed": 0.4, "lamp": 0.3, "light": 0.3, "ceiling light": 0.3, "tv": 0.15, "monitor": 0.3,
    "pc": 0.3, "laptop": 0.3, "printer": 0.2, "window": 0.12, "table": 0.2, "desk": 0.25,
    "coffee table": 0.2, "couch table": 0.2, "side table": 0.15, "kitchen counter": 0.25,
    "sink": 0.2, "toilet": 0.3, "trash can": 0.3, "box": 0.12, "clothes": 0.2, "heater": 0.1,
    "stove": 0.1, "whiteboard": 0.3, "shelf": 0.05, "vase": 0.05,
}  # fmt: skip
ANCHORED_STATE = frozenset({"curtain", "blanket", "towel", "bag"})
DEFAULT_STATE_BASE = 0.1
MAX_PROB = 0.95
#: The cap of a class's target rate under :attr:`SynthConfig.class_rate_scale`.
MAX_SCALED_RATE = 0.9


_SMALL_DEFAULT = (0.15, 0.02)
_DEFAULT_RATES: dict[str, tuple[float, float]] = {
    "office chair": (0.5, 0.03), "bed": (0.02, 0.0), "nightstand": (0.05, 0.01),
    "bookshelf": (0.02, 0.0), "sideboard": (0.02, 0.0), "refrigerator": (0.0, 0.0),
    "bathtub": (0.0, 0.0), "washing machine": (0.0, 0.0), "mirror": (0.0, 0.0),
    "whiteboard": (0.0, 0.0), "file cabinet": (0.03, 0.0), "dining table": (0.15, 0.02),
    "ceiling light": (0.0, 0.0), "hanging cabinet": (0.0, 0.0), "rug": (0.05, 0.02),
    "carpet": (0.05, 0.02), "keyboard": (0.1, 0.03), "pc": (0.03, 0.0), "laptop": (0.3, 0.05),
    "microwave": (0.03, 0.0), "kettle": (0.1, 0.02), "toaster": (0.05, 0.02),
    "coffee machine": (0.05, 0.02), "toilet paper": (0.2, 0.05), "shampoo": (0.2, 0.05),
    "jacket": (0.1, 0.08), "shoes": (0.25, 0.05), "backpack": (0.15, 0.06),
}  # fmt: skip


def base_rates(label: str, taxonomy: Taxonomy) -> tuple[float, float]:
    """(moved, removed) base rate of a class: the real 3RScan rate, or a category default.

    Defaults: structure and fixed fixtures never change; listed exceptions in
    ``_DEFAULT_RATES``; other movable objects are small handheld ones (moved 15%, removed 2%).
    """
    if label in REAL_CLASS_RATES:
        _, m, r, _ = REAL_CLASS_RATES[label]
        return m, r
    if label in _DEFAULT_RATES:
        return _DEFAULT_RATES[label]
    cls = taxonomy.classes[taxonomy.class_id(label)]
    if cls.structural or not cls.movable:
        return 0.0, 0.0
    return _SMALL_DEFAULT


#: Context factors that :func:`activity_blind_probabilities` can switch off (set to 1).
CONTEXT_FACTORS: tuple[str, ...] = (
    "room", "support", "seat", "load", "neighbours", "workstation", "revert"
)  # fmt: skip


def context_factors(
    d: SceneDraft, neutral: frozenset[str] = frozenset()
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(N,) move, removal and state context factors of a scene's reference objects; the
    factors named in ``neutral`` (:data:`CONTEXT_FACTORS`) are 1."""
    objs = d.builder.objs
    n = len(objs)
    busy = (1.0 if "room" in neutral else ROOM_BUSYNESS[d.room_type]) * d.activity
    fm = np.full(n, busy)
    fr = np.full(n, busy)
    fs = np.full(n, math.sqrt(busy))
    xy = np.array([o.centroid[:2] for o in objs])
    movable_small = np.array([o.label not in NON_NEIGHBOUR and o.rel != "" for o in objs])
    dist = np.linalg.norm(xy[:, None] - xy[None], axis=2)
    nb = ((dist < 1.5) & movable_small[None, :]).sum(axis=1) - movable_small.astype(int)
    children = np.zeros(n, dtype=int)
    for o in objs:
        if o.support >= 0 and objs[o.support].label not in NON_NEIGHBOUR:
            children[o.support] += 1
    desks_for_work = {
        i
        for i, o in enumerate(objs)
        if o.label in SUPPORT_GROUPS["desk"]
        and {"monitor", "keyboard"} <= {p.label for p in objs if p.support == i}
    }
    if "load" in neutral:
        children[:] = 0
    if "neighbours" in neutral:
        nb[:] = 0
    for i, o in enumerate(objs):
        sm, sr = (1.0, 1.0) if "support" in neutral else SUPPORT_FACTORS[o.surface]
        fm[i] *= sm * (1.0 / (1.0 + 0.25 * children[i])) * (1.0 + 0.08 * min(int(nb[i]), 6))
        fr[i] *= sr * (1.0 + 0.08 * min(int(nb[i]), 6))
        if o.owner >= 0 and "seat" not in neutral:
            fm[i] *= PULLED_OUT_FACTOR if o.pulled else TUCKED_FACTOR
        if (
            o.label in WORKSTATION_DEVICES
            and o.support in desks_for_work
            and "workstation" not in neutral
        ):
            fs[i] *= WORKSTATION_FACTOR
        if o.states and "revert" not in neutral:
            fs[i] *= REVERT_FACTOR[0] if o.states & UNDONE_STATES else REVERT_FACTOR[1]
    return fm, fr, fs


NON_NEIGHBOUR = frozenset(
    {"wall", "floor", "ceiling", "doorframe", "windowsill", "window", "frame"}
)


def solve_scales(
    cls: IntArray, factor: FloatArray, weight: FloatArray, target: FloatArray, eff: Any
) -> FloatArray:
    """Per-class scales ``k`` with weighted mean ``eff(min(0.95, k[cls] * factor))`` = target.

    ``eff`` maps the (M,) own probabilities to effective ones (monotone). Bisection over all
    classes at once; a class whose target cannot be reached ends at the nearest bound.
    Returns the (M,) own probabilities.
    """
    ncls = int(cls.max()) + 1 if len(cls) else 0
    wsum = np.bincount(cls, weights=weight, minlength=ncls)
    fmean = np.bincount(cls, weights=weight * factor, minlength=ncls) / np.maximum(wsum, 1e-12)
    lo = np.zeros(ncls)
    hi = np.where(fmean > 0, 20.0 / np.maximum(fmean, 1e-12), 0.0)
    for _ in range(50):
        mid = (lo + hi) / 2
        p = np.minimum(MAX_PROB, mid[cls] * factor)
        mean = np.bincount(cls, weights=weight * eff(p), minlength=ncls) / np.maximum(wsum, 1e-12)
        below = mean < target
        lo = np.where(below, mid, lo)
        hi = np.where(below, hi, mid)
    k = np.where(target > 0, (lo + hi) / 2, 0.0)
    return np.asarray(np.minimum(MAX_PROB, k[cls] * factor), dtype=np.float64)


@dataclass
class ChangeProbabilities:
    """Own and effective probabilities of all reference objects (flat over scenes), and the
    probability ``follow`` that an object shares its support's removal or move."""

    r: FloatArray
    q: FloatArray
    s: FloatArray
    R: FloatArray
    Q: FloatArray
    follow: float = 1.0


@dataclass(frozen=True)
class _FlatObjects:
    """The reference objects of all scenes in one flat order (M objects), scene after scene.

    Attributes:
        labels: M class labels.
        fm, fr, fs: (M,) move, removal and state context factors (raised to the strength).
        weight: (M,) rescans of the object's scene (each rescan draws the object's change).
        support: (M,) flat row of the movable support, -1 for none (floor, walls, ...).
        stateful: (M,) the object carries a state; ``door``: (M,) it is a door.
        offsets: (S + 1,) first flat row of every scene, then M.
    """

    labels: list[str]
    fm: FloatArray
    fr: FloatArray
    fs: FloatArray
    weight: FloatArray
    support: IntArray
    stateful: BoolArray
    door: BoolArray
    offsets: list[int]


#: Per scene, (N,) multipliers of the move, removal and state factors of its objects (a visit
#: sequence's habit and tidy factors, :mod:`vsg_sim.synth.visits`).
ExtraFactors = tuple[FloatArray, FloatArray, FloatArray]


def _flatten(
    drafts: list[SceneDraft],
    neutral: frozenset[str],
    strength: float,
    extra: list[ExtraFactors] | None = None,
) -> _FlatObjects:
    """The context factors and support structure of every scene's objects, concatenated."""
    labels: list[str] = []
    fm_l, fr_l, fs_l, w_l, sup_l, stateful_l, door_l = [], [], [], [], [], [], []
    offsets = [0]
    for k, d in enumerate(drafts):
        fm, fr, fs = context_factors(d, neutral)
        if strength != 1.0:  # the default path stays bit-identical
            fm, fr, fs = fm**strength, fr**strength, fs**strength
        if extra is not None:
            fm, fr, fs = fm * extra[k][0], fr * extra[k][1], fs * extra[k][2]
        fm_l.append(fm)
        fr_l.append(fr)
        fs_l.append(fs)
        w_l.append(np.full(len(fm), float(len(d.rescan_ids))))
        objs = d.builder.objs
        base = offsets[-1]
        sup_rows = [
            base + o.support
            if o.support >= 0 and objs[o.support].label not in NON_NEIGHBOUR
            else -1
            for o in objs
        ]
        sup_l.append(np.array(sup_rows, dtype=np.int64))
        stateful_l.append(np.array([bool(o.states) for o in objs]))
        door_l.append(np.array([o.label == "door" for o in objs]))
        labels += [o.label for o in objs]
        offsets.append(base + len(objs))
    return _FlatObjects(
        labels=labels,
        fm=np.concatenate(fm_l),
        fr=np.concatenate(fr_l),
        fs=np.concatenate(fs_l),
        weight=np.concatenate(w_l),
        support=np.concatenate(sup_l),
        stateful=np.concatenate(stateful_l),
        door=np.concatenate(door_l),
        offsets=offsets,
    )


def _solve_removal_and_move(
    flat: _FlatObjects, cls: IntArray, rates: FloatArray, follow: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(M,) own removal ``r``, own move ``q`` and effective ``R``, ``Q`` of every object.

    ``cls`` (M,) class index of every object, ``rates`` (C, 2) the (moved, removed) base rate
    of every class. Two passes: the classes of objects on a movable support are solved after
    all others, so that their supports' effective probabilities are known.
    """
    fm, fr, w, sup = flat.fm, flat.fr, flat.weight, flat.support
    n = len(flat.labels)
    is_child = sup >= 0
    child_cls = np.unique(cls[is_child])
    first = ~np.isin(cls, child_cls)
    R = np.zeros(n)
    Q = np.zeros(n)
    r = np.zeros(n)
    q = np.zeros(n)
    for sel in (first, ~first):
        idx = np.flatnonzero(sel)
        if not len(idx):
            continue
        c = cls[idx]
        has_sup = sup[idx] >= 0
        r_sup = np.where(has_sup, R[np.maximum(sup[idx], 0)], 0.0)
        q_sup = np.where(has_sup, Q[np.maximum(sup[idx], 0)], 0.0)
        if follow != 1.0:  # the default path stays bit-identical
            # P(support moved | the object survives), when it follows with probability c
            q_sup = follow * (1.0 - r_sup) * q_sup / (1.0 - follow * r_sup)
            r_sup = follow * r_sup
        # remap class ids to a compact range for the solver
        uniq, cc = np.unique(c, return_inverse=True)

        def eff_r(p: FloatArray, r_sup: FloatArray = r_sup) -> FloatArray:
            return 1.0 - (1.0 - p) * (1.0 - r_sup)

        r[idx] = solve_scales(cc, fr[idx], w[idx], rates[uniq, 1], eff_r)
        R[idx] = eff_r(r[idx])
        surv = 1.0 - R[idx]

        def eff_m(p: FloatArray, surv: FloatArray = surv, q_sup: FloatArray = q_sup) -> FloatArray:
            return surv * (1.0 - (1.0 - p) * (1.0 - q_sup))

        q[idx] = solve_scales(cc, fm[idx], w[idx], rates[uniq, 0], eff_m)
        Q[idx] = 1.0 - (1.0 - q[idx]) * (1.0 - q_sup)
    return r, q, R, Q


def change_probabilities(
    drafts: list[SceneDraft],
    taxonomy: Taxonomy,
    state_rate: float,
    neutral: frozenset[str] = frozenset(),
    strength: float = 1.0,
    extra: list[ExtraFactors] | None = None,
    rate_scale: float = 1.0,
) -> list[ChangeProbabilities]:
    """Per scene: own and effective probabilities, normalised per class over all scenes.

    ``strength`` is the context strength ``s``: every object's context factors are raised to
    the power ``s`` before the per-class scales are solved, and below 1 an object follows its
    support's removal or move with probability ``s`` only (module docstring; 1: unchanged,
    0: the class rates alone). ``extra`` multiplies the (raised) factors of every scene's
    objects before the scales are solved, so the class marginals stay matched. ``rate_scale``
    (:attr:`SynthConfig.class_rate_scale`) multiplies every class's target rates (moved,
    removed, state change; each capped at :data:`MAX_SCALED_RATE`) before the scales are
    solved: a per-class rate shift (1: unchanged, bit for bit).
    """
    follow = min(1.0, strength)
    flat = _flatten(drafts, neutral, strength, extra)
    names = sorted(set(flat.labels))
    index = {x: i for i, x in enumerate(names)}
    cls = np.array([index[x] for x in flat.labels], dtype=np.int64)
    rates = np.array([base_rates(x, taxonomy) for x in names]).reshape(-1, 2)
    if rate_scale != 1.0:  # the default path stays bit-identical
        rates = np.minimum(MAX_SCALED_RATE, rates * rate_scale)
    r, q, R, Q = _solve_removal_and_move(flat, cls, rates, follow)
    door = flat.door
    s = _state_probabilities(
        names, cls, flat.fs, flat.weight * (1.0 - R), flat.stateful & ~door, state_rate, rate_scale
    )
    s[door] = q[door]
    out = []
    for a, b in itertools.pairwise(flat.offsets):
        out.append(ChangeProbabilities(r[a:b], q[a:b], s[a:b], R[a:b], Q[a:b], follow))
    return out


def _state_probabilities(
    names: list[str],
    cls: IntArray,
    fs: FloatArray,
    weight: FloatArray,
    stateful: BoolArray,
    state_rate: float,
    rate_scale: float = 1.0,
) -> FloatArray:
    """State change probabilities: anchored classes keep their base, the rest share a scale so
    that the weighted mean over stateful objects is ``state_rate``; then every class's target
    times ``rate_scale`` (capped at :data:`MAX_SCALED_RATE`)."""
    n = len(cls)
    s = np.zeros(n)
    idx = np.flatnonzero(stateful)
    if not len(idx):
        return s
    base = np.array([STATE_BASE.get(x, DEFAULT_STATE_BASE) for x in names])
    anchored = np.array([x in ANCHORED_STATE for x in names])
    c = cls[idx]
    wc = np.bincount(c, weights=weight[idx], minlength=len(names))
    total = wc.sum()
    a_mass = float((wc * base * anchored).sum())
    f_mass = float((wc * base * ~anchored).sum())
    lam = max(0.0, (state_rate * total - a_mass) / f_mass) if f_mass > 0 else 0.0
    target = np.where(anchored, base, np.minimum(0.9, lam * base))
    if rate_scale != 1.0:
        target = np.minimum(MAX_SCALED_RATE, target * rate_scale)
    uniq, cc = np.unique(c, return_inverse=True)
    s[idx] = solve_scales(cc, fs[idx], weight[idx], target[uniq], lambda p: p)
    return s
