r"""Visit sequences: a chained change process for long-term operation.

With :attr:`SynthConfig.visits` ``= T >= 1`` every reference scan is followed by ``T`` visits
(its rescans, in order). Visit ``t + 1`` is drawn from the realised scene of visit ``t``, not
from the reference: the objects stand where the last visit left them, removed ones stay gone,
added ones stay, states carry over, and the context factors of :mod:`vsg_sim.synth.change`
are recomputed on the realised scene before every draw. On top of the context, two effects
that a scene graph cannot show and a robot's history can:

* **habit**: every object draws once, when it enters the scene, a factor
  ``h_i = exp(sigma_h z - sigma_h^2 / 2)``, ``z ~ N(0, 1)`` (mean 1; ``sigma_h`` is
  :attr:`SynthConfig.habit_spread`, 0: none), that multiplies its move and state factors at
  every visit: this chair is moved every day, that lamp never;
* **tidying**: an object displaced from its home (its reference pose, or its pose when it was
  added; by more than 0.1 m, the labels' epsilon) is :attr:`SynthConfig.tidy_factor` times as
  likely to move, and when it moves it is put back home with probability :data:`PUT_BACK`
  (where its footprint fits and its home support stands at its own home).

The per-class scales are solved again at every visit over the scenes' realised objects, so
every visit's class marginals (previous visit -> this visit) match the real 3RScan rates by
construction. The ground truth (:class:`~vsg_sim.synth.ground_truth.PairTruth`) is given per
consecutive pair (previous visit -> visit; the first visit's previous is the reference): exact
probabilities and outcomes of the transition. Every rescan is annotated in 3RScan's full form
against the reference (``rigid`` motions composed over the visits, ``removed`` and
``nonrigid`` since the reference), test rescans included: labels of a pair of two visits are
derived through the reference and need the transforms. The visit times (days since the
reference, cumulative exponential gaps with mean :attr:`SynthConfig.visit_interval_days`) go
to :data:`vsg_sim.data.visits.VISITS_FILE`.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, replace

import numpy as np

from vsg_sim.data.scene import FloatArray, IntArray, RescanAnnotation, Scan, Scene
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.data.visits import VisitTimes
from vsg_sim.synth.change import ChangeProbabilities, ExtraFactors, change_probabilities
from vsg_sim.synth.config import SynthConfig
from vsg_sim.synth.drafts import SceneDraft
from vsg_sim.synth.ground_truth import PairTruth
from vsg_sim.synth.objects import Obj
from vsg_sim.synth.realise import (
    Home,
    PutBack,
    _compact,
    _copy,
    _jitter,
    _pose,
    _realise_rescan,
    _to_scan,
)

#: Probability that a displaced object that moves is put back home (module docstring).
PUT_BACK = 0.6
#: Centroid distance from home beyond which an object counts as displaced (the labels' epsilon).
DISPLACED = 0.1


@dataclass
class _Chain:
    """One scene's state between two visits (``builder.objs``: noise-free, removed ones gone)."""

    draft: SceneDraft
    reference: list[Obj]
    homes: dict[int, Home]  # by instance id; ``support`` is the home support's INSTANCE id
    habit: dict[int, float]  # by instance id
    habit_rng: np.random.Generator
    visit_ids: list[str]
    previous_id: str
    days: list[float]


def _habit(rng: np.random.Generator, spread: float) -> float:
    if spread <= 0:
        return 1.0
    return float(math.exp(spread * float(rng.standard_normal()) - spread * spread / 2))


def _home_of(o: Obj, objs: list[Obj]) -> Home:
    support = objs[o.support].iid if o.support >= 0 else -1
    return Home(o.centroid.copy(), o.yaw, support, o.surface, o.level, o.rel, o.floor_item)


def _start(d: SceneDraft, spread: float) -> _Chain:
    objs = d.builder.objs
    hrng = d.rng.spawn(1)[0]
    habit = {o.iid: _habit(hrng, spread) for o in sorted(objs, key=lambda o: o.iid)}
    homes = {o.iid: _home_of(o, objs) for o in objs}
    reference = [_copy(o) for o in objs]
    return _Chain(d, reference, homes, habit, hrng, list(d.rescan_ids), d.scene_id, [0.0])


def _displaced(chain: _Chain) -> dict[int, Home]:
    """Row -> home (support as a ROW, -1 if gone) of every displaced object of the state."""
    objs = chain.draft.builder.objs
    row_of = {o.iid: k for k, o in enumerate(objs)}
    out: dict[int, Home] = {}
    for k, o in enumerate(objs):
        home = chain.homes[o.iid]
        if o.label != "door" and home.distance(o) > DISPLACED:
            out[k] = replace(home, support=row_of.get(home.support, -1))
    return out


def _extra(chain: _Chain, tidy: float) -> ExtraFactors:
    objs = chain.draft.builder.objs
    displaced = _displaced(chain)
    h = np.array([chain.habit[o.iid] for o in objs])
    t = np.array([tidy if k in displaced else 1.0 for k in range(len(objs))])
    return h * t, np.ones(len(objs)), h


