"""``python -m vsg_sim.benchmark``: planners compared in the simulated robot.

Every field of :class:`vsg_sim.benchmark.BenchmarkConfig` has a flag, whose default is read
from the field (``tests/cli/test_flags_match_configs.py`` checks both); the module docstring of
:mod:`vsg_sim.benchmark.runner` describes the run and its outputs.

``--data-seeds 0,1,2 --checkpoints-dir DIR [--training-seeds 0,1,2]`` repeats the run on the
default synthetic set of every data seed, each with the DeltaVSG trained on it
(``DIR/deltavsg-dataS-seedT.pt``), and summarises the headline figures over data sets
(:mod:`vsg_sim.benchmark.replication`); without ``--data-seeds`` the command is unchanged.

``--visits [T]`` (alone: 5) runs the long-term benchmark instead
(:mod:`vsg_sim.benchmark.long_term`): every test place visited T times by Coverage,
VSG-Planner on the static and on the online VSG, the history-only planner and the oracle,
``--n`` changes to find per visit (one value, default 3), ``--max-pairs`` places; its outputs
go to ``--out`` (default ``runs/long_term``).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vsg_sim.benchmark import (
    QUICK_N,
    QUICK_PAIRS,
    BenchmarkConfig,
    BenchmarkError,
    format_benchmark_summary,
    run_benchmark,
)
from vsg_sim.benchmark.config import protocol_preset
from vsg_sim.benchmark.protocol import CHARGES, METRICS, PROTOCOLS, SENSINGS, Protocol
from vsg_sim.cli.common import field_default, run_command
from vsg_sim.cli.executors import add_executor_arguments, executor_config_from_args
from vsg_sim.data.scene import SPLITS
from vsg_sim.planners import Need, available_planners
from vsg_sim.runtime import RunInterrupted
from vsg_sim.synth.config import DEFAULT_VISITS as LONG_TERM_VISITS

if TYPE_CHECKING:  # the long-term run pulls in the learning stack: imported when it runs
    from vsg_sim.benchmark.long_term import LongTermConfig

#: Fields of :class:`BenchmarkConfig` that no flag sets, and why.
FIELDS_WITHOUT_FLAGS: dict[str, str] = {
    "reuse_episodes": "set by --data-seeds for the runs after a data set's first (an "
    "optimisation that changes no figure, not a user's choice)",
}
#: Places of a ``--visits --quick`` run, and the long-term run's default output folder.
QUICK_PLACES = 12
LONG_TERM_OUT = Path("runs/long_term")


def _default(name: str) -> Any:
    return field_default(BenchmarkConfig, name)


def format_n(values: Sequence[int]) -> str:
    """The ``--n`` text of ``values``: ``1-10`` for consecutive values, else ``1,3,5``."""
    v = sorted(values)
    if len(v) > 1 and v == list(range(v[0], v[-1] + 1)):
        return f"{v[0]}-{v[-1]}"
    return ",".join(str(x) for x in v)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m vsg_sim.benchmark", description=__doc__.split("\n")[0]
    )
    _add_run_arguments(parser)
    add_executor_arguments(parser)
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the run journalled in --out (same options): only missing pairs run",
    )
    parser.add_argument(
        "--restart", action="store_true", help="discard an interrupted run in --out and start over"
    )
    parser.add_argument(
        "--visits",
        type=int,
        nargs="?",
        const=LONG_TERM_VISITS,
        default=None,
        metavar="T",
        help="long-term run: T visits per place with online and static VSGs "
        f"(flag alone: {LONG_TERM_VISITS}; see vsg_sim.benchmark.long_term)",
    )
    _add_replication_arguments(
        parser.add_argument_group(
            "replication", "the run repeated over synthetic data sets (none: one data set)"
        )
    )
    _add_protocol_arguments(
        parser.add_argument_group(
            "protocol", "what counts and how it is paid (a preset, then single switches over it)"
        )
    )
    _add_noise_arguments(
        parser.add_argument_group(
            "noise",
            "localisation and sensing errors (issue 24; default 0: none, the figures before it)",
        )
    )
    return parser


#: The noise flags and the BenchmarkConfig field each sets.
NOISE_FLAGS = {
    "--odometry-noise": "odometry_translation_noise",
    "--odometry-yaw-noise": "odometry_rotation_noise",
    "--false-positive-rate": "false_positive_rate",
    "--false-negative-rate": "false_negative_rate",
}


def _add_noise_arguments(group: argparse._ArgumentGroup) -> None:
    """One flag per noise field of :class:`BenchmarkConfig`, its default the field's."""
    helps = {
        "odometry_translation_noise": "std of the base's x and y odometry drift per metre "
        "driven (m/m); the base plans by its believed pose, senses from the true one",
        "odometry_rotation_noise": "std of the base's yaw odometry drift per metre driven (rad/m)",
        "false_positive_rate": "probability that an observed unchanged object is reported changed",
        "false_negative_rate": "probability that an observed change is reported unchanged",
    }
    for flag, name in NOISE_FLAGS.items():
        group.add_argument(
            flag,
            dest=name,
            type=float,
            default=_default(name),
            help=f"{helps[name]} ({_default(name)})",
        )


