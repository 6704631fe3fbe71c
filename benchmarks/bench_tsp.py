"""TSP optimality gap / speed, and planners on synthetic problems (no physics).

    .venv/bin/python benchmarks/bench_tsp.py --section tsp          # gap + time of the solvers
    .venv/bin/python benchmarks/bench_tsp.py --section planners     # coverage vs vsg vs ours
    .venv/bin/python benchmarks/bench_tsp.py --quick                # both, small budgets

TSP: random Euclidean open paths (uniform in a 20 m square, seeded). Up to 12 targets the gap
is against the exact DP; at 20/50/100 against the best known tour: the best of two OR-Tools
GLS runs of ``--ref-time`` seconds (first solutions SAVINGS and PATH_CHEAPEST_ARC) and of every
method measured. Medians over instances, worst gap over instances, wall and CPU time per solve
(the CPU time is the steadier figure on a shared machine). The first method is the one the
benchmark uses above the exact DP (``TspConfig(deterministic=True)``); the script prints
whether it meets the target at 50 targets (median gap <= 1%, worst <= 2.5%, <= 50 ms).

Planners: :func:`vsg_sim.planners.synthetic.random_problem` (random points, Beta-distributed true
probabilities, calibrated Bernoulli ground truth; ``noise`` is logit noise on the probabilities
the planners see). Only trials with at least ``n`` changes count. Reported, with bootstrap 95%
CIs over trials: the share of trials where vsg is shorter than coverage, the mean speed-up
``D_cov / D_vsg``, the mean ``1 - D_vsg / D_cov``, and per planner the fraction of the possible
saving ``sum(D_cov - D_p) / sum(D_cov - D_oracle)`` (a ratio of sums, robust to trials where
coverage is already nearly optimal), plus the paired difference ours - vsg.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from vsg_sim.planners import TspConfig, make_planner, simulate_on_matrix, solve_open_path
from vsg_sim.planners.synthetic import random_problem
from vsg_sim.runtime import peak_rss_mb


def _instance(rng: np.random.Generator, k: int) -> np.ndarray:
    pts = rng.uniform(0.0, 20.0, (k + 1, 2))
    return np.linalg.norm(pts[:, None] - pts[None], axis=-1)


#: The solver settings compared; the first is what the benchmark uses above the exact DP.
TSP_METHODS: dict[str, TspConfig] = {
    "benchmark: OR-Tools SAVINGS + polish, 60 kicks (det)": TspConfig(
        method="ortools", deterministic=True
    ),
    "OR-Tools SAVINGS, no polish (det)": TspConfig(
        method="ortools", deterministic=True, polish=False
    ),
    "OR-Tools descent, no polish (det)": TspConfig(
        method="ortools", deterministic=True, polish=False, solution_limit=1000
    ),
    "OR-Tools GLS 50 solutions (det)": TspConfig(
        method="ortools", deterministic=True, polish=False, solution_limit=50, local_search="gls"
    ),
    "numpy ILS 60 kicks (det)": TspConfig(method="heuristic", deterministic=True),
    "OR-Tools GLS 40 ms + 2-opt/Or-opt": TspConfig(method="ortools", time_limit_s=0.04),
}


def bench_tsp(instances: int, ref_time: float, seed: int, sizes: tuple[int, ...]) -> bool:
    """Gap and time of every method; returns whether the 50-target target is met."""
    rng = np.random.default_rng(seed)
    print(
        f"{'k':>4} {'method':<46} {'wall ms':>8} {'cpu ms':>7} {'median gap %':>13} {'worst gap %':>12}"
    )
    met = True
    for k in sizes:
        costs: dict[str, list[int]] = {m: [] for m in TSP_METHODS}
        wall: dict[str, list[float]] = {m: [] for m in TSP_METHODS}
        cpu: dict[str, list[float]] = {m: [] for m in TSP_METHODS}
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
                # the strong reference: long GLS runs from two first solutions
                ref = min(
                    solve_open_path(
                        d,
                        0,
                        tg,
                        TspConfig(method="ortools", time_limit_s=ref_time, first_solution=fs),
                    ).cost
                    for fs in ("savings", "path_cheapest_arc")
                )
            for name, cfg in TSP_METHODS.items():
                if k > 50 and "50 solutions" in name:
                    continue  # seconds per instance; the point is made at 20 and 50
                t0, c0 = time.perf_counter(), time.process_time()
                res = solve_open_path(d, 0, tg, cfg)
                wall[name].append((time.perf_counter() - t0) * 1e3)
                cpu[name].append((time.process_time() - c0) * 1e3)
                costs[name].append(res.cost)
            if k > 12:  # best known: the reference or any method, whichever is shorter
                ref = min([ref, *(c[-1] for c in costs.values() if c)])
            refs.append(ref)
        if dp_ms:
            print(
                f"{k:>4} {'exact DP':<46} {np.median(dp_ms):>8.1f} {'':>7} {0.0:>13.2f} {0.0:>12.2f}"
            )
        for name in TSP_METHODS:
            if not costs[name]:
                continue
            gaps = 100.0 * (np.asarray(costs[name]) / np.asarray(refs) - 1.0)
            print(
                f"{k:>4} {name:<46} {np.median(wall[name]):>8.1f} {np.median(cpu[name]):>7.1f} "
                f"{np.median(gaps):>13.2f} {gaps.max():>12.2f}"
            )
            if k == 50 and name.startswith("benchmark"):
                met = bool(
                    np.median(gaps) <= 1.0 and gaps.max() <= 2.5 and np.median(wall[name]) <= 50
                )
    print(
        f"reference: exact DP (k <= 12); above, the best of two {ref_time:g} s OR-Tools GLS runs "
        "(first solutions SAVINGS and PATH_CHEAPEST_ARC) and of every method measured"
    )
    print(
        "target at 50 targets (benchmark method): median gap <= 1%, worst <= 2.5%, median wall "
        f"<= 50 ms: {'met' if met else 'MISSED'}"
    )
    print(f"peak RSS {peak_rss_mb():.0f} MB")
    return met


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
            if ep.changed.sum() < n:
                continue
            for name in names:
                kw: dict = {"tsp_config": cfg}
                if name in ("coverage", "vsg", "vsg_true_prob"):
                    kw["tsp_config"] = heur if n_objects > 12 else cfg
                planner = make_planner(name, **kw)
                t0 = time.perf_counter()
                res = simulate_on_matrix(planner, ep.problem, ep.changed, true_probs=ep.true_probs)
                secs[name] += time.perf_counter() - t0
                dist[name].append(res.distance)
        d = {k: np.asarray(v) for k, v in dist.items()}
        _report(d, secs, names, noise, n_objects, seed)
    print(f"peak RSS {peak_rss_mb():.0f} MB")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--section", choices=("tsp", "planners", "all"), default="all")
    ap.add_argument("--instances", type=int, default=10, help="TSP instances per size")
    ap.add_argument("--ref-time", type=float, default=5.0, help="seconds of each reference run")
    ap.add_argument("--sizes", default="8,12,20,50,100", help="target counts, comma-separated")
    ap.add_argument("--trials", type=int, default=200, help="planner trials per noise level")
    ap.add_argument("--objects", type=int, default=40, help="objects per synthetic problem")
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 1.0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="tiny budgets (smoke run)")
    args = ap.parse_args(argv)
    if args.quick:
        args.instances, args.ref_time, args.trials = 2, 0.5, 20
    if args.section in ("tsp", "all"):
        sizes = tuple(int(x) for x in args.sizes.split(","))
        bench_tsp(args.instances, args.ref_time, args.seed, sizes)
    if args.section in ("planners", "all"):
        bench_planners(args.trials, args.objects, args.seed, tuple(args.noise))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
