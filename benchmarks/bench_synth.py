"""Time and memory of the synthetic generator on the default set (478 scenes, 1,482 scans).

Usage::

    .venv/bin/python benchmarks/bench_synth.py [--num-scenes 478] [--seed 0] [--visits T] [--out DIR]

Prints one JSON object: generation time (``generate``), write time (``write_dataset`` with the
sidecars), load time (``vsg_sim.data.load_dataset``), peak RSS of this process, and the calibration
report's headline figures. Targets: generation + writing < 60 s, loading < 10 s on 2 cores.
A smoke run: ``--num-scenes 3``. ``--visits 5``: the multi-visit form (5 chained visits per
reference; target: generation + writing < 3 min and < 2 GB peak RSS).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from vsg_sim import synth
from vsg_sim.data import load_dataset, write_dataset
from vsg_sim.data.taxonomy import default_taxonomy
from vsg_sim.data.visits import VISITS_FILE
from vsg_sim.runtime import peak_rss_mb
from vsg_sim.synth.generator import generate_with_times


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--num-scenes", type=int, default=synth.SynthConfig.num_scenes)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--visits", type=int, default=0, help="chained visits per reference (0)")
    ap.add_argument("--out", type=Path, default=None, help="keep the data set here")
    args = ap.parse_args(argv)
    config = synth.SynthConfig(num_scenes=args.num_scenes, seed=args.seed, visits=args.visits)
    tax = default_taxonomy()
    with tempfile.TemporaryDirectory() as tmp:
        root = args.out or Path(tmp) / "synthetic"
        t0 = time.perf_counter()
        dataset, truth, times = generate_with_times(config, tax)
        t1 = time.perf_counter()
        sidecars = {
            synth.GROUND_TRUTH_FILE: truth.to_json(),
            synth.CONFIG_FILE: {"generator_version": synth.GENERATOR_VERSION, "seed": args.seed,
                                "config": config.to_json()},
        }  # fmt: skip
        if times is not None:
            sidecars[VISITS_FILE] = times.to_json()
        write_dataset(dataset, root, tax, sidecars=sidecars, overwrite=args.out is not None)
        t2 = time.perf_counter()
        rss_generate = peak_rss_mb()
        del dataset
        t3 = time.perf_counter()
        loaded = load_dataset(root, tax)
        t4 = time.perf_counter()
        truth = synth.load_ground_truth(root)
        report = synth.calibration_report(loaded, truth)
        size_mb = sum(p.stat().st_size for p in root.rglob("*") if p.is_file()) / 2**20
    headline = {
        k: v for k, v in report.items() if k not in ("per_class", "relationships_per_reference")
    }
    out = {
        "scenes": len(loaded),
        "scans": loaded.num_scans,
        "generate_s": round(t1 - t0, 2),
        "write_s": round(t2 - t1, 2),
        "generate_and_write_s": round(t2 - t0, 2),
        "load_s": round(t4 - t3, 2),
        "peak_rss_after_generate_mb": round(rss_generate, 1),
        "peak_rss_mb": round(peak_rss_mb(), 1),
        "dataset_mb": round(size_mb, 1),
        "report": headline,
    }
    sys.stdout.write(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