def _add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of the run's fields: data, split, planners, n, seed, workers, outputs."""
    parser.add_argument(
        "--data",
        type=Path,
        default=_default("data"),
        help="data set root (default: the embedded synthetic set)",
    )
    parser.add_argument(
        "--split",
        choices=SPLITS,
        default=_default("split"),
        help=f"split of the trial pairs ({_default('split')})",
    )
    parser.add_argument(
        "--planners",
        default=",".join(_default("planners")),
        help="comma-separated planner names, of: "
        + ", ".join(available_planners())
        + " (default: %(default)s)",
    )
    n_text = format_n(_default("n_values"))
    parser.add_argument("--n", default=n_text, help=f"n values: '1-10', '1,3,5' ({n_text})")
    parser.add_argument(
        "--seed",
        type=int,
        default=_default("seed"),
        help=f"the seed of everything ({_default('seed')})",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help=f"parallel processes, or Ray tasks at a time ({_default('workers')}; ray: every CPU)",
    )
    parser.add_argument(
        "--checkpoint",
        type=Path,
        default=_default("checkpoint"),
        help="DeltaVSG checkpoint (default: shipped)",
    )
    parser.add_argument(
        "--policy",
        type=Path,
        default=_default("policy"),
        help="learned policy of planners that need one, e.g. ppo (default: shipped)",
    )
    parser.add_argument(
        "--max-pairs",
        type=int,
        default=_default("max_pairs"),
        help="use only this many pairs (seeded choice; default: all)",
    )
    parser.add_argument(
        "--record-pairs",
        type=int,
        default=_default("record_pairs"),
        help=f"pairs in the .rrd ({_default('record_pairs')})",
    )
    parser.add_argument(
        "--quick", action="store_true", help=f"{QUICK_PAIRS} pairs, n in {QUICK_N}: a smoke run"
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=_default("out"),
        help=f"output folder ({_default('out')})",
    )


def _add_replication_arguments(group: argparse._ArgumentGroup) -> None:
    """``--data-seeds``, ``--training-seeds``, ``--checkpoints-dir`` (no config field: they
    choose which configs run)."""
    group.add_argument(
        "--data-seeds",
        default=None,
        help="repeat the run on the default synthetic set of each of these seeds, e.g. 0,1,2 "
        "(one run per data set in --out/dataS-seedT/, then replication.json / .md)",
    )
    group.add_argument(
        "--training-seeds",
        default="0",
        help="with --data-seeds: the training seeds of the per-data-set checkpoints (0)",
    )
    group.add_argument(
        "--checkpoints-dir",
        type=Path,
        default=None,
        help="with --data-seeds: the folder of deltavsg-dataS-seedT.pt, one checkpoint per "
        "data seed and training seed (python -m vsg_sim.train --data-seed S --seed T ...)",
    )


def _add_protocol_arguments(proto: argparse._ArgumentGroup) -> None:
    """``--protocol`` (a preset, default the field's) and the single switches over it."""
    proto.add_argument(
        "--protocol",
        choices=sorted(PROTOCOLS),
        default=protocol_preset(_default("protocol")),
        help="preset: 'default' (every change, driven metres, object sensing) or 'paper' "
        "(the published protocol: state+position, planned on 2-D centroids, charged on the "
        "target's 3-D centroids, labels read on visit)",
    )
    proto.add_argument(
        "--changes",
        default=None,
        help="kinds that count, comma-separated subset of state,position,instance (preset's)",
    )
    proto.add_argument(
        "--metric", choices=METRICS, default=None, help="what tours are planned on (preset's)"
    )
    proto.add_argument(
        "--sensing", choices=SENSINGS, default=None, help="what is sensed at a stop (preset's)"
    )
    proto.add_argument(
        "--charge", choices=CHARGES, default=None, help="what a path costs (preset's)"
    )


