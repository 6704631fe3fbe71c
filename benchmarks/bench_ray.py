"""Scaling on Ray: 1 vs 2 workers in one run, Ray's start-up, the expected scaling to N machines.

Usage::

    python benchmarks/bench_ray.py [--benchmarks quick,default] [--table 3] [--repeats 3]
        [--out runs/bench_ray] [--data DIR] [--max-pairs K] [--n 1,2]

For every repeat and every worker count (1 and 2; the order alternates between repeats, so a
drift in the machine's load hits both), it runs, each on a FRESH local Ray instance started by
the run itself (``--executor ray --workers k``, exactly what the CLI does):

* the planner benchmark (``--benchmarks``: ``quick`` = ``python -m vsg_sim.benchmark --quick``,
  ``default`` = the default run; seed 0), checking that both worker counts give identical
  figures;
* one experiments table at the ``--quick`` budget (``--table``, default Table III: four
  taxonomies, so four training tasks; seed 0).

It prints, per job and worker count, the median wall time over the repeats (with min / max),
the speed-up of 2 workers over 1 (the median of the per-repeat ratios), Ray's start-up (``ray
.init`` of the local instance), the serial steps measured in the driver (input checks and data
loading, planning the pairs, writing the outputs), the task count and task durations, the peak
RSS per worker, and an Amdahl projection to n workers (n / 2 machines of this size): ``T(n) =
S + P / n``, floored at ``S`` plus the longest task, with ``S`` the measured serial part
(driver steps and Ray's start-up) and ``P = T(1) - S``. Everything goes to ``OUT/scaling.json``
and the figure ``OUT/scaling.png`` (measured medians and the projection). The machine may be
shared: the ratios come from runs interleaved in one invocation, and the script prints the
load average before and after.

``--data`` (default: the default synthetic set), ``--max-pairs`` and ``--n`` (the benchmark's
pairs and change counts; default: each run's own) make smoke runs, e.g. ``--benchmarks quick
--table none --repeats 1 --max-pairs 1 --n 1``. Where Ray is already initialised in the
process, every run uses that instance (its start-up then reads 0).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vsg_sim.benchmark import QUICK_N, QUICK_PAIRS, BenchmarkConfig, run_benchmark
from vsg_sim.data.fileio import atomic_write_text
from vsg_sim.runtime import ExecutorConfig
from vsg_sim.runtime.journal import read_journal

WORKERS = (1, 2)
PROJECT_TO = (1, 2, 4, 8, 16, 32, 64)


def _figures(doc: dict[str, Any]) -> Any:
    summary = {
        k: v
        for k, v in doc["summary"].items()
        if k not in ("wall_s", "peak_rss_mb", "run", "mean_episode_wall_ms")
    }
    episodes = [{k: v for k, v in e.items() if k != "wall_s"} for e in doc["episodes"]]
    return summary, episodes


def benchmark_once(
    kind: str, workers: int, out: Path, overrides: dict[str, Any] | None = None
) -> tuple[dict[str, Any], Any]:
    """One benchmark run on a fresh local Ray instance with ``workers`` CPUs; ``overrides``:
    further :class:`BenchmarkConfig` fields (data, max_pairs, n_values)."""
    shutil.rmtree(out, ignore_errors=True)
    kw: dict[str, Any] = {"max_pairs": QUICK_PAIRS, "n_values": QUICK_N} if kind == "quick" else {}
    config = BenchmarkConfig(out=out, **{**kw, **(overrides or {})})
    t0 = time.perf_counter()
    doc = run_benchmark(config, progress=False, executor=ExecutorConfig("ray", workers=workers))
    wall = time.perf_counter() - t0
    run = doc["summary"]["run"]
    phases = run["phases_s"]
    tasks = [r.wall_s for r in read_journal(out / "journal.jsonl").records.values()]
    startup = float(run["executor"]["ray"]["startup_s"])
    outputs = wall - sum(phases.values())
    # all that is not a task (driver steps, Ray's start-up, workers' warm-up), exact for 1 worker
    serial = wall - sum(tasks) / workers
    return {
        "workers": workers,
        "wall_s": wall,
        "ray_startup_s": startup,
        "phases_s": phases,
        "outputs_s": outputs,
        "warmup_s": phases["pairs_s"] - startup - sum(tasks) / workers,
        "serial_s": serial,
        "tasks": len(tasks),
        "task_s": tasks,
        "worker_peak_rss_mb": [w["peak_rss_mb"] for w in run["workers"]],
    }, _figures(doc)


def table_once(table: str, workers: int, out: Path, data: Any) -> tuple[dict[str, Any], Any]:
    """One experiments table at the quick budget, as Ray tasks on a fresh local instance."""
    from vsg_sim.learning.experiments import (
        QUICK_EPOCHS,
        QUICK_PATIENCE,
        QUICK_TRAIN_PAIRS,
        Plan,
        run_experiments,
    )
    from vsg_sim.runtime import RayExecutor

    dataset, taxonomy, truth = data
    shutil.rmtree(out, ignore_errors=True)
    plan = Plan(
        seeds=(0,),
        tables=(table,),
        epochs=QUICK_EPOCHS,
        patience=QUICK_PATIENCE,
        max_train_pairs=QUICK_TRAIN_PAIRS,
        quick=True,
    )
    executor = RayExecutor(workers=workers)
    t0 = time.perf_counter()
    res = run_experiments(dataset, taxonomy, plan, out, truth, progress=False, executor=executor)
    wall = time.perf_counter() - t0
    startup = float(executor.describe()["ray"]["startup_s"])
    tasks = list(res["task_seconds"])
    strip = {
        r["label"]: r["metrics"] for r in res["tables"][table]["rows"] if r["metrics"] is not None
    }
    return {
        "workers": workers,
        "wall_s": wall,
        "ray_startup_s": startup,
        # all that is not a task: start-up, shipping the data set, workers' imports, the tables
        "serial_s": wall - sum(tasks) / workers,
        "tasks": len(tasks),
        "task_s": tasks,
        "worker_peak_rss_mb": [w["peak_rss_mb"] for w in res["workers"]],
    }, strip


def summarise(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Medians per worker count, the 2-vs-1 speed-up and the Amdahl projection."""
    by_k: dict[int, list[dict[str, Any]]] = {}
    for r in runs:
        by_k.setdefault(r["workers"], []).append(r)
    med = {
        k: {
            "wall_s": statistics.median(r["wall_s"] for r in rs),
            "wall_min_s": min(r["wall_s"] for r in rs),
            "wall_max_s": max(r["wall_s"] for r in rs),
            "ray_startup_s": statistics.median(r["ray_startup_s"] for r in rs),
            "serial_s": statistics.median(r["serial_s"] for r in rs),
            "worker_peak_rss_mb": max(max(r["worker_peak_rss_mb"]) for r in rs),
            # the tasks' own seconds added up: more with 2 workers = the cores are contended
            "task_sum_s": statistics.median(sum(r["task_s"]) for r in rs),
            "breakdown_s": {
                part: statistics.median(r[part] if part in r else r["phases_s"][part] for r in rs)
                for part in ("inputs_s", "plan_s", "warmup_s", "outputs_s")
                if "phases_s" in rs[0]
            },
        }
        for k, rs in sorted(by_k.items())
    }
    repeats = min(len(rs) for rs in by_k.values())
    ratios = [by_k[1][i]["wall_s"] / by_k[2][i]["wall_s"] for i in range(repeats)]
    ones = by_k[1]
    tasks = [t for r in ones for t in r["task_s"]]
    t1 = med[1]["wall_s"]
    serial = med[1]["serial_s"]
    parallel = max(t1 - serial, 0.0)
    longest = max(tasks) if tasks else 0.0
    projection = {n: max(serial + parallel / n, serial + longest) for n in PROJECT_TO}
    return {
        "medians": med,
        "speedup_2_vs_1": statistics.median(ratios),
        # what 2 workers would give without contention (tasks as fast as with 1): Amdahl
        "speedup_2_vs_1_uncontended": t1 / projection[2],
        "task_time_inflation_2_vs_1": med[2]["task_sum_s"] / med[1]["task_sum_s"]
        if med[1]["task_sum_s"]
        else float("nan"),
        "speedups_per_repeat": ratios,
        "tasks": ones[0]["tasks"],
        "task_s": {
            "median": statistics.median(tasks) if tasks else 0.0,
            "mean": statistics.fmean(tasks) if tasks else 0.0,
            "max": longest,
            "sum_median_run": statistics.median(sum(r["task_s"]) for r in ones),
        },
        "serial_s": serial,
        "parallel_s": parallel,
        "projection_s": projection,
        "projected_speedup": {n: t1 / t for n, t in projection.items()},
    }


