"""Compare the PPO policy with a random valid policy, Coverage and ``expected_distance``.

Every planner runs the same seeded episodes (the env reset with the same seed gives the same
pair and start pose) in the simulated robot, as the benchmark runs them: the planner sees the
prior map's arrays (``distance_matrix()``, classes, states, the shipped model's predictions),
the env drives and senses. An episode is kept only when at least ``n`` of its changes are
detectable from their viewpoints (what any planner could find); otherwise the next seed is
tried. Reported per planner: mean / median distance to find ``n`` changes, success rate, and
against ``ppo`` the paired mean difference with a 95% t-interval and how often ``ppo`` drove
less.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

#: Planners of the comparison; names from the planner registry plus ``ppo`` and ``random``.
DEFAULT_PLANNERS = ("ppo", "random", "coverage", "expected_distance")


@dataclass(frozen=True)
class EvalConfig:
    """Options of :func:`evaluate_policies`.

    Attributes:
        episodes: episodes kept (each with at least ``n`` detectable changes).
        seed: first env seed (training used other seeds and another split).
        n: changes to find.
        split: data split of the episodes.
        planners: the planners compared (``ppo`` first is the reference of the differences).
        policy: a ``policy.pt``; ``None``: the shipped one.
        dataset: a 3RScan-format folder; ``None``: the default synthetic set.
        max_tries: give up after this many seeds without enough kept episodes.
    """

    episodes: int = 60
    seed: int = 10_000
    n: int = 3
    split: str = "test"
    planners: tuple[str, ...] = DEFAULT_PLANNERS
    policy: str | None = None
    dataset: str | None = None
    max_tries: int = 2000

    def __post_init__(self) -> None:
        for name in ("episodes", "n", "max_tries"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"EvalConfig.{name} must be an int >= 1, got {v!r}")
        if not self.planners:
            raise ValueError("EvalConfig.planners must name at least one planner")


@dataclass
class Episode:
    """One kept episode: its seed, pair and each planner's distance and success."""

    seed: int
    prior_id: str
    realised_id: str
    distance: dict[str, float] = field(default_factory=dict)
    success: dict[str, bool] = field(default_factory=dict)


def make_planner_by_name(name: str, policy: str | None, seed: int) -> Any:
    """A planner of the comparison (``ppo``, ``random`` or any registry planner)."""
    from vsg_sim.planners import make_planner
    from vsg_sim.planners.tsp import TspConfig
    from vsg_sim.rl.planner import DEFAULT_POLICY, PPOPlanner, RandomValidPlanner

    if name == "ppo":
        return PPOPlanner(policy or DEFAULT_POLICY)
    if name == "random":
        return RandomValidPlanner()
    return make_planner(name, tsp_config=TspConfig(deterministic=True, seed=seed))


def run_planner_episode(env: Any, planner: Any, seed: int, n: int) -> tuple[float, bool]:
    """Reset ``env`` with ``seed`` and let ``planner`` choose until the env ends the episode
    or the planner stops; (metres driven, ``n`` changes found)."""
    from vsg_sim.benchmark.episodes import env_planning_problem
    from vsg_sim.planners import Observation

    env.reset(seed=seed, options={"n": n})
    dist = env.distance_matrix()
    dist = np.where(np.isfinite(dist), dist, 1e4)  # as the benchmark does
    problem = env_planning_problem(env, dist, n, env.variability, seed)
    planner.reset(problem)
    obs = Observation.initial(len(problem.instance_ids))
    total, success = 0.0, False
    while (target := planner.next_target(obs)) is not None:
        _, _, terminated, truncated, info = env.step(int(target))
        total = float(info["total_distance"])
        obs = obs.after_visit(
            int(target), changed=bool(info["reading"].changed), distance=float(info["distance"])
        )
        if terminated:
            success = True
            break
        if truncated:
            break
    return total, success


