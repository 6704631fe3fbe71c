"""``python -m vsg_sim.rl train|evaluate``: the MaskablePPO baseline on VSGChangeDetection-v0.

::

    python -m vsg_sim.rl train --timesteps 100000 --seed 0 --out runs/ppo
    python -m vsg_sim.rl evaluate --policy runs/ppo/policy.pt --episodes 60 --n 3 --out runs/ppo
    python -m vsg_sim.rl seeds --seeds 1,2,3,4,5 --workers 2 --out benchmarks/results/rl_seeds
    python -m vsg_sim.rl train-set --timesteps 300000 --seed 0 --num-envs 128 --out runs/set

``train`` writes ``policy.pt`` + ``policy.json`` (the network and its card) and ``model.zip``
(the sb3 model), and saves the whole run every ``--checkpoint-every`` steps so that
``--resume`` continues it with the same result (:mod:`vsg_sim.rl.train_progress`); ``evaluate`` compares the policy with a random valid policy, Coverage and
``expected_distance`` on seeded test episodes and writes ``evaluation.json`` / ``.md``;
``seeds`` trains one policy per training seed as the shipped one was trained, evaluates each
on the same episodes and reports every seed and their mean with a scene-clustered interval
(``seeds.json`` / ``.md``; journalled: ``--resume`` continues); ``train-set`` trains the
set-pointer policy with the project's masked PPO on the batched env and writes the
validation-selected ``policy.pt`` (the ``set_ppo`` planner's checkpoint), ``last.pt``,
``policy.json`` and ``progress.jsonl``.
Needs the optional ``rl`` extra (sb3-contrib) for ``train``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from vsg_sim.cli.common import add_field_flags, field_values, run_command
from vsg_sim.data.fileio import atomic_write_text
from vsg_sim.planners import available_planners

if TYPE_CHECKING:
    from vsg_sim.rl.evaluation import EvalConfig
    from vsg_sim.rl.seeds import SeedsConfig
    from vsg_sim.rl.set_ppo import SetPPOConfig
    from vsg_sim.rl.training import PPOConfig

#: PPOConfig fields with a generated ``--field-name`` flag (the learning hyper-parameters).
PPO_FIELD_FLAGS: tuple[str, ...] = (
    "max_objects",
    "n_steps",
    "batch_size",
    "n_epochs",
    "learning_rate",
    "gamma",
    "gae_lambda",
    "ent_coef",
    "clip_range",
    "hidden",
    "reward_scale",
)
_PPO_HELP = {
    "max_objects": "the env's padded object count",
    "hidden": "width of the object-set network",
    "reward_scale": "rewards are multiplied by this for learning",
}
#: Default of ``train --checkpoint-every`` (env steps; a rollout of the defaults is 512).
CHECKPOINT_EVERY = 10_000
#: EvalConfig fields with a generated ``--field-name`` flag.
EVAL_FIELD_FLAGS: tuple[str, ...] = ("max_tries",)
#: Fields of PPOConfig / EvalConfig that no flag sets, and why (none: every field has one;
#: ``tests/cli/test_flags_match_configs.py`` checks it).
FIELDS_WITHOUT_FLAGS: dict[str, dict[str, str]] = {"train": {}, "evaluate": {}, "train-set": {}}
#: SetPPOConfig fields with a generated flag (every scalar one; n_values, dataset and
#: pairwise have their own).
SET_FIELD_FLAGS: tuple[str, ...] = (
    "timesteps", "seed", "num_envs", "n_steps", "epochs", "minibatches", "learning_rate",
    "gamma", "gae_lambda", "clip", "ent_coef", "vf_coef", "max_grad_norm", "reward_scale",
    "split", "max_objects", "variability", "hidden", "heads", "layers", "eval_every",
    "eval_episodes", "eval_seed", "select_split", "threads",
)  # fmt: skip


def _ints(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers, got {text!r}"
        ) from None


def build_parser() -> argparse.ArgumentParser:
    from vsg_sim.rl.evaluation import EvalConfig
    from vsg_sim.rl.training import PPOConfig

    train_d, eval_d = PPOConfig(), EvalConfig()
    parser = argparse.ArgumentParser(
        prog="python -m vsg_sim.rl", description=__doc__.split("\n")[0]
    )
    sub = parser.add_subparsers(dest="command", required=True)
    tr = sub.add_parser("train", help="train MaskablePPO, write the policy")
    tr.add_argument("--out", type=Path, required=True, help="output folder")
    tr.add_argument("--timesteps", type=int, default=train_d.timesteps)
    tr.add_argument("--seed", type=int, default=train_d.seed)
    tr.add_argument("--n-envs", type=int, default=train_d.n_envs)
    tr.add_argument("--vec", choices=("dummy", "subproc"), default=train_d.vec)
    tr.add_argument("--split", default=train_d.split)
    tr.add_argument(
        "--n-values", type=_ints, default=train_d.n_values, help="changes per episode, e.g. 1,2,3,5"
    )
    tr.add_argument(
        "--dataset", default=train_d.dataset, help="a 3RScan-format folder (default: synthetic)"
    )
    tr.add_argument(
        "--variability",
        default=train_d.variability,
        help="'default' (shipped DeltaVSG), a checkpoint, or 'none'",
    )
    tr.add_argument(
        "--checkpoint-every",
        type=int,
        default=CHECKPOINT_EVERY,
        metavar="STEPS",
        help="save the whole run (model, envs, RNG states) at the first rollout boundary "
        f"after every STEPS env steps, for --resume ({CHECKPOINT_EVERY}; 0: never)",
    )
    tr.add_argument(
        "--resume", action="store_true", help="continue the run saved in --out (same options)"
    )
    tr.add_argument("--restart", action="store_true", help="discard an interrupted run in --out")
    tr.add_argument("--no-progress", action="store_true")
    hyper = tr.add_argument_group(
        "learning", "PPOConfig fields; PPO's own in sb3's names and per env"
    )
    add_field_flags(hyper, PPOConfig, PPO_FIELD_FLAGS, _PPO_HELP)
    ev = sub.add_parser("evaluate", help="compare the policy with other planners")
    ev.add_argument(
        "--policy", default=eval_d.policy, help="a policy.pt (default: the shipped one)"
    )
    ev.add_argument("--episodes", type=int, default=eval_d.episodes)
    ev.add_argument("--seed", type=int, default=eval_d.seed)
    ev.add_argument("--n", type=int, default=eval_d.n)
    ev.add_argument("--split", default=eval_d.split)
    ev.add_argument("--dataset", default=eval_d.dataset)
    ev.add_argument(
        "--planners",
        default=",".join(eval_d.planners),
        help="comma-separated planner names (the first is the reference), of: "
        + ", ".join(available_planners()),
    )
    add_field_flags(ev, EvalConfig, EVAL_FIELD_FLAGS, {"max_tries": "seeds tried before giving up"})
    ev.add_argument("--out", type=Path, default=None, help="write evaluation.json and .md here")
    ev.add_argument("--no-progress", action="store_true")
    _add_seeds_parser(sub)
    _add_train_set_parser(sub)
    return parser


def _add_train_set_parser(sub: argparse._SubParsersAction) -> None:
    from vsg_sim.rl.set_ppo import SetPPOConfig

    d = SetPPOConfig()
    ts = sub.add_parser("train-set", help="train the set-pointer policy (masked PPO, batched env)")
    ts.add_argument("--out", type=Path, required=True, help="output folder")
    ts.add_argument(
        "--n-values", type=_ints, default=d.n_values, help="changes per episode, e.g. 1,2,3,5"
    )
    ts.add_argument("--dataset", default=d.dataset, help="a 3RScan-format folder")
    ts.add_argument(
        "--no-pairwise", action="store_true", help="attention without the object distances"
    )
    ts.add_argument("--no-progress", action="store_true")
    add_field_flags(
        ts,
        SetPPOConfig,
        SET_FIELD_FLAGS,
        {"variability": "'default' (shipped DeltaVSG), a checkpoint, or 'none'"},
    )


def set_config_from_args(args: argparse.Namespace) -> SetPPOConfig:
    """The :class:`~vsg_sim.rl.set_ppo.SetPPOConfig` of ``train-set``'s flags."""
    from vsg_sim.rl.set_ppo import SetPPOConfig

    values = field_values(args, SET_FIELD_FLAGS)
    if str(values["variability"]).lower() == "none":
        values["variability"] = None
    return SetPPOConfig(
        n_values=tuple(args.n_values),
        dataset=args.dataset,
        pairwise=not args.no_pairwise,
        **values,
    )


