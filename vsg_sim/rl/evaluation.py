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
against ``ppo`` the paired mean difference and how often ``ppo`` drove less, each with a 95%
percentile interval of a scene-clustered bootstrap over the episodes
(:class:`vsg_sim.stats.ClusterBootstrap`, the benchmark's: episodes of one scene are
correlated, so each replicate draws the scenes with replacement and keeps all their episodes;
the replicates are drawn once, seeded with the evaluation's seed, and every planner's figures
are computed on the same ones, so they are paired). ``summary["intervals"]`` records the
method, the unit and the numbers of scenes, episodes and replicates.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from vsg_sim.stats import ClusterBootstrap, Interval, mean_difference, mean_of

#: Planners of the comparison (planner registry names).
DEFAULT_PLANNERS = ("ppo", "random", "coverage", "expected_distance")
#: Bootstrap replicates of the intervals.
REPLICATES = 2000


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
    """One kept episode: its seed, scene, pair and each planner's distance and success."""

    seed: int
    scene_id: str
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


def paired_interval(
    a: np.ndarray, b: np.ndarray, scenes: list[str], seed: int = 0
) -> tuple[float, float, float]:
    """(mean, low, high): the mean of the paired differences ``a - b`` and its 95% percentile
    interval of a scene-clustered bootstrap (``scenes``: each pair's scene; ``nan`` bounds with
    fewer than two scenes)."""
    boot = ClusterBootstrap(scenes, np.random.default_rng(seed), REPLICATES, observation="episode")
    r = mean_difference(np.asarray(a, float), np.asarray(b, float), boot)
    return r.value, r.low, r.high


def evaluate_policies(config: EvalConfig, progress: bool = True) -> dict[str, Any]:
    """Run the comparison; returns ``{"config", "episodes", "summary"}`` (JSON-ready)."""
    from tqdm import tqdm

    from vsg_sim.planners import Need, planner_class
    from vsg_sim.rl.factory import make_env
    from vsg_sim.rl.planner import DEFAULT_POLICY, load_policy

    for name in config.planners:  # an unknown planner or a bad policy fails before any work
        cls = planner_class(name)
        if Need.POLICY in cls.needs:
            check = getattr(cls, "check_policy", None)
            if check is not None:
                check(config.policy)
            else:
                load_policy(config.policy or DEFAULT_POLICY)
    env = make_env(
        variability="default",
        dataset=config.dataset,
        split=config.split,
        max_objects=256,
        cache_size=4,
        invalid_action="raise",
    )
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
            ep = Episode(seed, str(info["scene_id"]), info["prior_id"], info["realised_id"])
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
        "summary": summarise(kept, config.planners, seed=config.seed),
    }


def _rounded(r: Interval, digits: int = 3) -> list[float | None]:
    """The interval's bounds, rounded (``None`` where undefined: fewer than two scenes)."""
    return [round(x, digits) if np.isfinite(x) else None for x in (r.low, r.high)]


def summarise(
    episodes: list[Episode], names: tuple[str, ...], seed: int = 0, replicates: int = REPLICATES
) -> dict[str, Any]:
    """Per planner: mean, median, success; against the first planner: paired differences and
    the share of episodes where it drove less, with scene-clustered bootstrap intervals drawn
    once with ``seed`` (the same replicates for every planner: paired)."""
    ref = names[0]
    boot = ClusterBootstrap(
        [e.scene_id for e in episodes],
        np.random.default_rng(seed),
        replicates,
        observation="episode",
    )
    out: dict[str, Any] = {
        "reference": ref,
        "intervals": {**boot.describe(), "seed": seed},
        "planners": {},
    }
    base = np.array([e.distance[ref] for e in episodes])
    for name in names:
        d = np.array([e.distance[name] for e in episodes])
        row: dict[str, Any] = {
            "mean_m": round(float(d.mean()), 3),
            "median_m": round(float(np.median(d)), 3),
            "success": round(float(np.mean([e.success[name] for e in episodes])), 3),
        }
        if name != ref:
            diff = mean_difference(d, base, boot)
            shorter = mean_of((base < d).astype(float), boot)
            low, high = _rounded(diff)
            row["minus_reference_m"] = {
                "mean": round(diff.value, 3),
                "ci95": [low, high],
                "excludes_zero": bool(
                    low is not None and high is not None and (low > 0 or high < 0)
                ),
                "episodes": diff.units,
                "scenes": diff.clusters,
            }
            row["reference_shorter_fraction"] = round(shorter.value, 3)
            row["reference_shorter_ci95"] = _rounded(shorter)
        out["planners"][name] = row
    return out


def _bounds(ci: list[float | None], fmt: str, k: float = 1.0) -> str:
    return ", ".join("?" if x is None else format(k * x, fmt) for x in ci)


def format_policy_comparison(result: dict[str, Any]) -> str:
    """A Markdown table of :func:`summarise`'s output, and a line naming the intervals."""
    s = result["summary"]
    ref = s["reference"]
    lines = [
        f"| planner | mean (m) | median (m) | success | minus {ref}: mean [95% CI] (m) "
        f"| {ref} shorter [95% CI] |",
        "|---|---|---|---|---|---|",
    ]
    for name, row in s["planners"].items():
        diff = row.get("minus_reference_m")
        cell = f"{diff['mean']:+.2f} [{_bounds(diff['ci95'], '+.2f')}]" if diff else "-"
        frac = "-"
        if diff:
            frac = f"{100 * row['reference_shorter_fraction']:.0f}%"
            if "reference_shorter_ci95" in row:
                frac += f" [{_bounds(row['reference_shorter_ci95'], '.0f', 100.0)}]"
        lines.append(
            f"| {name} | {row['mean_m']:.2f} | {row['median_m']:.2f} | "
            f"{100 * row['success']:.0f}% | {cell} | {frac} |"
        )
    iv = s.get("intervals")
    if iv:
        lines += [
            "",
            f"95% intervals: {iv['method']}; unit {iv['unit']}, {iv['clusters']} scenes, "
            f"{iv['episodes']} episodes, {iv['replicates']} replicates, seed {iv['seed']}; "
            "paired: every planner on the same resampled scenes.",
        ]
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
