"""Resident memory of VSGChangeDetection-v0 under load: 10,000 resets and 100,000 steps.

Usage::

    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_env_memory.py            # the full run
    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_env_memory.py --quick    # a smoke run
    .venv/bin/python benchmarks/bench_env_memory.py --dataset PATH --backend tables

One env made with ``gymnasium.make`` (the registered wrappers included) on the default data
set's ``--split`` runs ``--resets`` episodes of up to ``--steps / --resets`` steps each (random
valid actions from the action mask, seeded), then steps on with resets where episodes end
until ``--steps`` steps are done; every pair is drawn by the env's seeded reset, so the world
cache (``cache_size``, default 8) keeps turning over. The first ``--warmup`` resets fill the
caches (worlds, labels, predictions, distance rows), after which memory should stay flat.
Prints the RSS (``VmRSS``, after a ``gc.collect()``) at the start, after the warm-up, at every
tenth of the run and at the end, the growth after the warm-up (the target of issue 25: under
50 MB) and the peak RSS. ``--json FILE`` writes the figures. ``--quick``: 60 resets, 600 steps,
a warm-up of 20 resets. Every 256th world build hands glibc's freed heap pages back
(``envs/memory.py``); ``VSG_SIM_MALLOC_TRIM=0`` runs without, as before the fix (67 MB).
"""

from __future__ import annotations

import argparse
import gc
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

import vsg_sim.envs
from vsg_sim.data.fileio import atomic_write_text
from vsg_sim.envs.memory import release_freed_memory
from vsg_sim.runtime import peak_rss_mb

TARGET_MB = 50.0


def rss_mb() -> float:
    """Current resident memory of this process, MB (``VmRSS``), after a garbage collection."""
    gc.collect()
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status (Linux only)")


def _dataset(arg: str) -> str | None:
    return None if arg == "default" else arg


class Load:
    """The env, its action generator and the counts of what it ran."""

    def __init__(self, env: Any, seed: int) -> None:
        self.env = env
        self.rng = np.random.default_rng(seed)
        self.resets = 0
        self.steps = 0
        self.seed = seed

    def reset(self) -> None:
        # seeded once: the env's own generator draws every later pair
        self.env.reset(seed=self.seed if self.resets == 0 else None)
        self.resets += 1

    def step(self) -> bool:
        """One random valid step; True when the episode ended."""
        mask = self.env.unwrapped.action_masks()
        _, _, term, trunc, _ = self.env.step(int(self.rng.choice(np.flatnonzero(mask))))
        self.steps += 1
        return bool(term or trunc)

    def episode(self, budget: int) -> None:
        self.reset()
        for _ in range(budget):
            if self.step():
                return


def run(args: argparse.Namespace) -> dict[str, Any]:
    """The load and its RSS samples."""
    resets = 60 if args.quick else args.resets
    steps = 600 if args.quick else args.steps
    warmup = 20 if args.quick else args.warmup
    start = rss_mb()
    env = gymnasium.make(
        vsg_sim.envs.ENV_ID,
        dataset=_dataset(args.dataset),
        split=args.split,
        backend=args.backend,
        disable_env_checker=True,
    )
    load = Load(env, args.seed)
    budget = max(steps // resets, 1)
    t0 = time.perf_counter()
    for _ in range(warmup):
        load.episode(budget)
    after_warmup = rss_mb()
    samples = [(load.resets, load.steps, after_warmup)]
    tenth = max((resets - warmup) // 10, 1)
    while load.resets < resets:
        load.episode(budget)
        if (load.resets - warmup) % tenth == 0:
            samples.append((load.resets, load.steps, rss_mb()))
    ended = True
    while load.steps < steps:  # the steps the episodes did not use, resetting where they end
        if ended:
            load.reset()
        ended = load.step()
    end = rss_mb()
    samples.append((load.resets, load.steps, end))
    env.close()
    return {
        "backend": args.backend,
        "split": args.split,
        "malloc_trim": release_freed_memory(),  # whether the env can hand freed pages back
        "resets": load.resets,
        "steps": load.steps,
        "warmup_resets": warmup,
        "seconds": round(time.perf_counter() - t0, 1),
        "rss_start_mb": round(start, 1),
        "rss_after_warmup_mb": round(after_warmup, 1),
        "rss_end_mb": round(end, 1),
        "growth_after_warmup_mb": round(end - after_warmup, 1),
        "max_rss_after_warmup_mb": round(max(s[2] for s in samples), 1),
        "peak_rss_mb": round(peak_rss_mb(), 1),
        "samples": [{"resets": r, "steps": s, "rss_mb": round(m, 1)} for r, s, m in samples],
        "target_mb": TARGET_MB,
    }


def report(doc: dict[str, Any]) -> None:
    print(
        f"VSGChangeDetection-v0 ({doc['backend']}, split {doc['split']}): {doc['resets']} resets, "
        f"{doc['steps']} steps in {doc['seconds']} s; freed heap pages handed back "
        f"(malloc_trim): {doc['malloc_trim']}"
    )
    print(f"RSS at start:         {doc['rss_start_mb']:8.1f} MB (before the env)")
    print(
        f"RSS after warm-up:    {doc['rss_after_warmup_mb']:8.1f} MB ({doc['warmup_resets']} resets)"
    )
    for s in doc["samples"][1:-1]:
        print(f"  after {s['resets']:6d} resets, {s['steps']:7d} steps: {s['rss_mb']:8.1f} MB")
    print(f"RSS at the end:       {doc['rss_end_mb']:8.1f} MB")
    growth = doc["growth_after_warmup_mb"]
    verdict = "met" if growth < TARGET_MB else "NOT met"
    print(f"growth after warm-up: {growth:8.1f} MB (target < {TARGET_MB:.0f} MB: {verdict})")
    print(f"peak RSS:             {doc['peak_rss_mb']:8.1f} MB")


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dataset", default="default", help="'default' or a 3RScan-format root")
    ap.add_argument("--split", default="test")
    ap.add_argument("--backend", default="mujoco", choices=("mujoco", "tables"))
    ap.add_argument("--resets", type=int, default=10_000)
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--warmup", type=int, default=500, help="resets before the baseline RSS")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="a smoke run (60 resets, 600 steps)")
    ap.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the figures")
    args = ap.parse_args(argv)
    if not args.quick and not 0 <= args.warmup < args.resets:
        ap.error(f"--warmup must be in 0 ... --resets - 1, got {args.warmup}")
    doc = {
        "command": "python benchmarks/bench_env_memory.py " + " ".join(argv or sys.argv[1:]),
        "selected_on": "none",
        **run(args),
    }
    report(doc)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.json, json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