def generate_visits(
    drafts: list[SceneDraft], config: SynthConfig, taxonomy: Taxonomy
) -> tuple[list[Scene], list[PairTruth], VisitTimes]:
    """Realise ``config.visits`` chained visits of every drafted scene (module docstring).

    Returns the scenes (reference + visits in order), the ground truth of every consecutive
    pair and the visit times.
    """
    chains = [_start(d, config.habit_spread) for d in drafts]
    rescans: list[list[Scan]] = [[] for _ in drafts]
    annotations: list[list[RescanAnnotation]] = [[] for _ in drafts]
    truths: list[PairTruth] = []
    quiet = replace(config, scan_noise=0.0)  # the state stays noise-free; scans get the noise
    for t in range(config.visits):
        step = [_step_draft(c, t) for c in chains]
        probs = change_probabilities(
            step,
            taxonomy,
            config.state_change_rate,
            strength=config.context_strength,
            rate_scale=config.class_rate_scale,
            extra=[_extra(c, config.tidy_factor) for c in chains],
        )
        for k, (chain, p) in enumerate(zip(chains, probs, strict=True)):
            scan, ann, truth = _visit(chain, p, config, quiet, taxonomy)
            rescans[k].append(scan)
            annotations[k].append(ann)
            truths.append(truth)
    scenes = []
    for k, chain in enumerate(chains):
        d = chain.draft
        everything = list(range(len(chain.reference)))
        reference = _to_scan(d.scene_id, _compact(chain.reference, everything), taxonomy, None)
        scenes.append(
            Scene(d.scene_id, d.split, reference, tuple(rescans[k]), tuple(annotations[k]))
        )
    times = VisitTimes({c.draft.scene_id: tuple(c.days) for c in chains})
    return scenes, truths, times


def _step_draft(chain: _Chain, t: int) -> SceneDraft:
    """The chain's draft for visit ``t``: one rescan (each object draws its change once)."""
    chain.draft.rescan_ids = [chain.visit_ids[t]]
    return chain.draft


def _visit(
    chain: _Chain,
    p: ChangeProbabilities,
    config: SynthConfig,
    quiet: SynthConfig,
    taxonomy: Taxonomy,
) -> tuple[Scan, RescanAnnotation, PairTruth]:
    """Draw one visit from the chain's state, advance the state, and freeze the visit."""
    d = chain.draft
    visit_id = d.rescan_ids[0]
    rng = d.rng.spawn(1)[0]
    before = d.builder.objs
    n = len(before)
    order = np.argsort([o.iid for o in before], kind="stable")
    ids = np.array([before[i].iid for i in order], dtype=np.int64)
    has_state = np.array([bool(before[i].states) for i in order])
    probs = np.stack([np.where(has_state, p.s[order], 0.0), p.Q[order], p.R[order]], axis=1)
    realised = _realise_rescan(d, p, quiet, taxonomy, rng, PutBack(_displaced(chain), PUT_BACK))
    out, objs, t_scan = realised.outcome, realised.objs, realised.t_scan
    keep = [i for i in range(n) if not out.removed[i]] + list(range(n, len(objs)))
    state = _compact(objs, keep)
    for o in state[len(keep) - (len(objs) - n) :]:  # the added objects: a habit and a home
        chain.habit[o.iid] = _habit(chain.habit_rng, config.habit_spread)
    for o in state:
        if o.iid not in chain.homes:
            chain.homes[o.iid] = _home_of(o, state)
        if o.owner >= 0 and o.home is not None:
            o.pulled = math.hypot(o.centroid[0] - o.home[0], o.centroid[1] - o.home[1]) > 0.05
    builder = copy.copy(d.builder)
    builder.objs = state
    d.builder = builder
    # the scan: the state with scan noise on what did not move in this visit
    moved_now = {objs[i].iid for i in range(n) if out.moved[i]}
    noisy = [_copy(o) for o in state]
    for o in noisy:
        if o.iid not in moved_now:
            _jitter(o, rng, config.scan_noise)
    inv = np.asarray(np.linalg.inv(t_scan), dtype=np.float64)
    scan = _to_scan(visit_id, noisy, taxonomy, inv)
    annotation = _against_reference(chain, state, visit_id, t_scan, inv)
    outcome = np.stack(
        [out.state_changed[order] & has_state, out.moved[order], out.removed[order]], axis=1
    )
    truth = PairTruth(
        chain.previous_id,
        visit_id,
        ids,
        probs,
        has_state,
        outcome,
        np.array(sorted(realised.added), dtype=np.int64),
        t_scan,
    )
    chain.previous_id = visit_id
    gap = float(chain.habit_rng.exponential(config.visit_interval_days))
    chain.days.append(chain.days[-1] + gap)
    return scan, annotation, truth


def _against_reference(
    chain: _Chain, state: list[Obj], visit_id: str, t_scan: FloatArray, inv: FloatArray
) -> RescanAnnotation:
    """3RScan's full-form annotation of a visit: motions, removals, deformations since the
    reference (in the rescan's frame, as ``3RScan.json`` holds them)."""
    now = {o.iid: o for o in state}
    moved: list[int] = []
    motions: list[FloatArray] = []
    nonrigid: list[int] = []
    removed: list[int] = []
    for r in sorted(chain.reference, key=lambda o: o.iid):
        o = now.get(r.iid)
        if o is None:
            removed.append(r.iid)
            continue
        if np.linalg.norm(o.centroid - r.centroid) > 1e-9 or abs(o.yaw - r.yaw) > 1e-9:
            moved.append(r.iid)
            motions.append(inv @ (_pose(o) @ np.linalg.inv(_pose(r))))
        if np.any(np.abs(o.extent - r.extent) > 1e-9):
            nonrigid.append(r.iid)
    ids: IntArray = np.array(moved, dtype=np.int64)
    return RescanAnnotation(
        visit_id,
        "full",
        t_scan,
        ids,
        np.array(motions).reshape(len(moved), 4, 4),
        np.array(nonrigid, dtype=np.int64),
        np.array(removed, dtype=np.int64),
    )