def _train_set(args: argparse.Namespace) -> int:
    from vsg_sim.rl.set_ppo import train_set_ppo

    config = set_config_from_args(args)
    r = train_set_ppo(config, args.out, progress=not args.no_progress)
    print(
        f"trained {r.timesteps} steps ({r.episodes} episodes) in {r.wall_s:.0f} s "
        f"({r.steps_per_s:.0f} steps/s); selected step {r.best_step} on {config.select_split} "
        f"({r.best_validation_m:.2f} m)\npolicy in {r.out}/policy.pt (card policy.json)"
    )
    return 0


def _add_seeds_parser(sub: argparse._SubParsersAction) -> None:
    from vsg_sim.rl.seeds import SeedsConfig

    d = SeedsConfig()
    se = sub.add_parser("seeds", help="train and evaluate one policy per training seed")
    se.add_argument(
        "--seeds", type=_ints, default=d.seeds, help="training seeds (default 1,2,3,4,5)"
    )
    se.add_argument(
        "--timesteps", type=int, default=d.ppo.timesteps, help="env steps per seed (shipped's)"
    )
    se.add_argument(
        "--evaluations",
        default=";".join(",".join(map(str, e)) for e in d.evaluations),
        help="n,episodes,first env seed settings separated by ';' (default: the card's)",
    )
    se.add_argument(
        "--planners", default=",".join(d.planners), help="compared with ppo (comma-separated)"
    )
    se.add_argument("--workers", type=int, default=1, help="seeds trained at a time")
    se.add_argument("--n-envs", type=int, default=d.ppo.n_envs, help="envs per training rollout")
    se.add_argument("--train-split", default=d.ppo.split, help="split the policies train on")
    se.add_argument("--eval-split", default=d.eval_split, help="split of the evaluation episodes")
    se.add_argument("--dataset", default=d.ppo.dataset, help="a 3RScan-format folder")
    se.add_argument("--out", type=Path, default=Path(d.out), help="output folder")
    se.add_argument(
        "--checkpoint-every",
        type=int,
        default=CHECKPOINT_EVERY,
        metavar="STEPS",
        help="save each seed's training every STEPS env steps, so that --resume continues a "
        f"seed killed mid-training ({CHECKPOINT_EVERY}; 0: never)",
    )
    se.add_argument("--resume", action="store_true", help="continue the run journalled in --out")
    se.add_argument("--restart", action="store_true", help="discard an interrupted run in --out")
    se.add_argument("--no-progress", action="store_true")


