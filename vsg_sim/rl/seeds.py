"""The MaskablePPO baseline over training seeds: every seed trained, evaluated and reported.

One trained policy is one draw of a noisy procedure; the figure of the baseline is the MEAN
over several training seeds, with each seed shown. :func:`run_seeds` trains one policy per
seed (:func:`vsg_sim.rl.training.train_ppo`, the shipped configuration otherwise) and
evaluates each on the same seeded test episodes (:func:`vsg_sim.rl.evaluation.
evaluate_policies`, every planner through the one episode loop), for each evaluation setting
(n, episodes, first env seed). Every (seed) is a task of the runtime: journalled as it
finishes, ``resume`` continues, ``LocalExecutor(2)`` trains two seeds at a time.

The summary, per setting: per training seed the mean distance of ``ppo`` minus each other
planner and the share of episodes where ``ppo`` drove less; over the seeds their mean, with
a 95% scene-clustered percentile bootstrap interval (:class:`vsg_sim.stats.ClusterBootstrap`:
the evaluation episodes are the same pairs for every seed, so a replicate draws the scenes
once and averages every seed's differences on them; the interval covers the episodes' noise
at the seeds' mean, the spread between seeds is reported beside it as their std).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from vsg_sim.rl.evaluation import EvalConfig, evaluate_policies
from vsg_sim.rl.training import PPOConfig, train_ppo
from vsg_sim.stats import ClusterBootstrap

__all__ = ["EVALUATIONS", "SeedsConfig", "format_seeds", "run_seeds", "summarise_seeds"]

#: (n, episodes, first env seed) of the evaluation settings (the shipped policy's card).
EVALUATIONS: tuple[tuple[int, int, int], ...] = ((1, 40, 30_000), (3, 60, 10_000), (5, 40, 20_000))


@dataclass(frozen=True)
class SeedsConfig:
    """What :func:`run_seeds` trains and evaluates.

    Attributes:
        seeds: training seeds (the shipped policy is seed 0; fresh seeds test it).
        ppo: the training configuration of every seed (its ``seed`` is replaced).
        evaluations: (n, episodes, first env seed) settings, the same for every seed.
        planners: compared with ``ppo`` (registry names).
        eval_split: the split of the evaluation episodes (the policies train on ``ppo.split``).
        out: where each seed's policy is written (``out/seedS/``).
    """

    seeds: tuple[int, ...] = (1, 2, 3, 4, 5)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    evaluations: tuple[tuple[int, int, int], ...] = EVALUATIONS
    planners: tuple[str, ...] = ("coverage", "expected_distance")
    eval_split: str = "test"
    out: str = "runs/rl_seeds"

    def __post_init__(self) -> None:
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"SeedsConfig.seeds must be distinct and not empty: {self.seeds}")
        if "ppo" in self.planners:
            raise ValueError("SeedsConfig.planners are what ppo is compared with; leave ppo out")


def train_and_evaluate(
    config: SeedsConfig, seed: int, checkpoint_every: int | None = None
) -> dict[str, Any]:
    """One seed: train its policy, evaluate it in every setting; JSON-ready. With
    ``checkpoint_every`` the training is saved in ``out/seedS/`` as it goes, and a seed run
    again (a resumed run) continues the saved training if it has these options."""
    folder = Path(config.out) / f"seed{seed}"
    trained = train_ppo(
        replace(config.ppo, seed=seed),
        folder,
        progress=False,
        checkpoint_every=checkpoint_every,
        resume="auto",
    )
    evaluations = []
    for n, episodes, first in config.evaluations:
        ev = EvalConfig(
            episodes=episodes,
            seed=first,
            n=n,
            split=config.eval_split,
            planners=("ppo", *config.planners),
            policy=str(folder / "policy.pt"),
            dataset=config.ppo.dataset,
        )
        doc = evaluate_policies(ev, progress=False)
        evaluations.append({"n": n, "episodes": doc["episodes"], "summary": doc["summary"]})
    return {"seed": seed, "train_s": float(trained.wall_s), "evaluations": evaluations}


def summarise_seeds(
    results: list[dict[str, Any]], planners: tuple[str, ...], seed: int = 0, replicates: int = 2000
) -> dict[str, Any]:
    """Per evaluation setting: every seed's figures and their mean with its clustered interval.

    ``results``: :func:`train_and_evaluate` of each seed (their evaluation episodes equal)."""
    out: dict[str, Any] = {"seeds": [r["seed"] for r in results], "settings": []}
    for k, first in enumerate(results[0]["evaluations"]):
        episodes = [r["evaluations"][k]["episodes"] for r in results]
        pairs = [[(e["seed"], e["prior_id"], e["realised_id"]) for e in eps] for eps in episodes]
        if any(p != pairs[0] for p in pairs):
            raise ValueError("the seeds were evaluated on different episodes")
        boot = ClusterBootstrap(
            [e["scene_id"] for e in episodes[0]],
            np.random.default_rng(seed),
            replicates,
            observation="episode",
        )
        setting: dict[str, Any] = {
            "n": first["n"],
            "episodes": len(episodes[0]),
            "intervals": {**boot.describe(), "seed": seed},
            "against": {},
        }
        ppo = np.array([[e["distance"]["ppo"] for e in eps] for eps in episodes])  # (S, E)
        for name in planners:
            other = np.array([[e["distance"][name] for e in eps] for eps in episodes])
            setting["against"][name] = _against(ppo, other, boot)
        out["settings"].append(setting)
    return out


def _against(ppo: np.ndarray, other: np.ndarray, boot: ClusterBootstrap) -> dict[str, Any]:
    """``ppo`` minus ``other`` ((S, E) distances of S seeds on E episodes): per seed and over
    the seeds, metres and the share of episodes where ppo drove less."""
    diff = ppo - other
    shorter = (ppo < other).astype(np.float64)
    mean_diff = boot.interval(lambda idx: float(diff[:, idx].mean()))
    mean_shorter = boot.interval(lambda idx: float(shorter[:, idx].mean()))
    return {
        "per_seed_minus_m": [round(float(d), 3) for d in diff.mean(axis=1)],
        "per_seed_shorter": [round(float(s), 3) for s in shorter.mean(axis=1)],
        "mean_minus_m": {
            "value": round(mean_diff.value, 3),
            "ci95": _bounds(mean_diff.low, mean_diff.high),
            "std_between_seeds": round(float(diff.mean(axis=1).std(ddof=1)), 3)
            if len(diff) > 1
            else None,
        },
        "mean_shorter": {
            "value": round(mean_shorter.value, 3),
            "ci95": _bounds(mean_shorter.low, mean_shorter.high),
        },
        "seeds_with_ppo_shorter_on_average": int((diff.mean(axis=1) < 0).sum()),
    }


def _bounds(low: float, high: float) -> list[float | None]:
    return [None if not np.isfinite(v) else round(float(v), 3) for v in (low, high)]


def config_to_json(config: SeedsConfig) -> dict[str, Any]:
    """The config as the results record it (tuples as lists)."""
    d = asdict(config)
    d["ppo"] = {k: list(v) if isinstance(v, tuple) else v for k, v in d["ppo"].items()}
    d["evaluations"] = [list(e) for e in config.evaluations]
    return d


def _setup(spec: tuple[SeedsConfig, int | None]) -> tuple[SeedsConfig, int | None]:
    return spec


def _seed_task(spec: tuple[SeedsConfig, int | None], seed: int) -> dict[str, Any]:
    return train_and_evaluate(spec[0], seed, spec[1])


def run_seeds(
    config: SeedsConfig,
    workers: int = 1,
    resume: bool = False,
    restart: bool = False,
    progress: bool = True,
    checkpoint_every: int | None = None,
) -> dict[str, Any]:
    """Train and evaluate every seed (a journalled task each, in ``workers`` processes), write
    ``seeds.json`` and ``seeds.md`` into ``config.out`` as one set; returns the document.
    ``checkpoint_every`` env steps each seed's training is saved, so that a resumed run
    continues a seed killed mid-training instead of training it again."""
    from vsg_sim.data.fileio import atomic_write_json, atomic_write_text, check_writable_dir
    from vsg_sim.runtime import (
        LocalExecutor,
        RunFolder,
        SignalGuard,
        TaskCodec,
        Work,
        fingerprint,
        run_journalled,
    )

    out = check_writable_dir(Path(config.out))
    codec: TaskCodec[int, dict[str, Any]] = TaskCodec(
        key=str,
        task_to_json=lambda s: s,
        task_from_json=int,
        result_to_json=lambda _s, r: r,
        result_from_json=lambda r: r,
    )
    options = {k: v for k, v in config_to_json(config).items() if k != "out"}
    config_hash, options = fingerprint(options)
    with SignalGuard() as guard, RunFolder(out, "rl-seeds", ("seeds.json", "seeds.md")) as folder:
        run = run_journalled(
            folder,
            work=Work((config, checkpoint_every), _setup, _seed_task),
            plan=lambda: list(config.seeds),
            codec=codec,
            config_hash=config_hash,
            options=options,
            executor=LocalExecutor(workers),
            guard=guard,
            resume=resume,
            restart=restart,
            progress=progress,
            unit="seed",
        )
        results = [run.results[str(s)] for s in run.tasks]
        doc = {
            "config": config_to_json(config),
            "selected_on": "none",
            "train_s": {str(r["seed"]): round(r["train_s"], 1) for r in results},
            "summary": summarise_seeds(results, config.planners),
            "seeds": [{k: v for k, v in r.items() if k != "evaluations"} for r in results],
        }
        staging = folder.new_staging()
        atomic_write_json(staging / "seeds.json", doc)
        atomic_write_text(staging / "seeds.md", format_seeds(doc) + "\n")
        with guard.critical():
            folder.commit(run.run_id, config_hash)
    return doc


def format_seeds(doc: dict[str, Any]) -> str:
    """Markdown: per setting and compared planner, every seed and the mean with its interval."""
    s = doc["summary"]
    seeds = ", ".join(map(str, s["seeds"]))
    lines = [
        f"MaskablePPO over training seeds {seeds} (each trained as the shipped policy; "
        "evaluated on the same seeded test episodes). ppo minus each planner, metres driven "
        "(negative: ppo drove less); 95% scene-clustered percentile bootstrap of the mean "
        "over seeds.",
        "",
        "| n | episodes | against | per seed (m) | mean (m) [95% CI] | std between seeds | "
        "ppo shorter, mean [95% CI] | seeds where ppo is shorter on average |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for setting in s["settings"]:
        for name, a in setting["against"].items():
            m, sh = a["mean_minus_m"], a["mean_shorter"]
            per = ", ".join(f"{v:+.2f}" for v in a["per_seed_minus_m"])
            lines.append(
                f"| {setting['n']} | {setting['episodes']} | {name} | {per} | "
                f"{m['value']:+.2f} {_fmt_ci(m['ci95'], '{:+.2f}')} | {m['std_between_seeds']} | "
                f"{100 * sh['value']:.0f}% {_fmt_ci(sh['ci95'], '{:.0%}')} | "
                f"{a['seeds_with_ppo_shorter_on_average']} of {len(a['per_seed_minus_m'])} |"
            )
    return "\n".join(lines)


def _fmt_ci(ci: list[float | None], fmt: str) -> str:
    if ci[0] is None or ci[1] is None:
        return "[?, ?]"
    return "[" + ", ".join(fmt.format(v) for v in ci) + "]"
