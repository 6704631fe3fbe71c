"""Paired comparison of two benchmark runs over the same trials (e.g. two checkpoints).

    python benchmarks/compare_runs.py RUN_A RUN_B [--planners vsg,expected_distance,adaptive]
        [--seed 0]

RUN_A and RUN_B are output folders of ``python -m vsg_sim.benchmark`` (their ``results.json``)
run with the same data, split, seed and protocol, so that every (pair, n) trial is the same
episode in both; only the inputs of the planners differ (``--checkpoint``). Coverage and the
oracle read no model, so they must agree trial for trial: the script checks it and refuses
otherwise. For every planner it prints, with 95% percentile intervals of a seeded
scene-clustered bootstrap (the benchmark's, :class:`vsg_sim.stats.ClusterBootstrap`: each
replicate draws the trials' scenes with replacement and keeps all their trials; drawn once, so
every planner's figures rest on the same resampled scenes):

* the difference of the share of the possible saving over Coverage, A - B, in points;
* the metres A saves over B per trial (positive: A drives less).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from vsg_sim.benchmark.metrics import REPLICATES, Estimate, bootstrap
from vsg_sim.stats import ClusterBootstrap

FloatArray = NDArray[np.float64]
Trial = tuple[int, int]


def load_distances(run: Path) -> dict[str, dict[Trial, float]]:
    """{planner: {(pair, n): distance or NaN}} from a run folder's ``results.json``."""
    path = run / "results.json"
    try:
        episodes = json.loads(path.read_text())["episodes"]
    except (OSError, ValueError, KeyError) as exc:
        raise SystemExit(f"{path}: not a benchmark results file ({exc})") from None
    out: dict[str, dict[Trial, float]] = {}
    for ep in episodes:
        d = float(ep["distance"]) if ep["success"] else float("nan")
        out.setdefault(ep["planner"], {})[(int(ep["pair"]), int(ep["n"]))] = d
    return out


def load_scenes(run: Path) -> dict[Trial, str]:
    """{(pair, n): scene id} from a run folder's ``results.json``."""
    path = run / "results.json"
    try:
        episodes = json.loads(path.read_text())["episodes"]
        return {(int(ep["pair"]), int(ep["n"])): str(ep["scene_id"]) for ep in episodes}
    except (OSError, ValueError, KeyError) as exc:
        raise SystemExit(f"{path}: not a benchmark results file ({exc})") from None


def trial_bootstrap(
    a: dict[str, dict[Trial, float]], scenes: dict[Trial, str], rng: np.random.Generator
) -> ClusterBootstrap:
    """The scene-clustered bootstrap over the trials of run A's Coverage, in their order."""
    if "coverage" not in a:
        raise SystemExit("planner 'coverage' is not in both runs")
    return ClusterBootstrap([scenes[t] for t in sorted(a["coverage"])], rng, REPLICATES)


def aligned(
    a: dict[str, dict[Trial, float]], b: dict[str, dict[Trial, float]], planner: str
) -> tuple[FloatArray, FloatArray]:
    """(T,) distances of one planner in both runs over their common trials, in one order."""
    if planner not in a or planner not in b:
        raise SystemExit(f"planner {planner!r} is not in both runs")
    trials = sorted(set(a[planner]) & set(b[planner]))
    return (
        np.array([a[planner][t] for t in trials], dtype=float),
        np.array([b[planner][t] for t in trials], dtype=float),
    )


def compare(
    a: dict[str, dict[Trial, float]],
    b: dict[str, dict[Trial, float]],
    planner: str,
    resampling: ClusterBootstrap,
) -> tuple[Estimate, Estimate]:
    """(share-of-saving difference A - B, metres A saves over B per trial), with intervals
    from ``resampling`` (:func:`trial_bootstrap`)."""
    cov_a, cov_b = aligned(a, b, "coverage")
    ora_a, ora_b = aligned(a, b, "oracle")
    if not (
        np.allclose(cov_a, cov_b, equal_nan=True) and np.allclose(ora_a, ora_b, equal_nan=True)
    ):
        raise SystemExit("coverage or oracle differ between the runs: not the same trials")
    pa, pb = aligned(a, b, planner)
    if not len(pa) == len(cov_a) == resampling.units:
        raise SystemExit(f"{planner}: the runs hold different trials")
    ok = np.isfinite(pa) & np.isfinite(pb) & np.isfinite(cov_a) & np.isfinite(ora_a)
    pa, pb, c, o = pa[ok], pb[ok], cov_a[ok], ora_a[ok]

    def share_diff(i: NDArray[np.int64]) -> float:
        possible = float((c[i] - o[i]).sum())
        return float((pb[i] - pa[i]).sum()) / possible if possible > 1e-9 else float("nan")

    share = bootstrap(share_diff, resampling, ok)
    metres = bootstrap(lambda i: float(np.mean(pb[i] - pa[i])), resampling, ok)
    return share, metres


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_a", type=Path)
    p.add_argument("run_b", type=Path)
    p.add_argument("--planners", default="vsg,expected_distance,adaptive")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    a, b = load_distances(args.run_a), load_distances(args.run_b)
    scenes = load_scenes(args.run_a)
    if any(scenes.get(t, s) != s for t, s in load_scenes(args.run_b).items()):
        raise SystemExit("the runs put the same trial in different scenes: not the same trials")
    boot = trial_bootstrap(a, scenes, np.random.default_rng(args.seed))
    iv = boot.describe()
    print(
        f"A = {args.run_a}, B = {args.run_b}; 95% intervals: {iv['method']}, "
        f"{iv['clusters']} scenes, {iv['trials']} trials, {iv['replicates']} replicates, "
        f"seed {args.seed}, paired"
    )
    print(
        "| planner | share of possible saving, A - B | metres A saves over B per trial "
        "| trials | scenes |"
    )
    print("|---|---|---|---|---|")
    for planner in args.planners.split(","):
        share, metres = compare(a, b, planner.strip(), boot)
        print(
            f"| {planner} | {100 * share.value:+.1f} pp [{100 * share.low:+.1f}, {100 * share.high:+.1f}] "
            f"| {metres.value:+.3f} [{metres.low:+.3f}, {metres.high:+.3f}] | {share.trials} "
            f"| {share.scenes} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