def seeds_config_from_args(args: argparse.Namespace) -> SeedsConfig:
    """The :class:`~vsg_sim.rl.seeds.SeedsConfig` of ``seeds``' flags."""
    from dataclasses import replace

    from vsg_sim.rl.seeds import SeedsConfig

    try:
        evaluations = tuple(
            tuple(int(v) for v in part.split(",")) for part in args.evaluations.split(";")
        )
    except ValueError:
        raise ValueError(
            f"--evaluations: expected 'n,episodes,seed;...', got {args.evaluations!r}"
        ) from None
    if any(len(e) != 3 for e in evaluations):
        raise ValueError(f"--evaluations: three numbers per setting, got {args.evaluations!r}")
    d = SeedsConfig()
    return SeedsConfig(
        seeds=tuple(args.seeds),
        ppo=replace(
            d.ppo,
            timesteps=args.timesteps,
            n_envs=args.n_envs,
            split=args.train_split,
            dataset=args.dataset,
        ),
        eval_split=args.eval_split,
        evaluations=evaluations,  # type: ignore[arg-type]
        planners=tuple(p.strip() for p in args.planners.split(",") if p.strip()),
        out=str(args.out),
    )


def _seeds(args: argparse.Namespace) -> int:
    from vsg_sim.rl.seeds import format_seeds, run_seeds

    config = seeds_config_from_args(args)
    doc = run_seeds(
        config,
        workers=args.workers,
        resume=args.resume,
        restart=args.restart,
        progress=not args.no_progress,
        checkpoint_every=args.checkpoint_every or None,
    )
    print(format_seeds(doc))
    print(f"\nwritten to {config.out}/seeds.json and seeds.md")
    return 0


