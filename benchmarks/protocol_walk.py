"""From the default protocol to the paper's, one switch at a time: VSG-Planner's share.

    python benchmarks/protocol_walk.py --workers 2 --out benchmarks/results/protocol_walk

Runs ``python -m vsg_sim.benchmark`` (the library call behind it) once per row with the
planners coverage, vsg, vsg_true_prob and oracle, seed 0, and writes ``walk.md`` (the README
table: per row the switches, VSG-Planner's "shorter than Coverage" with its 95% interval, its
ties, its share of the possible saving, the same for vsg_true_prob, the trials and the
command) and ``walk.json`` in ``--out``; every row's own outputs go to ``--out/<row>/``.
Rows after the walk (``viewpoint``, ``euclidean``) are side branches from the default.
``--data``, ``--max-pairs`` and ``--n`` make smoke runs (e.g. ``--rows default --max-pairs 1
--n 1``).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from vsg_sim.benchmark import BenchmarkConfig, run_benchmark
from vsg_sim.benchmark.protocol import PROTOCOLS, ChangeKind, Protocol
from vsg_sim.data.fileio import atomic_write_json, atomic_write_text

PLANNERS = ("coverage", "vsg", "vsg_true_prob", "oracle")
BASE = PROTOCOLS["default"]
SP: tuple[ChangeKind, ...] = ("state", "position")
#: (row name, switches as on the command line, the protocol)
ROWS: tuple[tuple[str, str, Protocol], ...] = (
    ("default", "", BASE),
    ("changes", "--changes state,position", replace(BASE, changes=SP)),
    (
        "metric",
        "--changes state,position --metric centroid2d",
        replace(BASE, changes=SP, metric="centroid2d"),
    ),
    (
        "sensing",
        "--changes state,position --metric centroid2d --sensing label",
        replace(BASE, changes=SP, metric="centroid2d", sensing="label"),
    ),
    ("paper", "--protocol paper", PROTOCOLS["paper"]),
    ("viewpoint", "--sensing viewpoint", replace(BASE, sensing="viewpoint")),
    ("euclidean", "--metric euclidean", replace(BASE, metric="euclidean")),
)


def _pct(e: dict[str, Any]) -> str:
    """``value% [low, high]``; ``?`` for a bound no interval gives (fewer than two scenes)."""
    lo, hi = ("?" if x is None else f"{100 * x:.1f}" for x in e["ci95"])
    return f"{100 * e['value']:.1f}% [{lo}, {hi}]"


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("runs/protocol_walk"))
    ap.add_argument("--rows", default=",".join(r[0] for r in ROWS), help="rows to run")
    ap.add_argument("--max-pairs", type=int, default=None, help="a smaller run (smoke)")
    ap.add_argument("--data", type=Path, default=None, help="(the default synthetic set)")
    ap.add_argument("--n", default=None, help="change counts, e.g. 1,2 (default 1..10)")
    args = ap.parse_args(argv)
    n_values = (
        BenchmarkConfig.n_values if args.n is None else tuple(int(x) for x in args.n.split(","))
    )
    wanted = set(args.rows.split(","))
    lines = [
        "| step | switches | vsg shorter than Coverage | ties | vsg share of possible saving "
        "| vsg_true_prob* shorter | trials | command |",
        "|---|---|---|---|---|---|---|---|",
    ]
    record = []
    for name, switches, protocol in ROWS:
        if name not in wanted:
            continue
        out = args.out / name
        config = BenchmarkConfig(
            planners=PLANNERS,
            seed=args.seed,
            workers=args.workers,
            out=out,
            record_pairs=0,
            protocol=protocol,
            max_pairs=args.max_pairs,
            data=args.data,
            n_values=n_values,
        )
        t0 = time.perf_counter()
        doc = run_benchmark(config)
        wall = time.perf_counter() - t0
        vs = doc["summary"]["vs_coverage"]
        vsg, true = vs["vsg"], vs["vsg_true_prob"]
        command = (
            f"python -m vsg_sim.benchmark --planners {','.join(PLANNERS)} --workers "
            f"{args.workers} --seed {args.seed} {switches}".strip()
        )
        lines.append(
            f"| {name} | {switches or '(none)'} | {_pct(vsg['shorter_than_coverage'])} | "
            f"{100 * vsg['ties_with_coverage']:.1f}% | {_pct(vsg['saving_fraction'])} | "
            f"{_pct(true['shorter_than_coverage'])} | {doc['summary']['trials']} | `{command}` |"
        )
        record.append(
            {
                "row": name,
                "switches": switches,
                "command": command,
                "wall_s": wall,
                "protocol": doc["config"]["protocol"],
                "vs_coverage": vs,
                "trials": doc["summary"]["trials"],
            }
        )
        print(lines[-1], flush=True)
    atomic_write_text(args.out / "walk.md", "\n".join(lines) + "\n")
    atomic_write_json(args.out / "walk.json", record)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