def print_job(name: str, s: dict[str, Any]) -> None:
    print(f"\n## {name}")
    for k, m in s["medians"].items():
        print(
            f"  {k} worker(s): {m['wall_s']:.1f} s median (min {m['wall_min_s']:.1f}, max "
            f"{m['wall_max_s']:.1f}); Ray start-up {m['ray_startup_s']:.1f} s; serial part "
            f"{m['serial_s']:.1f} s; peak RSS per worker up to {m['worker_peak_rss_mb']:.0f} MB"
        )
        if m["breakdown_s"]:
            parts = ", ".join(f"{k[:-2]} {v:.1f} s" for k, v in m["breakdown_s"].items())
            print(f"    serial part = Ray start-up + {parts}")
    ratios = ", ".join(f"{r:.2f}" for r in s["speedups_per_repeat"])
    print(f"  speed-up 2 vs 1 worker: {s['speedup_2_vs_1']:.2f}x (per repeat: {ratios})")
    print(
        f"  task seconds added up: {s['medians'][1]['task_sum_s']:.1f} s with 1 worker, "
        f"{s['medians'][2]['task_sum_s']:.1f} s with 2 ({s['task_time_inflation_2_vs_1']:.2f}x: "
        f"contention for the cores); without it Amdahl gives "
        f"{s['speedup_2_vs_1_uncontended']:.2f}x"
    )
    t = s["task_s"]
    print(
        f"  tasks: {s['tasks']}; task time median {t['median']:.2f} s, mean {t['mean']:.2f} s, "
        f"max {t['max']:.2f} s; sum {t['sum_median_run']:.1f} s (1 worker)"
    )
    print(f"  Amdahl: serial S = {s['serial_s']:.1f} s, parallel P = {s['parallel_s']:.1f} s")
    print("  | workers (machines of 2 cores) | projected wall | speed-up |")
    print("  |---|---|---|")
    for n, tn in s["projection_s"].items():
        print(f"  | {n} ({max(n // 2, 1)}) | {tn:.0f} s | {s['projected_speedup'][n]:.2f}x |")


