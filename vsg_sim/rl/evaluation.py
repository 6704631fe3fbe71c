"""Compare the PPO policy with a random valid policy, Coverage and ``expected_distance``.

Every planner runs the same seeded episodes (the env reset with the same seed gives the same
pair and start pose) in the simulated robot, through the one episode loop
(:func:`vsg_sim.planners.episode.run_episode` with the env's
:class:`~vsg_sim.envs.inspection.EnvInspector`), as the benchmark runs them: the planner sees
the prior map's arrays (``distance_matrix()``, classes, states) and what its class needs (the
env's model predictions, the policy, or, for the oracle, the detectable changes), the env
drives and senses, and a change counts when the sensor reports one that truly happened. An episode is kept only when at least ``n`` of its changes are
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

#: Planners of the comparison (planner registry names).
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


def _supply(env: Any, policy: str | None) -> Any:
    """What meets each planner need in the env's current episode (``None``: not here)."""
    from vsg_sim.planners import Need

    def get(need: Need) -> Any:
        if need is Need.MODEL_PROBABILITIES:
            return env.variability
        if need is Need.POLICY:
            return policy
        if need is Need.REALISED_CHANGES:
            return env.detectable_changes()
        return None  # no true probabilities, class rates or activity prior in this comparison

    return get


def run_planner_episode(
    env: Any, name: str, seed: int, n: int, policy: str | None = None
) -> tuple[float, bool]:
    """Reset ``env`` with ``seed`` and run planner ``name`` through the episode loop until
    ``n`` true changes were found, the planner stops or the env ends the episode; (metres
    driven, ``n`` changes found)."""
    from vsg_sim.envs.inspection import EnvInspector, planning_problem
    from vsg_sim.planners import prepare_planner, run_episode
    from vsg_sim.planners.tsp import TspConfig

    _, info = env.reset(seed=seed, options={"n": n})
    dist = env.distance_matrix()
    dist = np.where(np.isfinite(dist), dist, 1e4)  # as the benchmark does
    base = planning_problem(env, dist, n, seed)
    planner, problem, realised = prepare_planner(
        name, base, _supply(env, policy), tsp_config=TspConfig(deterministic=True, seed=seed)
    )
    _, truly_changed = env.true_changes(env.scene, info["prior_id"], info["realised_id"])
    trace = run_episode(
        planner, problem, EnvInspector(env), realised=realised, counts=truly_changed
    )
    return trace.distance, trace.success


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
    from vsg_sim.planners import Need, planner_class
    from vsg_sim.rl.planner import DEFAULT_POLICY, load_policy

    for name in config.planners:  # an unknown planner or a bad policy fails before any episode
        if Need.POLICY in planner_class(name).needs:
            load_policy(config.policy or DEFAULT_POLICY)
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
            for name in config.planners:
                ep.distance[name], ep.success[name] = run_planner_episode(
                    env, name, seed, config.n, config.policy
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
