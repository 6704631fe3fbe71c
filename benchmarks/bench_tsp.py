"""TSP optimality gap / speed, and planners on synthetic problems (no physics).

    .venv/bin/python benchmarks/bench_tsp.py --section tsp          # gap + time of the solvers
    .venv/bin/python benchmarks/bench_tsp.py --section planners     # coverage vs vsg vs ours
    .venv/bin/python benchmarks/bench_tsp.py --quick                # both, small budgets

TSP: random Euclidean open paths (uniform in a 20 m square, seeded). Up to 12 targets the gap
is against the exact DP; at 20/50/100 against the best known tour: the best of ``--ref-runs``
OR-Tools GLS runs of ``--ref-time`` seconds and of every method measured. Medians over
instances. Timings are wall clock on a shared 2-core machine: treat them as indicative.

Planners: :func:`planners.synthetic.random_problem` (random points, Beta-distributed true
probabilities, calibrated Bernoulli ground truth; ``noise`` is logit noise on the probabilities
the planners see). Only trials with at least ``n`` changes count. Reported, with bootstrap 95%
CIs over trials: the share of trials where vsg is shorter than coverage, the mean speed-up
``D_cov / D_vsg``, the mean ``1 - D_vsg / D_cov``, and per planner the fraction of the possible
saving ``sum(D_cov - D_p) / sum(D_cov - D_oracle)`` (a ratio of sums, robust to trials where
coverage is already nearly optimal), plus the paired difference ours - vsg.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from planners import TspConfig, make_planner, simulate_on_matrix, solve_open_path
from planners.synthetic import random_problem


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _instance(rng: np.random.Generator, k: int) -> np.ndarray:
    pts = rng.uniform(0.0, 20.0, (k + 1, 2))
    return np.linalg.norm(pts[:, None] - pts[None], axis=-1)


def bench_tsp(instances: int, ref_time: float, ref_runs: int, seed: int) -> None:
    methods: dict[str, TspConfig] = {
        "ortools GLS 40ms+polish": TspConfig(method="ortools", time_limit_s=0.04),
        "ortools GLS 40ms": TspConfig(method="ortools", time_limit_s=0.04, polish=False),
        "numpy ILS 40ms": TspConfig(method="heuristic", time_limit_s=0.04, ils_iterations=10**6),
        "numpy ILS 30 kicks (det)": TspConfig(
            method="heuristic", deterministic=True, ils_iterations=30
        ),
        "ortools det (50 sol)": TspConfig(method="ortools", deterministic=True),
    }
    rng = np.random.default_rng(seed)
    print(f"{'k':>4} {'method':<26} {'median ms':>10} {'median gap %':>13} {'max gap %':>10}")
    for k in (8, 10, 12, 20, 50, 100):
        costs: dict[str, list[int]] = {m: [] for m in methods}
        times: dict[str, list[float]] = {m: [] for m in methods}
        refs: list[int] = []
        dp_ms: list[float] = []
        for _ in range(instances):
            d = _instance(rng, k)
            tg = np.arange(1, k + 1)
            if k <= 12:
                t0 = time.perf_counter()
                ref = solve_open_path(d, 0, tg, TspConfig(method="dp")).cost
                dp_ms.append((time.perf_counter() - t0) * 1e3)
            else:
                ref_cfg = TspConfig(method="ortools", time_limit_s=ref_time)
                ref = min(solve_open_path(d, 0, tg, ref_cfg).cost for _ in range(ref_runs))
            for name, cfg in methods.items():
                if k > 50 and name.startswith("ortools det"):
                    continue
                t0 = time.perf_counter()
                res = solve_open_path(d, 0, tg, cfg)
                times[name].append((time.perf_counter() - t0) * 1e3)
                costs[name].append(res.cost)
            if k > 12:
                ref = min([ref, *(c[-1] for c in costs.values() if c)])
            refs.append(ref)
        if dp_ms:
            print(f"{k:>4} {'exact DP':<26} {np.median(dp_ms):>10.1f} {0.0:>13.2f} {0.0:>10.2f}")
        for name in methods:
            if not costs[name]:
                continue
            gaps = 100.0 * (np.asarray(costs[name]) / np.asarray(refs) - 1.0)
            print(
                f"{k:>4} {name:<26} {np.median(times[name]):>10.1f} "
                f"{np.median(gaps):>13.2f} {gaps.max():>10.2f}"
            )
    ref_note = "exact DP (k<=12)"
    print(f"reference: {ref_note}; best of {ref_runs} x GLS {ref_time:g} s and all methods (k>12)")
    print(f"peak RSS {peak_rss_mb():.0f} MB")


def _bootstrap(
    stat: Callable[[np.ndarray], float], n: int, rng: np.random.Generator, reps: int = 2000
) -> tuple[float, float]:
    vals = np.array([stat(rng.integers(0, n, n)) for _ in range(reps)])
    lo, hi = np.percentile(vals, [2.5, 97.5])
    return float(lo), float(hi)


def _report(
    d: dict[str, np.ndarray],
    secs: dict[str, float],
    names: list[str],
    noise: float,
    n_objects: int,
    seed: int,
) -> None:
    cov, vsg, ora = d["coverage"], d["vsg"], d["oracle"]
    boot = np.random.default_rng(seed + 1)
    m = len(cov)
    print(f"\n== noise {noise:g} (logit std), {m} trials, N={n_objects}, n in 1..5 ==")
    share = np.mean(vsg < cov)
    lo, hi = _bootstrap(lambda i: float(np.mean(vsg[i] < cov[i])), m, boot)
    print(f"share vsg shorter than coverage: {100 * share:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}]")
    sp = cov / vsg
    lo, hi = _bootstrap(lambda i: float(np.mean(sp[i])), m, boot)
    print(f"mean speed-up D_cov/D_vsg: {sp.mean():.2f} [{lo:.2f}, {hi:.2f}]")
    sh = 1 - vsg / cov
    lo, hi = _bootstrap(lambda i: float(np.mean(sh[i])), m, boot)
    print(f"mean 1 - D_vsg/D_cov: {100 * sh.mean():.1f}% [{100 * lo:.1f}, {100 * hi:.1f}]")
    print(f"{'planner':<20} {'mean D m':>9} {'saving frac':>12} {'95% CI':>16} {'s/trial':>8}")
    for name in names:
        dp = d[name]

        def frac(i: np.ndarray, dp: np.ndarray = dp) -> float:
            return float((cov[i] - dp[i]).sum() / (cov[i] - ora[i]).sum())

        lo, hi = _bootstrap(frac, m, boot)
        print(
            f"{name:<20} {dp.mean():>9.2f} {frac(np.arange(m)):>12.3f} "
            f"[{lo:>6.3f}, {hi:>6.3f}] {secs[name] / m:>8.3f}"
        )
    diff = d["expected_distance"]

    def dfrac(i: np.ndarray) -> float:
        den = (cov[i] - ora[i]).sum()
        return float(((cov[i] - diff[i]).sum() - (cov[i] - vsg[i]).sum()) / den)

    lo, hi = _bootstrap(dfrac, m, boot)
    print(f"saving frac expected_distance - vsg: {dfrac(np.arange(m)):.3f} [{lo:.3f}, {hi:.3f}]")


def bench_planners(trials: int, n_objects: int, seed: int, noises: tuple[float, ...]) -> None:
    names = ["coverage", "vsg", "expected_distance", "oracle", "vsg_true_prob"]
    cfg = TspConfig(method="auto", deterministic=True, ils_iterations=10)
    heur = TspConfig(method="heuristic", deterministic=True, ils_iterations=10)
    for noise in noises:
        rng = np.random.default_rng(seed)
        dist: dict[str, list[float]] = {n: [] for n in names}
        secs: dict[str, float] = dict.fromkeys(names, 0.0)
        while len(dist["coverage"]) < trials:
            n = int(rng.integers(1, 6))
            ep = random_problem(rng, n_objects, n, prob_noise=noise)
            if ep.truth.changed.sum() < n:
                continue
            for name in names:
                kw: dict = {"tsp_config": cfg}
                if name in ("coverage", "vsg", "vsg_true_prob"):
                    kw["tsp_config"] = heur if n_objects > 12 else cfg
                planner = make_planner(name, **kw)
                t0 = time.perf_counter()
                res = simulate_on_matrix(
                    planner, ep.problem, ep.truth.changed, true_probs=ep.truth.true_probs
                )
                secs[name] += time.perf_counter() - t0
                dist[name].append(res.distance)
        d = {k: np.asarray(v) for k, v in dist.items()}
        _report(d, secs, names, noise, n_objects, seed)
    print(f"peak RSS {peak_rss_mb():.0f} MB")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--section", choices=("tsp", "planners", "all"), default="all")
    ap.add_argument("--instances", type=int, default=5, help="TSP instances per size")
    ap.add_argument("--ref-time", type=float, default=10.0, help="reference GLS seconds")
    ap.add_argument("--ref-runs", type=int, default=2, help="reference GLS runs (best kept)")
    ap.add_argument("--trials", type=int, default=200, help="planner trials per noise level")
    ap.add_argument("--objects", type=int, default=40, help="objects per synthetic problem")
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 1.0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="tiny budgets (smoke run)")
    args = ap.parse_args(argv)
    if args.quick:
        args.instances, args.ref_time, args.ref_runs, args.trials = 2, 1.0, 1, 20
    if args.section in ("tsp", "all"):
        bench_tsp(args.instances, args.ref_time, args.ref_runs, args.seed)
    if args.section in ("planners", "all"):
        bench_planners(args.trials, args.objects, args.seed, tuple(args.noise))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