def protocol_from_args(args: argparse.Namespace) -> Protocol:
    """The preset of ``--protocol`` with the single switches given on top."""
    protocol = PROTOCOLS[args.protocol]
    changes: dict[str, Any] = {}
    if args.changes is not None:
        kinds = tuple(c.strip() for c in args.changes.split(",") if c.strip())
        try:
            Protocol(changes=kinds)
        except ValueError as exc:
            raise BenchmarkError(f"--changes {args.changes!r}: {exc}") from None
        changes["changes"] = kinds
    for name in ("metric", "sensing", "charge"):
        if getattr(args, name) is not None:
            changes[name] = getattr(args, name)
    try:
        return replace(protocol, **changes)
    except ValueError as exc:
        given = " ".join(f"--{k} {v}" for k, v in changes.items() if k != "changes")
        raise BenchmarkError(f"--protocol {args.protocol} {given}: {exc}") from None


def parse_n(text: str) -> tuple[int, ...]:
    try:
        values: list[int] = []
        for part in text.split(","):
            if "-" in part:
                a, b = part.split("-", 1)
                values.extend(range(int(a), int(b) + 1))
            else:
                values.append(int(part))
    except ValueError:
        raise BenchmarkError(f"--n must look like '1-10' or '1,3,5', got {text!r}") from None
    return tuple(values)


def config_from_args(args: argparse.Namespace) -> BenchmarkConfig:
    config = BenchmarkConfig(
        data=args.data,
        split=args.split,
        planners=tuple(p.strip() for p in args.planners.split(",") if p.strip()),
        n_values=parse_n(args.n),
        seed=args.seed,
        workers=_default("workers") if args.workers is None else args.workers,
        checkpoint=args.checkpoint,
        policy=args.policy,
        max_pairs=args.max_pairs,
        record_pairs=args.record_pairs,
        out=args.out,
        protocol=protocol_from_args(args),
        **{name: getattr(args, name) for name in NOISE_FLAGS.values()},
    )
    if args.quick:
        config = replace(
            config, max_pairs=min(config.max_pairs or QUICK_PAIRS, QUICK_PAIRS), n_values=QUICK_N
        )
    return config


def parse_seed_list(text: str, flag: str) -> tuple[int, ...]:
    """``"0,1,2"`` -> ``(0, 1, 2)`` (distinct, >= 0); BenchmarkError naming ``flag`` otherwise."""
    try:
        seeds = tuple(int(s) for s in text.split(",") if s.strip())
    except ValueError:
        raise BenchmarkError(f"{flag} expects comma-separated integers, got {text!r}") from None
    if not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise BenchmarkError(f"{flag} needs distinct seeds >= 0, got {text!r}")
    return seeds


def _run_replicated(args: argparse.Namespace, config: BenchmarkConfig) -> int:
    from vsg_sim.benchmark.replication import no_folder_error, run_replicated_benchmark
    from vsg_sim.synth import default_dataset_root

    if args.data is not None or args.checkpoint is not None:
        raise BenchmarkError(
            "--data-seeds sets the data set and the checkpoint of every run: leave out "
            "--data and --checkpoint (the checkpoints come from --checkpoints-dir)"
        )
    data_seeds = parse_seed_list(args.data_seeds, "--data-seeds")
    training_seeds = parse_seed_list(args.training_seeds, "--training-seeds")
    if config.needs(Need.MODEL_PROBABILITIES) and args.checkpoints_dir is None:
        raise no_folder_error(data_seeds, training_seeds)  # before generating any data set
    roots = {}
    for seed in data_seeds:
        print(
            f"data seed {seed}: the default synthetic set (generated on first use)", file=sys.stderr
        )
        roots[seed] = default_dataset_root(seed)
    try:
        doc = run_replicated_benchmark(
            config,
            roots,
            training_seeds,
            args.checkpoints_dir,
            executor=executor_config_from_args(args),
            resume=args.resume,
            restart=args.restart,
            log=lambda msg: print(msg, file=sys.stderr, flush=True),
        )
    except RunInterrupted as exc:
        print(f"\n{exc}", file=sys.stderr)
        return exc.exit_code
    print(doc["markdown"])
    print(f"results in {config.out}/ (replication.json, replication.md, one folder per run)")
    return 0


