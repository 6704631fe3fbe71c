"""Time and peak memory of the Bayes-optimal DPs (planners/optimal.py) against the candidates.

    .venv/bin/python benchmarks/bench_optimal.py --seed 0      # C = 6 .. 16, M = 64, 256, 1024
    .venv/bin/python benchmarks/bench_optimal.py --sizes 18,20 --scenarios ""

Instances: ``C`` candidates at random points of a 10 m square (Euclidean metres, the start
a further point), ``n`` changes to find (default 3), conditioned on at least ``n`` (the
default of both DPs). The independent DP gets probabilities drawn uniformly from [0.1, 0.6];
the scenario DP ``M`` outcome vectors drawn from those probabilities with support cascades
(every fourth candidate carries the next one along when it changes), so most vectors are
distinct; the table gives ``M`` and the distinct scenarios kept (at least ``n`` changes,
duplicates merged). Per row: the median wall time of ``--repeats`` solves (a fresh instance
each) and the largest peak RSS of the process during one of them (``peak_rss_mb`` after
``reset_peak_rss``: the interpreter's baseline, printed first, is included). A solve the
DP refuses (its tables over 1.5 GB) is printed as refused. The script ends with whether the
target holds: C = 10 under 10 s and under 2 GB peak RSS, both DPs.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from vsg_sim.planners.optimal import optimal_policy_independent, optimal_policy_scenarios
from vsg_sim.runtime import peak_rss_mb, reset_peak_rss

#: The target of issue 21: a 10-viewpoint scene's DP under 10 s and 2 GB.
TARGET_C, TARGET_S, TARGET_MB = 10, 10.0, 2048.0


def _instance(rng: np.random.Generator, c: int) -> tuple[np.ndarray, np.ndarray]:
    """(C + 1, C + 1) metres and (C,) change probabilities."""
    pts = rng.uniform(0.0, 10.0, (c + 1, 2))
    return np.linalg.norm(pts[:, None] - pts[None], axis=-1), rng.uniform(0.1, 0.6, c)


def _scenarios(rng: np.random.Generator, p: np.ndarray, m: int) -> np.ndarray:
    """(M, C) outcomes: independent draws, then every fourth candidate's change carries the
    next candidate along (a support and its load)."""
    out = rng.random((m, p.size)) < p
    for k in range(0, p.size - 1, 4):
        out[:, k + 1] |= out[:, k]
    return out


def _solve(rng: np.random.Generator, c: int, n: int, m: int | None) -> tuple[float, float, int]:
    """One solve: (seconds, peak RSS MB, distinct scenarios or 0)."""
    dist, p = _instance(rng, c)
    nodes = np.arange(1, c + 1)
    outcomes = None if m is None else _scenarios(rng, p, m)
    reset_peak_rss()
    t0 = time.perf_counter()
    if outcomes is None:
        optimal_policy_independent(dist, nodes, p, n)
        kept = 0
    else:
        kept = optimal_policy_scenarios(dist, nodes, outcomes, n).bits.size
    return time.perf_counter() - t0, peak_rss_mb(), kept


def bench(sizes: list[int], scenarios: list[int], n: int, repeats: int, seed: int) -> bool:
    """Print the table; returns whether the C = 10 target holds (True when not measured)."""
    rng = np.random.default_rng(seed)
    reset_peak_rss()
    print(f"interpreter baseline peak RSS: {peak_rss_mb():.0f} MB; n = {n}, seed {seed}")
    print(f"{'C':>3}  {'DP':<12} {'M':>5} {'kept':>6} {'median s':>9} {'peak RSS MB':>12}")
    met = True
    for c in sizes:
        for m in [None, *scenarios]:
            runs = []
            try:
                runs = [_solve(rng, c, n, m) for _ in range(repeats)]
            except ValueError as err:  # the DP's size limit
                label = "independent" if m is None else "scenarios"
                why = str(err).split(" (limit")[0]
                print(f"{c:>3}  {label:<12} {m or '-':>5} {'':>6} refused: {why}")
                met = met and c != TARGET_C
                continue
            secs = statistics.median(r[0] for r in runs)
            peak = max(r[1] for r in runs)
            kept = "-" if m is None else str(statistics.median_low(r[2] for r in runs))
            label = "independent" if m is None else "scenarios"
            print(f"{c:>3}  {label:<12} {m or '-':>5} {kept:>6} {secs:>9.3f} {peak:>12.0f}")
            if c == TARGET_C:
                met = met and secs < TARGET_S and peak < TARGET_MB
    return met


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="6,8,10,12,14,16", help="candidate counts C")
    ap.add_argument("--scenarios", default="64,256,1024", help="scenario counts M ('' for none)")
    ap.add_argument("--n", type=int, default=3, help="changes to find")
    ap.add_argument("--repeats", type=int, default=3, help="solves per row (median time)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    sizes = [int(x) for x in args.sizes.split(",") if x]
    scenarios = [int(x) for x in args.scenarios.split(",") if x]
    if not sizes or args.repeats < 1 or args.n < 1:
        ap.error("--sizes needs a size; --repeats and --n must be >= 1")
    met = bench(sizes, scenarios, args.n, args.repeats, args.seed)
    if TARGET_C in sizes:
        state = "met" if met else "NOT met"
        print(f"target (C = {TARGET_C}: under {TARGET_S:.0f} s and {TARGET_MB:.0f} MB): {state}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
