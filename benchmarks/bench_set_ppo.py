"""Training throughput of ``train-set`` (issue 23): env steps/s of the set-PPO loop, old vs new.

Usage::

    .venv/bin/python benchmarks/bench_set_ppo.py                    # the defaults of train-set
    .venv/bin/python benchmarks/bench_set_ppo.py --repeats 5 --updates 2
    .venv/bin/python benchmarks/bench_set_ppo.py --dataset DIR --quick  # a smoke run

Times whole PPO iterations of :func:`vsg_sim.rl.set_ppo.train_set_ppo` (``_collect``: the
rollout of ``num_envs`` x ``n_steps`` steps on the batched env with the network's forward
passes, then ``_update``: ``epochs`` x ``minibatches`` PPO steps) with the ``train-set``
defaults (``SetPPOConfig()``; ``--threads`` torch threads), for the current code and for the
implementation at ``--baseline`` (a git revision: ``vsg_sim/rl/set_ppo.py`` and
``set_policy.py`` read with ``git show`` into temporary modules), on the same env, alternating
old and new in each repeat, ``--updates`` iterations each, a fresh network seeded alike for
each; prints medians over ``--repeats``, the ratio new / old of the medians and the median
of the per-repeat ratios (old and new timed back to back: the steadier figure on a shared
machine; compare ratios, not absolute figures across runs). Before the timings the env
plays ``--warm-steps`` random masked steps so that the tables of the split's pairs are built
(a one-off of a run, reported apart with the set-up). Then the projected wall time of the
issue's target, 2M steps x 5 seeds, one seed at a time: ``5 x (2e6 / steps_per_s + one-off)``.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from vsg_sim.rl import set_ppo

REPO = Path(__file__).resolve().parents[1]
#: The last commit of the first slice's implementation (before the packed batches).
BASELINE = "c82e6b2"
TARGET_STEPS, TARGET_SEEDS = 2_000_000, 5
#: ``SetPPOConfig.threads`` of the baseline.
OLD_DEFAULT_THREADS = 2


def _module_at(revision: str, path: str, name: str, replace_imports: dict[str, str]) -> ModuleType:
    """``path`` as it was at ``revision``, loaded as module ``name``."""
    source = subprocess.run(
        ["git", "-C", str(REPO), "show", f"{revision}:{path}"],
        check=True, capture_output=True, text=True,
    ).stdout  # fmt: skip
    for old, new in replace_imports.items():
        source = source.replace(old, new)
    spec = importlib.util.spec_from_loader(name, loader=None)
    assert spec is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up
    exec(compile(source, f"{revision}:{path}", "exec"), module.__dict__)
    return module


def baseline_modules(revision: str) -> ModuleType:
    """The ``set_ppo`` module of ``revision``, reading that revision's ``set_policy``."""
    _module_at(revision, "vsg_sim/rl/set_policy.py", "_bench_old_set_policy", {})
    return _module_at(
        revision,
        "vsg_sim/rl/set_ppo.py",
        "_bench_old_set_ppo",
        {"from vsg_sim.rl.set_policy import": "from _bench_old_set_policy import"},
    )


def _warm(env: Any, steps: int, seed: int) -> None:
    """Random masked steps (builds the tables of the pairs met)."""
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        mask = env.action_masks()
        pick = rng.random(mask.shape) * mask
        env.step(np.argmax(pick, axis=1))


def _iterations(
    mod: ModuleType, config: Any, env: Any, state: dict[str, Any], updates: int
) -> float:
    """Steps/s of ``updates`` PPO iterations of ``mod``'s loop on ``env`` (fresh network)."""
    import torch as th

    th.manual_seed(config.seed)
    net = mod._network(config)
    opt = th.optim.Adam(net.parameters(), lr=config.learning_rate, eps=1e-5)
    obs = state["obs"]
    roll = mod._Rollout(config.n_steps, config.num_envs, obs.shape[1], config.max_objects)
    rng = np.random.default_rng(config.seed)
    t0 = time.perf_counter()
    for _ in range(updates):
        mod._collect(net, env, state, roll, config.reward_scale)
        mod._update(net, opt, roll, config, rng)
    return updates * config.n_steps * config.num_envs / (time.perf_counter() - t0)


