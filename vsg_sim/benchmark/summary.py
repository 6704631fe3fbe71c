"""Every figure of a benchmark run, from its episode results (plain data in, plain data out).

Figures are defined in :mod:`vsg_sim.benchmark.metrics`; :func:`summarise` computes them per
planner and n, against Coverage and for our planner against VSG-Planner, with 95% intervals of
one seeded scene-clustered bootstrap shared by every figure (paired; :mod:`vsg_sim.stats`).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from typing import Any

import numpy as np

from vsg_sim.benchmark import metrics as bm
from vsg_sim.benchmark.config import (
    CEILING_PLANNER,
    JOINT_CEILING_PLANNER,
    NOISE_FIELDS,
    OWN_PLANNER,
    BenchmarkConfig,
    EpisodeResult,
    PairJob,
)
from vsg_sim.stats import ClusterBootstrap


def _distance_table(
    results: Sequence[EpisodeResult], planners: Sequence[str]
) -> tuple[list[int], list[str], dict[str, np.ndarray]]:
    """Trials (pair, n) in order: their n, their scene ids and, per planner, D per trial (nan
    when not successful)."""
    trials = sorted({(r.pair, r.n) for r in results})
    index = {t: i for i, t in enumerate(trials)}
    scene = {(r.pair, r.n): r.scene_id for r in results}
    table = {p: np.full(len(trials), np.nan) for p in planners}
    for r in results:
        if r.success:
            table[r.planner][index[(r.pair, r.n)]] = r.distance
    return [t[1] for t in trials], [scene[t] for t in trials], table


def summarise(results: Sequence[EpisodeResult], config: BenchmarkConfig) -> dict[str, Any]:
    """Every figure of the benchmark (see :mod:`vsg_sim.benchmark.metrics`).

    One generator seeded with the run's seed draws the scene-clustered bootstrap replicates
    once; every interval below is computed on those same replicates (paired), so the same seed
    gives the same intervals. ``intervals`` records the method, the unit, the numbers of
    clusters, trials and replicates."""
    planners = list(config.planners)
    ns, scenes, table = _distance_table(results, planners)
    boot = ClusterBootstrap(scenes, np.random.default_rng(config.seed), replicates=bm.REPLICATES)
    out: dict[str, Any] = {
        "protocol": config.protocol.describe(),
        "trials": len(ns),
        "pairs": len({r.pair for r in results}),
        "scenes": boot.clusters,
        "intervals": {**boot.describe(), "seed": config.seed},
        "episodes": len(results),
        "distance_to_n": _per_n(table, np.array(ns), planners, config.n_values),
        "success_rate": {p: round(float(np.isfinite(table[p]).mean()), 4) for p in planners},
        "mean_episode_wall_ms": {
            p: round(1000 * float(np.mean([r.wall_s for r in results if r.planner == p])), 2)
            for p in planners
        },
    }
    noise = {n: getattr(config, n) for n in NOISE_FIELDS if getattr(config, n)}
    if noise:  # only with noise: noise-free summaries stay as before issue 24
        out["noise"] = noise
    if "coverage" in table:
        out["vs_coverage"] = _vs_coverage(table, planners, boot)
    if OWN_PLANNER in table and "vsg" in table:
        out["own_vs_vsg"] = _own_vs_vsg(table, boot)
    if OWN_PLANNER in table and "expected_distance" in table and OWN_PLANNER != "expected_distance":
        # what the observation updates buy over the same planner with fixed probabilities
        out["own_vs_expected_distance"] = {
            "metres_saved_per_trial": bm.paired_difference(
                table[OWN_PLANNER], table["expected_distance"], boot
            ).as_dict()
        }
    challengers = _challengers(planners)
    if OWN_PLANNER in table and challengers:
        out["vs_own"] = {p: _vs_own(table[p], table[OWN_PLANNER], boot) for p in challengers}
    if CEILING_PLANNER in table and "coverage" in table:
        out["vs_ceiling"] = _vs_ceiling(results, table, planners, boot)
    return out


#: Planners compared with the project's own elsewhere in the summary (or its baseline).
_REPORTED_AGAINST_OWN = frozenset({OWN_PLANNER, "coverage", "vsg", "expected_distance"})


def _challengers(planners: Sequence[str]) -> list[str]:
    """The run's other planners that read no ground truth: each is compared with the
    project's own, paired (can it beat it with what a robot knows?)."""
    from vsg_sim.planners.registry import planner_class

    return [
        p
        for p in planners
        if p not in _REPORTED_AGAINST_OWN and not planner_class(p).reads_ground_truth
    ]