def plot(results: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    jobs = list(results["jobs"].items())
    fig, axes = plt.subplots(1, len(jobs), figsize=(5.2 * len(jobs), 4.2), squeeze=False)
    for ax, (name, s) in zip(axes[0], jobs, strict=True):
        n = np.array(PROJECT_TO)
        proj = np.array([s["projection_s"][k] for k in PROJECT_TO])
        ax.plot(n, proj, "--", color="grey", label="Amdahl projection")
        ks = sorted(s["medians"])
        med = np.array([s["medians"][k]["wall_s"] for k in ks])
        lo = med - np.array([s["medians"][k]["wall_min_s"] for k in ks])
        hi = np.array([s["medians"][k]["wall_max_s"] for k in ks]) - med
        ax.errorbar(ks, med, yerr=[lo, hi], fmt="o", color="C0", capsize=4, label="measured")
        ax.axhline(s["serial_s"], color="C3", linewidth=1, label="serial part")
        ax.set_xscale("log", base=2)
        ax.set_xlabel("Ray workers (CPU cores)")
        ax.set_ylabel("wall time (s)")
        ax.set_title(f"{name}: {s['speedup_2_vs_1']:.2f}x with 2 workers")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"Ray scaling, {results['machine']}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--benchmarks", default="quick,default", help="quick, default, or both")
    p.add_argument("--table", default="3", help="experiments table (1-4), or 'none'")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--out", type=Path, default=Path("runs/bench_ray"))
    p.add_argument(
        "--summarise", type=Path, default=None, help="re-print an earlier scaling.json (no runs)"
    )
    p.add_argument("--data", type=Path, default=None, help="(the default synthetic set)")
    p.add_argument("--max-pairs", type=int, default=None, help="benchmark pairs (smoke runs)")
    p.add_argument("--n", default=None, help="benchmark change counts, e.g. 1,2 (smoke runs)")
    args = p.parse_args(argv)
    overrides: dict[str, Any] = {}
    if args.data is not None:
        overrides["data"] = args.data
    if args.max_pairs is not None:
        overrides["max_pairs"] = args.max_pairs
    if args.n is not None:
        overrides["n_values"] = tuple(int(x) for x in args.n.split(","))
    if args.summarise is not None:
        earlier = json.loads(args.summarise.read_text())
        jobs = {name: summarise(rs) for name, rs in earlier["runs"].items()}
        for name, s in jobs.items():
            print_job(name, s)
        return 0
    kinds = [k.strip() for k in args.benchmarks.split(",") if k.strip() and k.strip() != "none"]
    args.out.mkdir(parents=True, exist_ok=True)
    machine = f"{os.cpu_count()} cores"
    print(f"machine: {machine}, load average before: {os.getloadavg()}", flush=True)
    runs: dict[str, list[dict[str, Any]]] = {}
    for kind in kinds:
        reference: Any = None
        same = True
        for rep in range(args.repeats):
            for k in WORKERS if rep % 2 == 0 else WORKERS[::-1]:
                r, fig = benchmark_once(kind, k, args.out / f"bench-{kind}-{k}", overrides)
                reference = fig if reference is None else reference
                same = same and fig == reference
                runs.setdefault(f"benchmark {kind}", []).append(r)
                print(
                    f"benchmark {kind}, {k} worker(s), repeat {rep}: {r['wall_s']:.1f} s",
                    flush=True,
                )
        print(f"benchmark {kind}: the same figures in every run: {same}", flush=True)
    if args.table != "none":
        from vsg_sim.data.reader import load_dataset
        from vsg_sim.data.taxonomy import default_taxonomy
        from vsg_sim.learning.evaluation import load_truth
        from vsg_sim.synth import resolve_data_root

        taxonomy = default_taxonomy()
        root = resolve_data_root(args.data)
        data = (load_dataset(root, taxonomy), taxonomy, load_truth(root))
        key = f"table{args.table}"
        first: Any = None
        same = True
        for rep in range(args.repeats):
            for k in WORKERS if rep % 2 == 0 else WORKERS[::-1]:
                r, m = table_once(key, k, args.out / f"{key}-{k}", data)
                first = m if first is None else first
                same = same and m == first
                runs.setdefault(f"experiments {key} (--quick budget)", []).append(r)
                print(f"{key}, {k} worker(s), repeat {rep}: {r['wall_s']:.1f} s", flush=True)
        print(f"{key}: the same metrics in every run: {same}", flush=True)
    results = {
        # a timing: nothing is chosen (the runs are the default benchmark and a fixed table)
        "selected_on": "none",
        "selection": "none: wall times of fixed runs, no setting compared or chosen",
        "machine": machine,
        "load_average_after": os.getloadavg(),
        "repeats": args.repeats,
        "jobs": {name: summarise(rs) for name, rs in runs.items()},
        "runs": runs,
    }
    for name, s in results["jobs"].items():
        print_job(name, s)
    print(f"\nload average after: {os.getloadavg()}")
    atomic_write_text(args.out / "scaling.json", json.dumps(results, indent=1, default=str) + "\n")
    plot(results, args.out / "scaling.png")
    print(f"wrote {args.out}/scaling.json and {args.out}/scaling.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