def _report(
    paths: dict[str, ModuleType],
    config: Any,
    env: Any,
    state: dict[str, Any],
    sizes: tuple[int, int],
    one_off: float = 0.0,
) -> dict[str, float]:
    """Old and new alternating, ``sizes = (repeats, updates)``; medians, ratio, projection."""
    repeats, updates = sizes
    rates: dict[str, list[float]] = {name: [] for name in paths}
    for rep in range(repeats):
        order = list(paths) if rep % 2 == 0 else list(reversed(paths))
        for name in order:
            rates[name].append(_iterations(paths[name], config, env, state, updates))
        print(
            f"{config.threads} thread(s), repeat {rep + 1}: "
            + ", ".join(f"{k} {v[-1]:.0f}" for k, v in rates.items()),
            flush=True,
        )
    med = {name: statistics.median(v) for name, v in rates.items()}
    for name, rate in med.items():
        hours = TARGET_SEEDS * (TARGET_STEPS / rate + one_off) / 3600
        print(
            f"{config.threads} thread(s) {name:4s} {rate:8.0f} env steps/s of training "
            f"(median of {repeats}); {TARGET_STEPS:,} steps x {TARGET_SEEDS} seeds: {hours:.2f} h"
        )
    paired = statistics.median(n / o for n, o in zip(rates["new"], rates["old"], strict=True))
    print(
        f"{config.threads} thread(s) ratio new / old: {med['new'] / med['old']:.2f}x of the "
        f"medians, {paired:.2f}x the median of the {repeats} paired repeats (same run)"
    )
    return med


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--dataset", default=None, help="a 3RScan-format root (default: the default set)"
    )
    ap.add_argument("--baseline", default=BASELINE, help="git revision of the old implementation")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--updates", type=int, default=2, help="PPO iterations per timing")
    ap.add_argument("--warm-steps", type=int, default=2000)
    ap.add_argument(
        "--threads",
        default=str(set_ppo.SetPPOConfig.threads),
        help="torch threads; a comma list (e.g. 1,2) times each on the same env",
    )
    ap.add_argument("--quick", action="store_true", help="a smoke run: tiny config, 1 repeat")
    args = ap.parse_args(argv)
    import torch as th

    threads = [int(t) for t in str(args.threads).split(",")]
    config = set_ppo.SetPPOConfig(dataset=args.dataset, threads=threads[0])
    repeats, updates, warm = args.repeats, args.updates, args.warm_steps
    if args.quick:
        config = replace(set_ppo.tiny_config(), dataset=args.dataset, variability=None)
        config = replace(config, num_envs=8, n_steps=8)
        repeats, updates, warm = 1, 1, min(warm, 20)
    paths = {"old": baseline_modules(args.baseline), "new": set_ppo}
    t0 = time.perf_counter()
    table = set_ppo._variability_table(config, config.split)
    env = set_ppo._make_env(config, config.num_envs, config.split, table)
    obs, _ = env.reset(seed=config.seed * 100_003)
    setup_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    _warm(env, warm, config.seed)
    warm_s = time.perf_counter() - t0
    obs, _ = env.reset(seed=config.seed * 100_003 + 1)
    state: dict[str, Any] = {
        "obs": obs, "done": np.zeros(config.num_envs, bool),
        "returns": [], "lengths": [], "distances": [],
    }  # fmt: skip
    print(
        f"config: {config.num_envs} envs x {config.n_steps} steps, "
        f"{config.epochs} epochs x {config.minibatches} minibatches, hidden {config.hidden}, "
        f"{config.layers} block(s); baseline {args.baseline}"
    )
    print(f"one-off: set-up {setup_s:.1f} s, {warm} warm-up steps (tables) {warm_s:.1f} s")
    one_off = setup_s + warm_s
    medians = {}
    for n_threads in threads:
        th.set_num_threads(n_threads)
        medians[n_threads] = _report(
            paths, replace(config, threads=n_threads), env, state, (repeats, updates), one_off
        )
        sys.stdout.flush()
    env.close()
    default = set_ppo.SetPPOConfig.threads
    if OLD_DEFAULT_THREADS in medians and default in medians:
        was, now = medians[OLD_DEFAULT_THREADS]["old"], medians[default]["new"]
        print(
            f"train-set defaults: old ({OLD_DEFAULT_THREADS} threads) {was:.0f}, new "
            f"({default} thread(s)) {now:.0f} env steps/s: {now / was:.2f}x"
        )
    print(f"one-off per seed: {setup_s + warm_s:.0f} s (set-up and tables, in the projections)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