def _vs_own(challenger: np.ndarray, own: np.ndarray, boot: ClusterBootstrap) -> dict[str, Any]:
    """Metres ``challenger`` saves over the own planner per trial (positive: it drives less)
    and the share of trials where it is shorter, paired on the same resampled scenes."""
    shorter, ties = bm.share_shorter(challenger, own, boot)
    return {
        "metres_saved_per_trial": bm.paired_difference(challenger, own, boot).as_dict(),
        "shorter": shorter.as_dict(),
        "ties": round(ties, 4),
    }


def _info_per_trial(results: Sequence[EpisodeResult], planner: str, key: str) -> np.ndarray:
    """(T,) ``info[key]`` of ``planner``'s episode per trial, in :func:`_distance_table`'s
    order (``nan`` where absent or ``None``)."""
    trials = sorted({(r.pair, r.n) for r in results})
    index = {t: i for i, t in enumerate(trials)}
    out = np.full(len(trials), np.nan)
    for r in results:
        if r.planner == planner and r.info.get(key) is not None:
            out[index[(r.pair, r.n)]] = float(r.info[key])
    return out


def _vs_ceiling(
    results: Sequence[EpisodeResult],
    table: dict[str, np.ndarray],
    planners: list[str],
    boot: ClusterBootstrap,
) -> dict[str, Any]:
    """Each planner's share of the ACHIEVABLE saving, ``sum(D_cov - D_p) / sum(D_cov -
    D_ceiling)``, over the trials where the ceiling's DP was exact, beside its share of the
    clairvoyant saving (the oracle's) on the same trials; the ceiling's distance on a trial is
    what it drove there (one realisation), so a planner can exceed 1 on few trials.

    With the joint-law planner in the run, also the share of the saving that the joint law's
    optimum allows in expectation: its DP value per trial (``info["expected_distance"]``, the
    expected metres over the generator's sampled futures) replaces D_ceiling."""
    exact = _info_per_trial(results, CEILING_PLANNER, "exact") == 1.0
    ceiling = np.where(exact, table[CEILING_PLANNER], np.nan)
    cov = table["coverage"]
    joint = None
    if JOINT_CEILING_PLANNER in table:
        joint = np.where(
            exact, _info_per_trial(results, JOINT_CEILING_PLANNER, "expected_distance"), np.nan
        )
    out: dict[str, Any] = {
        "ceiling": CEILING_PLANNER,
        "exact_trials": int(exact.sum()),
        "exact_scenes": int(np.unique(boot.codes[exact]).size),
        "planners": {},
    }
    if joint is not None:
        ok = np.isfinite(joint)
        out["mean_expected_optimum"] = {
            "trials": int(ok.sum()),
            "independent": _mean(
                _info_per_trial(results, CEILING_PLANNER, "expected_distance")[ok]
            ),
            "joint": _mean(joint[ok]),
            "coverage_driven": _mean(cov[ok]),
        }
    for p in planners:
        if p in ("coverage", CEILING_PLANNER):
            continue
        entry = {"achievable_saving_fraction": bm.saving_fraction(table[p], cov, ceiling, boot)}
        if joint is not None:
            entry["joint_achievable_saving_fraction"] = bm.saving_fraction(
                table[p], cov, joint, boot
            )
        if "oracle" in table:
            oracle = np.where(exact, table["oracle"], np.nan)
            entry["clairvoyant_saving_fraction"] = bm.saving_fraction(table[p], cov, oracle, boot)
        out["planners"][p] = {k: v.as_dict() for k, v in entry.items()}
    return out


