"""From the default protocol to the paper's, one switch at a time: VSG-Planner's share.

    python benchmarks/protocol_walk.py --workers 2 --out benchmarks/results/protocol_walk

Runs ``python -m vsg_sim.benchmark`` (the library call behind it) once per row with the
planners coverage, vsg, vsg_true_prob and oracle, seed 0, and writes ``walk.md`` and
``walk.json`` in ``--out``; every row's own outputs go to ``--out/<row>/``. The walk switches
one factor per row: the change definition (state + position only), the planning geometry (2-D
centroids), the sensing (a visit reveals the labels), the visit cost (charged at the realised
scan's centroids instead of where the base drives: this is ``--protocol paper``), and finally
the model (DeltaVSG trained as the paper trained it, on the one written future of every ordered
pair: ``python -m vsg_sim.train --seed 0``, trained into ``--out`` unless
``--one-future-checkpoint`` is given). Each row: VSG-Planner's "shorter than Coverage" with its
95% scene-clustered interval, its ties, its share of the possible saving, the same for
vsg_true_prob, the trials and the command. Rows after the walk (``viewpoint``, ``euclidean``)
are side branches from the default.

The paper says VSG-Planner is "66% faster on average" without a formula. ``walk.md`` ends with
the readings of "faster" at the paper row, each with its interval: the mean of the per-trial
ratios D_cov / D_vsg, the ratio of the sums, the mean of 1 - D_vsg / D_cov and 1 - sum D_vsg /
sum D_cov, and the median ratio (trials where both found n). ``--data``, ``--max-pairs`` and
``--n`` make smoke runs (e.g. ``--rows default --max-pairs 1 --n 1``). Every row is a
journalled benchmark run in ``--out/<row>/``: ``--resume`` continues a killed walk (finished
rows read back, the interrupted one continued) to the same tables.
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

import numpy as np

from vsg_sim.benchmark import BenchmarkConfig, run_benchmark
from vsg_sim.benchmark.protocol import PROTOCOLS, ChangeKind, Protocol
from vsg_sim.data.fileio import OutputError, atomic_write_json, atomic_write_text
from vsg_sim.runtime import JournalError

PLANNERS = ("coverage", "vsg", "vsg_true_prob", "oracle")
BASE = PROTOCOLS["default"]
SP: tuple[ChangeKind, ...] = ("state", "position")
#: (row name, switches as on the command line, the protocol, the model: shipped / one-future)
ROWS: tuple[tuple[str, str, Protocol, str], ...] = (
    ("default", "", BASE, "shipped"),
    ("changes", "--changes state,position", replace(BASE, changes=SP), "shipped"),
    (
        "metric",
        "--changes state,position --metric centroid2d",
        replace(BASE, changes=SP, metric="centroid2d"),
        "shipped",
    ),
    (
        "sensing",
        "--changes state,position --metric centroid2d --sensing label",
        replace(BASE, changes=SP, metric="centroid2d", sensing="label"),
        "shipped",
    ),
    ("paper", "--protocol paper", PROTOCOLS["paper"], "shipped"),
    (
        "paper_one_future",
        "--protocol paper --checkpoint ONE_FUTURE.pt",
        PROTOCOLS["paper"],
        "one_future",
    ),
    ("viewpoint", "--sensing viewpoint", replace(BASE, sensing="viewpoint"), "shipped"),
    ("euclidean", "--metric euclidean", replace(BASE, metric="euclidean"), "shipped"),
)
#: The model of the paper's training: one written future of every ordered pair, seed 0.
ONE_FUTURE_COMMAND = "python -m vsg_sim.train --seed 0 --out ONE_FUTURE.pt"


def _pct(e: dict[str, Any]) -> str:
    """``value% [low, high]``; ``?`` for a bound no interval gives (fewer than two scenes)."""
    lo, hi = ("?" if x is None else f"{100 * x:.1f}" for x in e["ci95"])
    return f"{100 * e['value']:.1f}% [{lo}, {hi}]"


def _one_future_checkpoint(args: argparse.Namespace) -> Path:
    """The one-future DeltaVSG: the given one, or trained into ``--out`` (about a minute)."""
    if args.one_future_checkpoint is not None:
        return Path(args.one_future_checkpoint)
    path = args.out / "deltavsg_one_future.pt"
    if not path.exists():
        from vsg_sim.cli.train import main as train_main
        from vsg_sim.learning.training_progress import progress_path

        train = ["--seed", "0", "--out", str(path), "--no-progress", "--quiet"]
        if args.resume and progress_path(path).exists():
            train.append("--resume")
        if args.data is not None:
            train = ["--data", str(args.data), *train]
        if train_main(train) != 0:
            raise SystemExit(f"error: training the one-future model into {path} failed")
    return path


def _has_run(out: Path) -> bool:
    """Whether ``out`` holds a benchmark run to resume (interrupted or finished)."""
    from vsg_sim.runtime.run_folder import JOURNAL, read_manifest, run_dir_name

    return (out / run_dir_name("benchmark") / JOURNAL).exists() or read_manifest(out) is not None


def faster_readings(results: dict[str, Any], seed: int) -> list[dict[str, Any]]:
    """The readings of "VSG-Planner is x% faster than Coverage" on one run's trials (where both
    found n), each with a 95% scene-clustered percentile interval."""
    from vsg_sim.stats import ClusterBootstrap

    by: dict[tuple[int, int], dict[str, Any]] = {}
    for e in results["episodes"]:
        if e["success"] and e["planner"] in ("coverage", "vsg"):
            by.setdefault((e["pair"], e["n"]), {"scene": e["scene_id"]})[e["planner"]] = e[
                "distance"
            ]
    trials = [t for t in by.values() if "coverage" in t and "vsg" in t and t["vsg"] > 0]
    cov = np.array([t["coverage"] for t in trials])
    vsg = np.array([t["vsg"] for t in trials])
    boot = ClusterBootstrap([t["scene"] for t in trials], np.random.default_rng(seed))
    formulas: list[tuple[str, str, Any]] = [
        ("mean of D_cov / D_vsg", "x", lambda i: float(np.mean(cov[i] / vsg[i]))),
        ("sum D_cov / sum D_vsg", "x", lambda i: float(cov[i].sum() / vsg[i].sum())),
        ("median of D_cov / D_vsg", "x", lambda i: float(np.median(cov[i] / vsg[i]))),
        ("mean of 1 - D_vsg / D_cov", "%", lambda i: float(np.mean(1 - vsg[i] / cov[i]))),
        ("1 - sum D_vsg / sum D_cov", "%", lambda i: float(1 - vsg[i].sum() / cov[i].sum())),
    ]
    out = []
    for name, kind, fn in formulas:
        iv = boot.interval(fn)
        out.append(
            {
                "formula": name,
                "kind": kind,
                "value": iv.value,
                "ci95": [iv.low, iv.high],
                "trials": iv.units,
                "scenes": iv.clusters,
            }
        )
    return out


def _reading(r: dict[str, Any]) -> str:
    lo, hi = (v if v is not None and np.isfinite(v) else None for v in r["ci95"])
    if r["kind"] == "x":
        ci = "[?, ?]" if lo is None or hi is None else f"[{lo:.2f}, {hi:.2f}]"
        return f"{r['value']:.2f}x {ci} ({100 * (r['value'] - 1):+.0f}% faster)"
    ci = "[?, ?]" if lo is None or hi is None else f"[{100 * lo:.1f}, {100 * hi:.1f}]"
    return f"{100 * r['value']:.1f}% {ci}"


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("runs/protocol_walk"))
    ap.add_argument("--rows", default=",".join(r[0] for r in ROWS), help="rows to run")
    ap.add_argument("--max-pairs", type=int, default=None, help="a smaller run (smoke)")
    ap.add_argument("--data", type=Path, default=None, help="(the default synthetic set)")
    ap.add_argument("--n", default=None, help="change counts, e.g. 1,2 (default 1..10)")
    ap.add_argument(
        "--one-future-checkpoint",
        type=Path,
        default=None,
        help=f"the paper-trained model of the last walk row (default: `{ONE_FUTURE_COMMAND}` "
        "into --out)",
    )
    ap.add_argument(
        "--resume",
        action="store_true",
        help="continue a killed walk: finished rows are read back from their journals, an "
        "interrupted row (or the one-future model's training) continues where it stopped",
    )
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
    readings: list[dict[str, Any]] = []
    for name, switches, protocol, model in ROWS:
        if name not in wanted:
            continue
        out = args.out / name
        checkpoint = _one_future_checkpoint(args) if model == "one_future" else None
        config = BenchmarkConfig(
            checkpoint=checkpoint,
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
        try:
            doc = run_benchmark(config, resume=args.resume and _has_run(out))
        except (JournalError, OutputError) as exc:  # a row interrupted, a full disk: one line
            print(f"error: {exc}", file=sys.stderr)
            return 2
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
                "model": model if model == "shipped" else ONE_FUTURE_COMMAND,
                "intervals": doc["summary"].get("intervals"),
            }
        )
        if name == "paper":
            readings = faster_readings(doc, args.seed)
        print(lines[-1], flush=True)
    if readings:
        lines += [
            "",
            'What "66% faster" could mean, at the paper row (VSG-Planner against Coverage, '
            "trials where both found n; 95% scene-clustered percentile intervals):",
            "",
            '| reading of "faster" | value |',
            "|---|---|",
            *(f"| {r['formula']} | {_reading(r)} |" for r in readings),
        ]
    atomic_write_text(args.out / "walk.md", "\n".join(lines) + "\n")
    atomic_write_json(
        args.out / "walk.json", {"selected_on": "none", "rows": record, "faster": readings}
    )
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