def paired_interval(diff: np.ndarray) -> tuple[float, float, float]:
    """(mean, low, high): the mean of paired differences and its 95% t-interval."""
    from scipy import stats

    k = len(diff)
    mean = float(np.mean(diff))
    if k < 2:
        return mean, math.nan, math.nan
    half = float(stats.t.ppf(0.975, k - 1) * np.std(diff, ddof=1) / math.sqrt(k))
    return mean, mean - half, mean + half


def evaluate_policies(config: EvalConfig, progress: bool = True) -> dict[str, Any]:
    """Run the comparison; returns ``{"config", "episodes", "summary"}`` (JSON-ready)."""
    from tqdm import tqdm

    from vsg_sim.rl.factory import make_env

    env = make_env(
        variability="default",
        dataset=config.dataset,
        split=config.split,
        max_objects=256,
        cache_size=4,
        invalid_action="raise",
    )
    planners = {
        name: make_planner_by_name(name, config.policy, config.seed) for name in config.planners
    }
    kept: list[Episode] = []
    bar = tqdm(total=config.episodes, desc="evaluate", unit="episode", disable=not progress)
    seed = config.seed
    while len(kept) < config.episodes:
        if seed - config.seed >= config.max_tries:
            raise RuntimeError(
                f"only {len(kept)} of {config.episodes} episodes with {config.n} detectable "
                f"changes in {config.max_tries} seeds; lower n"
            )
        _, info = env.reset(seed=seed, options={"n": config.n})
        if int(env.detectable_changes().sum()) >= config.n:
            ep = Episode(seed, info["prior_id"], info["realised_id"])
            for name, planner in planners.items():
                ep.distance[name], ep.success[name] = run_planner_episode(
                    env, planner, seed, config.n
                )
            kept.append(ep)
            bar.update()
        seed += 1
    bar.close()
    return {
        "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(config).items()},
        "episodes": [asdict(e) for e in kept],
        "summary": summarise(kept, config.planners),
    }


def summarise(episodes: list[Episode], names: tuple[str, ...]) -> dict[str, Any]:
    """Per planner: mean, median, success; against the first planner: paired differences."""
    ref = names[0]
    out: dict[str, Any] = {"reference": ref, "planners": {}}
    base = np.array([e.distance[ref] for e in episodes])
    for name in names:
        d = np.array([e.distance[name] for e in episodes])
        row: dict[str, Any] = {
            "mean_m": round(float(d.mean()), 3),
            "median_m": round(float(np.median(d)), 3),
            "success": round(float(np.mean([e.success[name] for e in episodes])), 3),
        }
        if name != ref:
            mean, lo, hi = paired_interval(d - base)
            row["minus_reference_m"] = {
                "mean": round(mean, 3),
                "ci95": [round(lo, 3), round(hi, 3)],
                "excludes_zero": bool(lo > 0 or hi < 0),
            }
            row["reference_shorter_fraction"] = round(float(np.mean(base < d)), 3)
        out["planners"][name] = row
    return out


def format_policy_comparison(result: dict[str, Any]) -> str:
    """A Markdown table of :func:`summarise`'s output."""
    s = result["summary"]
    ref = s["reference"]
    lines = [
        f"| planner | mean (m) | median (m) | success | minus {ref}: mean [95% CI] (m) "
        f"| {ref} shorter |",
        "|---|---|---|---|---|---|",
    ]
    for name, row in s["planners"].items():
        diff = row.get("minus_reference_m")
        cell = (
            f"{diff['mean']:+.2f} [{diff['ci95'][0]:+.2f}, {diff['ci95'][1]:+.2f}]" if diff else "-"
        )
        frac = f"{100 * row['reference_shorter_fraction']:.0f}%" if diff else "-"
        lines.append(
            f"| {name} | {row['mean_m']:.2f} | {row['median_m']:.2f} | "
            f"{100 * row['success']:.0f}% | {cell} | {frac} |"
        )
    return "\n".join(lines)


__all__ = [
    "DEFAULT_PLANNERS",
    "Episode",
    "EvalConfig",
    "evaluate_policies",
    "format_policy_comparison",
    "paired_interval",
    "run_planner_episode",
    "summarise",
]