def _mean(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return round(float(x.mean()), 4) if x.size else None


def _per_n(
    table: dict[str, np.ndarray], ns: np.ndarray, planners: list[str], n_values: Sequence[int]
) -> dict[str, dict[str, Any]]:
    """Per planner and n: trials, success, mean / std and quartiles of the distance."""
    per_n: dict[str, dict[str, Any]] = defaultdict(dict)
    for p in planners:
        for n in n_values:
            sel = ns == n
            if not sel.any():
                continue
            d = table[p][sel]
            ok = d[np.isfinite(d)]
            quartiles = np.percentile(ok, [25, 50, 75]) if ok.size else [None] * 3
            per_n[p][str(n)] = {
                "trials": int(sel.sum()),
                "success": round(float(np.isfinite(d).mean()), 4),
                "mean": round(float(ok.mean()), 3) if ok.size else None,
                "std": round(float(ok.std()), 3) if ok.size else None,
                "q25": None if quartiles[0] is None else round(float(quartiles[0]), 3),
                "median": None if quartiles[1] is None else round(float(quartiles[1]), 3),
                "q75": None if quartiles[2] is None else round(float(quartiles[2]), 3),
            }
    return per_n


def _vs_coverage(
    table: dict[str, np.ndarray], planners: list[str], boot: ClusterBootstrap
) -> dict[str, Any]:
    """Each planner against Coverage: shorter, ties, speed-ups, share of the possible saving."""
    cov = table["coverage"]
    vs: dict[str, Any] = {}
    for p in planners:
        if p == "coverage":
            continue
        share, ties = bm.share_shorter(table[p], cov, boot)
        sp = bm.speedups(table[p], cov, boot)
        entry: dict[str, Any] = {
            "shorter_than_coverage": share.as_dict(),
            "ties_with_coverage": ties,
            "speedup_ratio_mean": sp["ratio_mean"].as_dict(),
            "speedup_percent_mean": sp["percent_mean"].as_dict(),
            "speedup_percent_of_sums": sp["percent_of_sums"].as_dict(),
        }
        if "oracle" in table:
            entry["saving_fraction"] = bm.saving_fraction(
                table[p], cov, table["oracle"], boot
            ).as_dict()
        vs[p] = entry
    return vs


def _own_vs_vsg(table: dict[str, np.ndarray], boot: ClusterBootstrap) -> dict[str, Any]:
    """The project's planner against VSG-Planner: metres saved, shorter, saving share."""
    own, vsg = table[OWN_PLANNER], table["vsg"]
    out: dict[str, Any] = {
        "metres_saved_per_trial": bm.paired_difference(own, vsg, boot).as_dict(),
        "shorter_than_vsg": bm.share_shorter(own, vsg, boot)[0].as_dict(),
    }
    if "oracle" in table and "coverage" in table:
        out["saving_fraction_difference"] = bm.saving_fraction_difference(
            own, vsg, table["coverage"], table["oracle"], boot
        ).as_dict()
    return out


def detectability(jobs: Sequence[PairJob]) -> dict[str, Any]:
    """How many of the played pairs' changes no planner could find: per scene and in all.

    A change counts when it is of a kind the protocol counts; it is detectable when the
    noiseless sensor sees it from some viewpoint the base can reach. Distances to n count
    detectable changes only, for every planner and the oracle alike, and a pair plays the n up
    to its detectable changes. Jobs planned before the counts were recorded (-1) are left out.
    """
    measured = [j for j in jobs if j.counted_changes >= 0]
    per_scene: dict[str, dict[str, int]] = {}
    for j in measured:
        s = per_scene.setdefault(j.scene_id, {"pairs": 0, "counted": 0, "detectable": 0})
        s["pairs"] += 1
        s["counted"] += j.counted_changes
        s["detectable"] += j.detectable_changes
    counted = sum(s["counted"] for s in per_scene.values())
    detectable = sum(s["detectable"] for s in per_scene.values())
    return {
        "pairs": len(measured),
        "counted": counted,
        "detectable": detectable,
        "undetectable_share": round(1 - detectable / counted, 4) if counted else None,
        "scenes_with_undetectable": sum(s["detectable"] < s["counted"] for s in per_scene.values()),
        "per_scene": per_scene,
    }
