"""Timings of VSGChangeDetection-v0: reset (building the world), one step, physics speed.

Usage::

    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_env.py                 # the default data set
    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_env.py --dataset demo  # the hand-built room
    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_env.py --dataset PATH  # a 3RScan-format root

Prints medians (not means) with the targets of issue 4: a step that drives ~3 m and senses
under 5 ms, a reset that builds the world under 20 ms, physics at least 200x real time while
driving. Resets are timed with the episode cache off, so every reset builds its world.

Then (issue 12) the throughput of ``gymnasium.make_vec`` in one run: steps per second of one
env, a sync vector of 2 and an async vector of 2 (one worker process each), random valid
actions from the masks, episodes of ``--n`` changes with autoreset (resets included, the
default episode cache of 8 worlds per env), ``--vector-steps`` steps each. ``--skip-timings``
runs only that part; ``--fixed-pair`` runs it on one pair, so that resets come from the cache
and the figures show the stepping alone. A smoke run: ``--dataset DIR --episodes 1
--vector-steps 10``.

Then (issue 23, ``--section tables``, in the default run too) the table-driven backend against
the MuJoCo path in one run, on the pairs of one scene (the seed's first scene): steps/s of
the MuJoCo path with ``episodic_drives=True`` (the tables' reference: the same episodes) and
the tables path on fresh pairs (no cache: every reset builds; for tables the build of the
pair's tables is included) and on cached pairs, the default MuJoCo path (not episodic) on
fresh pairs for comparison, the median reset from cached tables, the batched vector env at
N = 1, 16, 256 (random masked actions drawn in Python included, tables cached), and an async
vector of 2 tables-backed envs; each figure the median of ``--repeats`` repeats, as ratios
to the episodic MuJoCo path, with peak RSS. ``--quick``: one repeat, few steps (the smoke
test).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import gymnasium
import numpy as np

import vsg_sim.envs
import vsg_sim.envs.episodes
from vsg_sim.data.scene import Dataset
from vsg_sim.envs.change_detection import VSGChangeDetectionEnv
from vsg_sim.envs.rooms import demo_dataset
from vsg_sim.envs.vector import MaskedVectorEnv


def _dataset(arg: str) -> Dataset | Path | None:
    if arg == "demo":
        return demo_dataset(4)
    if arg == "default":
        return None
    return Path(arg)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--dataset", default="default", help="'default', 'demo' or a 3RScan-format root"
    )
    ap.add_argument("--split", default="test")
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--max-objects", type=int, default=96)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n", type=int, default=3, help="changes per episode (throughput part)")
    ap.add_argument("--vector-steps", type=int, default=1500)
    ap.add_argument("--skip-timings", action="store_true")
    ap.add_argument(
        "--variability",
        action="store_true",
        help="observe the shipped model's predictions in the throughput part (default off)",
    )
    ap.add_argument(
        "--fixed-pair",
        action="store_true",
        help="throughput part: every episode on the first pair a seeded reset draws, so every "
        "reset after the first is a cache hit (what the throughput is without world building)",
    )
    ap.add_argument(
        "--section",
        choices=("all", "timings", "throughput", "tables"),
        default="all",
        help="which part to run (default all)",
    )
    ap.add_argument("--repeats", type=int, default=3, help="tables part: repeats (medians)")
    ap.add_argument("--quick", action="store_true", help="tables part: a smoke-sized run")
    args = ap.parse_args(argv)
    if args.section in ("all", "timings") and not args.skip_timings:
        _timings(args)
    if args.section in ("all", "throughput"):
        _throughput(args)
    if args.section in ("all", "tables"):
        _tables_section(args)
    return 0


def _episodes_rate(
    env: VSGChangeDetectionEnv, seeds: Sequence[int], rng: np.random.Generator
) -> tuple[float, list[float]]:
    """(steps/s over whole episodes, resets included; reset wall times) of ``env``."""
    steps, resets = 0, []
    t0 = time.perf_counter()
    for seed in seeds:
        r0 = time.perf_counter()
        env.reset(seed=seed)
        resets.append(time.perf_counter() - r0)
        done = False
        while not done:
            a = int(rng.choice(np.flatnonzero(env.action_masks())))
            _, _, term, trunc, _ = env.step(a)
            done = term or trunc
            steps += 1
    return steps / (time.perf_counter() - t0), resets


def _batched_rate(venv: Any, steps: int, seed: int) -> float:
    """Steps/s (sub-env steps) of a vector env with random masked actions drawn in Python."""
    rng = np.random.default_rng(seed)
    venv.reset(seed=seed)
    for _ in range(3):
        venv.step(_masked_random(venv.action_masks(), rng))
    done, t0 = 0, time.perf_counter()
    while done < steps:
        venv.step(_masked_random(venv.action_masks(), rng))
        done += venv.num_envs
    return done / (time.perf_counter() - t0)


MJ_FRESH = "mujoco episodic, fresh pairs"
MJ_CACHED = "mujoco episodic, cached pairs"


def _tables_section(args: argparse.Namespace) -> None:
    """Issue 23: the MuJoCo path, the tables path and the batched env, in one run."""
    from vsg_sim.envs.batched import BatchedVectorEnv

    dataset = _dataset(args.dataset)
    if isinstance(dataset, Dataset):
        raise SystemExit("the tables part needs a folder (vector workers load it): use default")
    probe = VSGChangeDetectionEnv(dataset, split=args.split, n=args.n)
    _, info = probe.reset(seed=args.seed)
    scene = info["scene_id"]
    kw: dict[str, Any] = {"split": args.split, "n": args.n, "scene_id": scene}
    repeats = 1 if args.quick else args.repeats
    episodes = 2 if args.quick else args.episodes
    steps = 64 if args.quick else args.vector_steps * 20
    seeds = [args.seed + 1000 + e for e in range(episodes)]
    rows: dict[str, list[float]] = {}

    def add(label: str, value: float) -> None:
        rows.setdefault(label, []).append(value)

    warm = VSGChangeDetectionEnv(dataset, backend="tables", table_cache_size=256, **kw)
    # the tables' reference: the MuJoCo path with the same (episodic) drives
    mj_cached = VSGChangeDetectionEnv(
        dataset, backend="mujoco", cache_size=64, episodic_drives=True, **kw
    )
    _episodes_rate(warm, seeds, np.random.default_rng(0))  # builds the scene's tables
    _episodes_rate(mj_cached, seeds, np.random.default_rng(0))  # and its worlds
    build = [t.build_seconds for t in warm._table_cache._tables.values()]
    resets: list[float] = []
    for rep in range(repeats):
        rng = np.random.default_rng(rep)
        fresh_mj = VSGChangeDetectionEnv(
            dataset, backend="mujoco", cache_size=0, episodic_drives=True, **kw
        )
        add(MJ_FRESH, _episodes_rate(fresh_mj, seeds, rng)[0])
        fresh_default = VSGChangeDetectionEnv(dataset, backend="mujoco", cache_size=0, **kw)
        add("mujoco default, fresh pairs", _episodes_rate(fresh_default, seeds, rng)[0])
        fresh_tab = VSGChangeDetectionEnv(dataset, backend="tables", table_cache_size=1, **kw)
        add("tables, fresh pairs", _episodes_rate(fresh_tab, seeds[:2], rng)[0])
        add(MJ_CACHED, _episodes_rate(mj_cached, seeds, rng)[0])
        rate, r = _episodes_rate(warm, seeds, rng)
        add("tables, cached pairs", rate)
        resets += r
        for num in (1, 16, 256):
            venv = BatchedVectorEnv(num, dataset=dataset, **kw)
            venv.host._table_cache = warm._table_cache  # cached pairs: share the built tables
            add(f"batched N={num}", _batched_rate(venv, max(steps, 4 * num), rep))
            if num == 256:
                add("RSS with N=256 (MB)", _rss_mb(os.getpid()))
            venv.close()
    venv2 = gymnasium.make_vec(
        vsg_sim.envs.ENV_ID,
        2,
        vector_mode="async",
        backend="tables",
        variability=None,
        dataset=str(Path(dataset or vsg_sim.envs.episodes.default_dataset_root()).resolve()),
        **kw,
    )
    _batched_rate(venv2, 200 if not args.quick else 20, 0)  # warm-up: each worker builds tables
    for rep in range(repeats):
        add("async x2 (tables)", _batched_rate(venv2, steps // 4 if not args.quick else 20, rep))
    venv2.close()
    base = statistics.median(rows[MJ_FRESH])
    base_cached = statistics.median(rows[MJ_CACHED])
    print(
        f"tables backend (issue 23): scene {scene}, {len(build)} pairs, n={args.n}, "
        f"{episodes} episodes per figure, medians of {repeats} repeats; "
        f"load {os.getloadavg()[0]:.2f}"
    )
    print(
        "  mujoco episodic = backend='mujoco' with episodic_drives=True (the tables' "
        "reference, identical episodes); mujoco default = the default env (not episodic)"
    )
    print(
        f"  building a pair's tables: median {statistics.median(build):.2f} s "
        f"(min {min(build):.2f}, max {max(build):.2f})"
    )
    for label, values in rows.items():
        v = statistics.median(values)
        if label.startswith("RSS"):
            print(f"  {label:34s} {v:9.0f}   (budget < 1024 MB)")
            continue
        print(
            f"  {label:34s} {v:9.0f} steps/s   {v / base:8.2f}x mj episodic fresh   "
            f"{v / base_cached:8.2f}x mj episodic cached"
        )
    print(
        f"  {'reset from cached tables':34s} median {1e3 * statistics.median(resets):.3f} ms (target <= 1 ms)"
    )
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"  {'peak RSS':34s} {peak:9.0f} MB")
    print(
        "  targets: tables >= 10x mujoco episodic (fresh pairs); batched N=256 >= 100x; "
        "N=256 under 1 GB RSS"
    )


def _throughput(args: argparse.Namespace) -> None:
    """Steps/s of 1 env, sync x2, async x2 (the same env arguments, one run)."""
    if args.dataset == "demo":
        raise SystemExit("the throughput part needs a folder (vector workers load it): use default")
    kwargs: dict[str, Any] = {
        "dataset": None if args.dataset == "default" else str(Path(args.dataset).resolve()),
        "split": args.split,
        "max_objects": args.max_objects,
        "n": args.n,
        "variability": "default" if args.variability else None,
    }
    if args.fixed_pair:
        probe = gymnasium.make(vsg_sim.envs.ENV_ID, **kwargs)
        _, info = probe.reset(seed=args.seed)
        kwargs["pair"] = (info["prior_id"], info["realised_id"])
        probe.close()
    rates = {}
    workers: list[float] = []
    for label, num, mode in (
        ("1 env", 1, "sync"),
        ("sync x2", 2, "sync"),
        ("async x2", 2, "async"),
    ):
        venv = cast(
            MaskedVectorEnv,
            gymnasium.make_vec(vsg_sim.envs.ENV_ID, num, vector_mode=mode, **kwargs),
        )
        rng = np.random.default_rng(args.seed)
        venv.reset(seed=[args.seed + i for i in range(num)])
        for _ in range(20):  # warm-up: imports, template caches, first worlds
            venv.step(_masked_random(venv.action_masks(), rng))
        steps = 0
        t0 = time.perf_counter()
        while steps < args.vector_steps:
            venv.step(_masked_random(venv.action_masks(), rng))
            steps += num
        rates[label] = steps / (time.perf_counter() - t0)
        if mode == "async":
            workers = [_rss_mb(proc.pid) for proc in venv.env.processes]  # type: ignore[attr-defined]
        venv.close()
    stepping = _stepping_rate(kwargs, args)
    print(
        f"throughput (n={args.n}, random valid actions, autoreset, {args.vector_steps} steps"
        f"{', with predictions' if args.variability else ''}"
        f"{', one fixed pair ' + str(kwargs['pair']) if args.fixed_pair else ''}); "
        f"load {os.getloadavg()[0]:.2f}"
    )
    for label, rate in rates.items():
        ratio = rate / rates["1 env"]
        print(f"  {label:9s} {rate:7.0f} steps/s   {ratio:4.2f}x one env")
    print(
        f"  1 env, time in step() only (resets left out): {stepping[0]:7.0f} steps/s; "
        f"resets took {100 * stepping[1]:.0f}% of the single env's time"
    )
    print(
        f"  RSS of the two async workers: {' + '.join(f'{w:.0f}' for w in workers)} = "
        f"{sum(workers):.0f} MB (budget < 1 GB)"
    )
    print("  targets: >= 500 steps/s for one env; 2-env vector >= 1.6x one env (2 cores)")


def _rss_mb(pid: int) -> float:
    """Resident set size of a process (Linux /proc), MB."""
    with open(f"/proc/{pid}/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def _stepping_rate(kwargs: dict[str, Any], args: argparse.Namespace) -> tuple[float, float]:
    """(steps/s counting step() time only, share of wall time spent in reset()) of one env."""
    env = gymnasium.make(vsg_sim.envs.ENV_ID, **kwargs)
    rng = np.random.default_rng(args.seed)
    env.reset(seed=args.seed)
    step_t = reset_t = 0.0
    for _ in range(args.vector_steps):
        mask = env.unwrapped.action_masks()  # type: ignore[attr-defined]
        a = int(rng.choice(np.flatnonzero(mask)))
        t0 = time.perf_counter()
        _, _, term, trunc, _ = env.step(a)
        t1 = time.perf_counter()
        step_t += t1 - t0
        if term or trunc:
            env.reset()
            reset_t += time.perf_counter() - t1
    env.close()
    return args.vector_steps / step_t, reset_t / (reset_t + step_t)


def _masked_random(masks: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return np.array([int(rng.choice(np.flatnonzero(m))) for m in masks], dtype=np.int64)


def _timings(args: argparse.Namespace) -> None:

    env = VSGChangeDetectionEnv(
        _dataset(args.dataset), max_objects=args.max_objects, split=args.split, cache_size=0
    )
    env.reset(seed=args.seed)  # loads the data set, warms imports and template caches
    resets, steps, near3, per_metre, rtf = [], [], [], [], []
    cpu_resets, cpu_near3 = [], []
    objects = []
    rng = np.random.default_rng(args.seed)
    for ep in range(args.episodes):
        t0, c0 = time.perf_counter(), time.process_time()
        _, info = env.reset(seed=args.seed + 1 + ep)
        resets.append(time.perf_counter() - t0)
        cpu_resets.append(time.process_time() - c0)
        objects.append(info["num_objects"])
        done = False
        while not done:
            a = int(rng.choice(np.flatnonzero(env.action_masks())))
            t0, c0 = time.perf_counter(), time.process_time()
            _, _, term, trunc, info = env.step(a)
            dt = time.perf_counter() - t0
            cpu = time.process_time() - c0
            done = term or trunc
            steps.append(dt)
            d = info["distance"]
            if d > 0.5:
                per_metre.append(dt / d)
                rtf.append(info["sim_time"] / dt)
            if 2.5 <= d <= 3.5:
                near3.append(dt)
                cpu_near3.append(cpu)

    def ms(x: list[float]) -> str:
        return f"{1e3 * statistics.median(x):7.2f} ms" if x else "    n/a"

    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        f"data set: {args.dataset} ({args.split}), {args.episodes} episodes, "
        f"median {statistics.median(objects):.0f} objects per scan, {len(steps)} steps"
    )
    print(
        f"load average                 {os.getloadavg()[0]:7.2f}      (2 cores: > 1 inflates wall times)"
    )
    print(
        f"reset (build world, grids)   median {ms(resets)}   target < 20 ms   CPU {ms(cpu_resets)}"
    )
    print(f"step, any distance           median {ms(steps)}")
    print(
        f"step driving 2.5-3.5 m       median {ms(near3)}   target <  5 ms   CPU {ms(cpu_near3)}"
        f"  (n={len(near3)})"
    )
    print(f"step wall time per metre     median {ms(per_metre)}")
    rtf_median = statistics.median(rtf) if rtf else float("nan")
    print(f"sim time / wall time (step)  median {rtf_median:7.0f} x   target >= 200 x")
    print(f"peak RSS                     {rss:7.0f} MB")


if __name__ == "__main__":
    raise SystemExit(main())