def ppo_config_from_args(args: argparse.Namespace) -> PPOConfig:
    """The :class:`~vsg_sim.rl.training.PPOConfig` of ``train``'s flags."""
    from vsg_sim.rl.training import PPOConfig

    variability = None if str(args.variability).lower() == "none" else args.variability
    return PPOConfig(
        timesteps=args.timesteps,
        seed=args.seed,
        n_envs=args.n_envs,
        vec=args.vec,
        split=args.split,
        n_values=tuple(args.n_values),
        dataset=args.dataset,
        variability=variability,
        **field_values(args, PPO_FIELD_FLAGS),
    )


def eval_config_from_args(args: argparse.Namespace) -> EvalConfig:
    """The :class:`~vsg_sim.rl.evaluation.EvalConfig` of ``evaluate``'s flags."""
    from vsg_sim.rl.evaluation import EvalConfig

    return EvalConfig(
        episodes=args.episodes,
        seed=args.seed,
        n=args.n,
        split=args.split,
        planners=tuple(p.strip() for p in args.planners.split(",") if p.strip()),
        policy=args.policy,
        dataset=args.dataset,
        **field_values(args, EVAL_FIELD_FLAGS),
    )


def _train(args: argparse.Namespace) -> int:
    from vsg_sim.rl.train_progress import PROGRESS_FILE
    from vsg_sim.rl.training import train_ppo
    from vsg_sim.runtime import RunInterrupted, SignalGuard

    config = ppo_config_from_args(args)
    try:
        with SignalGuard():
            result = train_ppo(
                config,
                args.out,
                progress=not args.no_progress,
                checkpoint_every=args.checkpoint_every or None,
                resume=args.resume,
                restart=args.restart,
            )
    except RunInterrupted as exc:
        progress = args.out / PROGRESS_FILE
        exc.detail = (
            f"the run at its last checkpoint is kept in {progress}; run the same command "
            "with --resume to continue"
            if progress.exists()
            else "no checkpoint had been written; nothing is kept"
        )
        print(f"\n{exc}", file=sys.stderr)
        return exc.exit_code
    print(
        f"trained {result.timesteps} steps ({result.episodes} episodes) in {result.wall_s:.0f} s; "
        f"mean distance of the last 100 episodes {result.mean_distance_last_100:.2f} m\n"
        f"policy in {result.out}/policy.pt (card policy.json, sb3 model model.zip)"
    )
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from vsg_sim.rl.evaluation import evaluate_policies, format_policy_comparison

    config = eval_config_from_args(args)
    result = evaluate_policies(config, progress=not args.no_progress)
    table = format_policy_comparison(result)
    print(
        f"{config.episodes} episodes, n={config.n}, {config.split} split, seeds from "
        f"{config.seed}\n{table}"
    )
    if args.out is not None:
        atomic_write_text(args.out / "evaluation.json", json.dumps(result, indent=1) + "\n")
        atomic_write_text(args.out / "evaluation.md", table + "\n")
        print(f"written to {args.out}/evaluation.json and evaluation.md")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    from vsg_sim.rl.training import RLDependencyError

    args = build_parser().parse_args(argv)
    command = {"train": _train, "evaluate": _evaluate, "seeds": _seeds, "train-set": _train_set}[
        args.command
    ]
    try:
        return run_command(command, args, out="out")
    except RLDependencyError as exc:  # an ImportError: not among the common expected errors
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