def long_term_config_from_args(args: argparse.Namespace) -> LongTermConfig:
    """The :class:`LongTermConfig` of ``--visits`` and the run flags that apply to it."""
    from vsg_sim.benchmark.long_term import LongTermConfig

    n = (3,) if args.n == format_n(_default("n_values")) else parse_n(args.n)
    if len(n) != 1:
        raise BenchmarkError(f"--visits takes one --n value (changes per visit), got {args.n!r}")
    unsupported = [
        flag
        for flag, given in (
            ("--policy", args.policy is not None),
            ("--data-seeds", args.data_seeds is not None),
            ("--protocol", args.protocol != "default" or args.changes or args.metric),
            *((flag, bool(getattr(args, name))) for flag, name in NOISE_FLAGS.items()),
        )
        if given
    ]
    if unsupported:
        raise BenchmarkError(
            f"--visits runs fixed agents on the default protocol: leave out {unsupported}"
        )
    planners = [p.strip() for p in args.planners.split(",") if p.strip()]
    planner = "vsg" if args.planners == ",".join(_default("planners")) else ",".join(planners)
    quick = args.quick
    return LongTermConfig(
        visits=args.visits,
        n=n[0],
        data=args.data,
        split="test" if args.split == _default("split") else args.split,
        seed=args.seed,
        max_scenes=QUICK_PLACES if quick and args.max_pairs is None else args.max_pairs,
        workers=_default("workers") if args.workers is None else args.workers,
        checkpoint=args.checkpoint,
        planner=planner,
        record_scenes=min(args.record_pairs, 1),
        bootstrap=200 if quick else 1000,
        draws=200 if quick else 1000,
        out=args.out,
    )


def _run_long_term(args: argparse.Namespace) -> int:
    from vsg_sim.benchmark.long_term import OUTPUT_FILES as LONG_TERM_FILES
    from vsg_sim.benchmark.long_term import run_long_term

    config = long_term_config_from_args(args)
    try:
        doc = run_long_term(config, resume=args.resume, restart=args.restart)
    except RunInterrupted as exc:
        print(f"\n{exc}", file=sys.stderr)
        return exc.exit_code
    print(doc["markdown"])
    print(
        f"{doc['places']} places, {doc['wall_s']:.0f} s, peak RSS {doc['peak_rss_mb']:.0f} MB; "
        f"results in {config.out}/ ({', '.join(LONG_TERM_FILES)})"
    )
    return 0


def _run_cli(args: argparse.Namespace) -> int:
    if args.visits is not None:
        return _run_long_term(args)
    config = config_from_args(args)
    if args.data_seeds is not None:
        return _run_replicated(args, config)
    if args.training_seeds != "0" or args.checkpoints_dir is not None:
        raise BenchmarkError("--training-seeds and --checkpoints-dir go with --data-seeds")
    executor = executor_config_from_args(args)
    try:
        doc = run_benchmark(config, executor=executor, resume=args.resume, restart=args.restart)
    except RunInterrupted as exc:
        print(f"\n{exc}", file=sys.stderr)
        return exc.exit_code
    print(format_benchmark_summary(doc["summary"], config))
    run = doc["summary"].get("run", {})
    if run.get("workers"):
        rss = ", ".join(f"{w['peak_rss_mb']:.0f}" for w in run["workers"])
        print(
            f"{run['executor']['kind']} executor, {len(run['workers'])} worker process(es), "
            f"peak RSS per worker {rss} MB; {run['pairs_resumed']} of {run['pairs']} pairs "
            "from the journal"
        )
    print(
        f"\nresults in {config.out}/ (results.json, episodes.csv, summary.md, distance_to_n.png, "
        "benchmark.rrd, journal.jsonl, manifest.json)"
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.visits is not None and args.out == _default("out"):
        args.out = LONG_TERM_OUT  # held by run_command: the folder the run writes
    return run_command(_run_cli, args, out="out")


if __name__ == "__main__":
    sys.exit(main())
