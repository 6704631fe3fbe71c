"""``python -m vsg_sim.demo`` (what ``make demo`` runs): the main job on the embedded default.

1. the default synthetic 3RScan data set: generated on first use (cached), read back through
   the 3RScan reader, its change statistics printed;
2. the planner benchmark on its test split with the shipped DeltaVSG model
   (``python -m vsg_sim.benchmark --workers 2 --out runs/demo``): the table is printed and the
   results, ``distance_to_n.png`` and ``benchmark.rrd`` are left in ``runs/demo/``.

``--quick`` runs the benchmark's smoke size instead.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from vsg_sim.benchmark import (
    QUICK_N,
    QUICK_PAIRS,
    BenchmarkConfig,
    format_benchmark_summary,
    run_benchmark,
)
from vsg_sim.cli.common import run_command
from vsg_sim.data.reader import load_dataset
from vsg_sim.data.statistics import dataset_statistics, format_statistics
from vsg_sim.runtime import RunInterrupted

DEMO_OUT = Path("runs/demo")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m vsg_sim.demo", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--quick", action="store_true", help="a smoke-sized benchmark")
    parser.add_argument("--out", type=Path, default=DEMO_OUT, help="output folder (runs/demo)")
    return run_command(_demo, parser.parse_args(argv), out="out")


def _demo(args: argparse.Namespace) -> int:
    from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT
    from vsg_sim.synth import default_dataset_root

    config = BenchmarkConfig(workers=2, out=args.out)
    try:
        t0 = time.perf_counter()
        root = default_dataset_root()
        t1 = time.perf_counter()
        dataset = load_dataset(root, progress=True)
        t2 = time.perf_counter()
        print(f"data set: {root}  (ready in {t1 - t0:.1f} s, loaded in {t2 - t1:.1f} s)")
        print(format_statistics(dataset_statistics(dataset)))
        del dataset
        if not DEFAULT_CHECKPOINT.exists():
            print(
                f"\nno shipped model at {DEFAULT_CHECKPOINT}: running the planners that need none"
            )
            config = BenchmarkConfig(
                workers=2,
                out=args.out,
                planners=("coverage", "class_prior", "vsg_true_prob", "oracle"),
            )
        if args.quick:
            config = BenchmarkConfig(
                workers=2,
                out=args.out,
                planners=config.planners,
                max_pairs=QUICK_PAIRS,
                n_values=QUICK_N,
            )
        print(
            f"\nbenchmark: {len(config.planners)} planners, n = {list(config.n_values)}, out {config.out}/"
        )
        # the demo reruns: an interrupted demo's journal is discarded (resume it with
        # `python -m vsg_sim.benchmark --workers 2 --out runs/demo --resume`)
        doc = run_benchmark(config, restart=True)
    except RunInterrupted as exc:
        print(f"\n{exc}", file=sys.stderr)
        print(
            f"the demo's benchmark is: python -m vsg_sim.benchmark --workers 2 --out {config.out}"
            + (" --quick" if args.quick else ""),
            file=sys.stderr,
        )
        return exc.exit_code
    print(format_benchmark_summary(doc["summary"], config))
    print(
        f"\nresults in {config.out}/: summary.md, distance_to_n.png, benchmark.rrd, results.json,"
        " episodes.csv"
    )
    print(
        f"look at the recording in a browser: python -m vsg_sim.review {config.out}/benchmark.rrd"
        " --web (prints the URL)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
