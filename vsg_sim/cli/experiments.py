"""``python -m vsg_sim.experiments``: the paper's tables (I-IV), PR curves, reliability diagram.

Example::

    python -m vsg_sim.experiments --out runs/experiments            # 3 seeds, full budgets
    python -m vsg_sim.experiments --quick --out runs/experiments-quick

    python -m vsg_sim.experiments --table expected --out DIR   # expected metrics, intervals
    python -m vsg_sim.experiments --table futures --out DIR    # learning curve over K futures
    python -m vsg_sim.experiments --table context --out DIR    # factor worth, dose-response
    python -m vsg_sim.experiments --table misspecification --out DIR  # train at s, score at s'
    python -m vsg_sim.experiments --tables 1 --data-seeds 0,1,2 --out DIR  # over data sets
    python -m vsg_sim.experiments --table real --real-root DIR --out OUT  # public real metadata

What each table holds and how it is scored: :mod:`vsg_sim.learning.experiments` (the studies:
``expected_study``, ``futures_study``, ``context_study``, ``misspecification_study``). ``--quick`` (the < 10 minute budget
on 2 CPU cores) runs one seed, few epochs and (paper tables) a seeded subset of the training
pairs, (studies) fewer models, K values and strengths; explicit flags override each of these.
Every run is journalled in ``--out`` as it finishes (the paper's tables and each study have
their own journal and manifest, so they can share one folder): ``--resume`` continues an
interrupted run with the same options, ``--restart`` discards it; the outputs appear as one
set. Expected errors print one line and exit 2.

Split discipline: the studies compare settings, so they score on the VALIDATION split by
default; ``--split test`` reads test, for the final row only (a note says so). The paper's
Tables I-IV score on test, as the paper did (``--split validation`` to choose, e.g., a tau
first). Every results JSON records ``split`` and ``selected_on`` (:mod:`vsg_sim.learning.selection`).

``--data-seeds 0,1,2`` replicates the paper's tables (``--tables 1``: Table I only) over the
default synthetic sets generated with those seeds, every (data seed, training seed) a task of
one journalled run (:mod:`vsg_sim.learning.experiments.replication`).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import torch

from vsg_sim.cli.common import field_default, run_command
from vsg_sim.cli.executors import add_executor_arguments, executor_config_from_args
from vsg_sim.cli.experiments_args import (
    QUICK_BOOTSTRAP,
    QUICK_DRAWS,
    STUDIES,
    misspecification_settings,
    parse_numbers,
    parse_seeds,
    plan_default,
    plan_from_args,
    real_plan_from_args,
    study_default,
    study_models,
    study_plan_from_args,
    without_real_root,
)
from vsg_sim.learning.embedding import EDGE_RELATIONS
from vsg_sim.learning.experiments import (
    QUICK_EPOCHS,
    QUICK_PATIENCE,
    QUICK_TRAIN_PAIRS,
    run_experiments,
    seed_everything,
)
from vsg_sim.learning.experiments.context_study import (
    QUICK_STRENGTHS,
    STRENGTHS,
    run_context_study,
)
from vsg_sim.learning.experiments.expected_study import run_expected_study
from vsg_sim.learning.experiments.futures_study import (
    FUTURES_KS,
    QUICK_KS,
    run_futures_study,
)
from vsg_sim.learning.experiments.misspecification_study import (
    QUICK_TEST_STRENGTHS,
    QUICK_TRAIN_STRENGTHS,
    RATE_SCALES,
    TEST_STRENGTHS,
    TRAIN_STRENGTHS,
    run_misspecification_study,
)
from vsg_sim.learning.experiments.real_study import RealPlan
from vsg_sim.learning.experiments.studies import (
    StudyRun,
    load_study_data,
)
from vsg_sim.learning.selection import SCORED_SPLITS, final_row_note
from vsg_sim.learning.training import PAIR_SETS
from vsg_sim.runtime import make_executor


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m vsg_sim.experiments", description=__doc__.split("\n")[0]
    )
    _add_run_arguments(p)
    _add_study_arguments(p.add_argument_group("studies", "what --table STUDY trains and scores"))
    _add_budget_arguments(p.add_argument_group("training budget", "explicit values beat --quick"))
    _add_execution_arguments(p.add_argument_group("execution"))
    return p


def _add_run_arguments(p: argparse.ArgumentParser) -> None:
    """What to produce: output, data, the paper tables or a study, the models."""
    tables = ",".join(t.removeprefix("table") for t in plan_default("tables"))
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--data", type=Path, default=None, help="data set root (default: synthetic)")
    p.add_argument("--quick", action="store_true", help="the < 10 minute budget (module doc)")
    p.add_argument(
        "--seeds",
        default=None,
        help=f"comma-separated seeds ({','.join(map(str, plan_default('seeds')))}; --quick: 0)",
    )
    p.add_argument(
        "--models",
        default=None,
        help=f"Table I models, comma-separated ({','.join(plan_default('models'))})",
    )
    p.add_argument("--tables", default=tables, help=f"which paper tables ({tables})")
    p.add_argument(
        "--split",
        default=None,
        choices=SCORED_SPLITS,
        help=f"split scored: studies {study_default('split')} (they compare settings), "
        f"Tables I-IV {plan_default('split')} (as the paper); test is for the final row only",
    )
    p.add_argument(
        "--data-seeds",
        default=None,
        help="replicate the paper's tables over the default synthetic sets of these data "
        "seeds, e.g. 0,1,2 (one journalled run; not with --data or --table)",
    )
    p.add_argument(
        "--table",
        default=None,
        choices=(*STUDIES, "real"),
        help="a study instead of the paper tables: expected metrics with intervals, the "
        "learning curve over futures, context factors and strength, or (real, with "
        "--real-root) DeltaVSG against the class prior on the public real 3RScan metadata",
    )
    p.add_argument(
        "--real-root",
        type=Path,
        default=None,
        help="--table real: the folder with 3RScan.json and the 3DSSG subset's "
        "relationships_validation.json (docs/learning.md says where to download them)",
    )
    p.add_argument(
        "--folds",
        type=int,
        default=field_default(RealPlan, "folds"),
        help=f"--table real: scene-grouped cross-validation folds ({field_default(RealPlan, 'folds')})",
    )


def _add_study_arguments(g: argparse._ArgumentGroup) -> None:
    """The setting and scoring of the studies (``--table``)."""
    futures, pairs = study_default("futures"), study_default("pairs")
    relations, expected = study_default("edge_relations"), study_default("expected")
    g.add_argument(
        "--futures",
        type=int,
        default=futures,
        help=f"futures K per training reference pair ({futures})",
    )
    g.add_argument(
        "--futures-list",
        default=None,
        help=f"futures study: the K values ({','.join(map(str, FUTURES_KS))}; quick "
        f"{','.join(map(str, QUICK_KS))})",
    )
    g.add_argument(
        "--strengths",
        default=None,
        help=f"context study: context strengths ({','.join(f'{s:g}' for s in STRENGTHS)}; quick "
        f"{','.join(f'{s:g}' for s in QUICK_STRENGTHS)})",
    )
    _add_misspecification_arguments(g)
    g.add_argument("--pairs", default=pairs, choices=PAIR_SETS, help=f"training pairs ({pairs})")
    g.add_argument(
        "--edge-relations", default=relations, choices=EDGE_RELATIONS, help=f"({relations})"
    )
    g.add_argument(
        "--draws",
        type=int,
        default=None,
        help=f"outcome draws of the expected metrics ({expected.draws}; quick {QUICK_DRAWS})",
    )
    g.add_argument(
        "--bootstrap",
        type=int,
        default=None,
        help=f"scene-bootstrap replicates ({expected.bootstrap}; quick {QUICK_BOOTSTRAP})",
    )


def _add_misspecification_arguments(g: argparse._ArgumentGroup) -> None:
    """The training and test settings of ``--table misspecification``."""

    def show(values: Sequence[float]) -> str:
        return ",".join(f"{v:g}" for v in values)

    g.add_argument(
        "--train-strengths",
        default=None,
        help=f"misspecification study: context strengths trained at ({show(TRAIN_STRENGTHS)}; "
        f"quick {show(QUICK_TRAIN_STRENGTHS)})",
    )
    g.add_argument(
        "--test-strengths",
        default=None,
        help=f"misspecification study: context strengths scored at ({show(TEST_STRENGTHS)}; "
        f"quick {show(QUICK_TEST_STRENGTHS)})",
    )
    g.add_argument(
        "--rate-scales",
        default=None,
        help="misspecification study: per-class rate shifts scored at (of the set at s = 1; "
        f"{show(RATE_SCALES)}; 'none' for no shift)",
    )


def _add_budget_arguments(g: argparse._ArgumentGroup) -> None:
    """Epochs, patience and training pairs (``None``: the ``--quick`` or full default)."""
    epochs, patience = plan_default("epochs"), plan_default("patience")
    g.add_argument(
        "--epochs", type=int, default=None, help=f"max epochs ({epochs}; quick {QUICK_EPOCHS})"
    )
    g.add_argument(
        "--patience", type=int, default=None, help=f"({patience}; quick {QUICK_PATIENCE})"
    )
    g.add_argument(
        "--max-train-pairs",
        type=int,
        default=None,
        help=f"keep the first N training pairs (all; quick {QUICK_TRAIN_PAIRS})",
    )


def _add_execution_arguments(g: argparse._ArgumentGroup) -> None:
    """Threads, executor and output chatter."""
    g.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch threads per run (1: bit-identical runs, and as fast here for these small graphs)",
    )
    g.add_argument(
        "--workers",
        type=int,
        default=None,
        help="runs at a time: local processes (default 1) or Ray tasks (default: every CPU)",
    )
    add_executor_arguments(g)
    g.add_argument(
        "--resume",
        action="store_true",
        help="continue the run journalled in --out (same options): only missing runs train",
    )
    g.add_argument(
        "--restart", action="store_true", help="discard an interrupted run in --out, start over"
    )
    g.add_argument("--no-progress", action="store_true", help="no progress bar")
    g.add_argument("--quiet", action="store_true", help="no per-run lines")


def run_study(args: argparse.Namespace) -> int:
    from vsg_sim.data import load_dataset
    from vsg_sim.data.taxonomy import default_taxonomy
    from vsg_sim.synth import resolve_data_root

    if args.data_seeds is not None:
        raise ValueError(
            f"--data-seeds replicates the paper's tables; --table {args.table} runs on one data "
            "set (--data)"
        )
    if args.executor != "local":
        # The studies share one in-memory data set per data set root; they run in this process.
        raise ValueError(
            f"--table {args.table} runs locally; --executor {args.executor} is for Tables I-IV"
        )
    plan = study_plan_from_args(args)
    models = study_models(args)
    misspec = misspecification_settings(args) if args.table == "misspecification" else None
    ks = (
        parse_numbers(args.futures_list, "--futures-list")
        if args.futures_list is not None
        else (QUICK_KS if args.quick else FUTURES_KS)
    )
    if any(k < 1 for k in ks):
        raise ValueError(f"--futures-list values must be >= 1, got {ks}")
    strengths = (
        parse_numbers(args.strengths, "--strengths", float)
        if args.strengths is not None
        else (QUICK_STRENGTHS if args.quick else STRENGTHS)
    )
    out = args.out  # checked and held by run_command
    torch.set_num_threads(args.threads)
    t0 = time.perf_counter()
    taxonomy = default_taxonomy()
    root = resolve_data_root(args.data)
    command = " ".join(["python -m vsg_sim.experiments", *args.argv])
    plan = replace(plan, extra={"data": str(root), "command": command})

    def log(msg: str) -> None:
        if not args.quiet:
            print(msg, file=sys.stderr, flush=True)

    data = load_study_data(root, load_dataset(root, taxonomy), taxonomy, plan.split)
    log(f"data {root}: {len(data.dataset)} scenes, {len(data.keys)} {plan.split} reference pairs")
    note = final_row_note(plan.split)
    if note:
        print(note, file=sys.stderr, flush=True)
    how = StudyRun(out, not args.no_progress, log, args.resume, args.restart)
    if args.table == "expected":
        res = run_expected_study(data, plan, how, models)
    elif args.table == "futures":
        res = run_futures_study(data, plan, how, ks, models)
    elif misspec is not None:
        res = run_misspecification_study(data, plan, how, misspec[0], misspec[1], models)
    else:
        res = run_context_study(data, plan, how, strengths, models)
    print(res["markdown"])
    print(f"wrote {out} in {time.perf_counter() - t0:.1f} s")
    return 0


def run_replicated(args: argparse.Namespace) -> int:
    """``--data-seeds``: the paper's tables on the default synthetic set of every data seed."""
    from vsg_sim.data.taxonomy import default_taxonomy
    from vsg_sim.learning.experiments.replication import run_replicated_experiments
    from vsg_sim.synth import default_dataset_root

    if args.data is not None:
        raise ValueError("--data-seeds generates its data sets; leave out --data")
    data_seeds = parse_seeds(args.data_seeds, "--data-seeds")
    plan = plan_from_args(args)
    executor = make_executor(executor_config_from_args(args))
    out = args.out  # checked and held by run_command
    torch.set_num_threads(args.threads)
    t0 = time.perf_counter()

    def log(msg: str) -> None:
        if not args.quiet:
            print(msg, file=sys.stderr, flush=True)

    roots = {}
    for seed in data_seeds:
        log(f"data seed {seed}: the default synthetic set (generated on first use)")
        roots[seed] = default_dataset_root(seed)
    command = " ".join(["python -m vsg_sim.experiments", *args.argv])
    plan = replace(
        plan, extra={"data": {str(s): str(r) for s, r in roots.items()}, "command": command}
    )
    doc = run_replicated_experiments(
        roots,
        default_taxonomy(),
        plan,
        out,
        progress=not args.no_progress,
        log=log,
        executor=executor,
        threads=args.threads,
        resume=args.resume,
        restart=args.restart,
    )
    print(doc["markdown"])
    print(f"wrote {out} in {time.perf_counter() - t0:.1f} s")
    return 0


def run_real(args: argparse.Namespace) -> int:
    """``--table real --real-root DIR``: the real-data track (vsg_sim.learning.experiments.real_study)."""
    from vsg_sim.learning.experiments.real_data import load_real_data
    from vsg_sim.learning.experiments.real_study import RealContext, run_real_study

    if args.table != "real" or args.real_root is None:
        raise ValueError("--table real and --real-root DIR go together")
    if args.executor != "local":
        raise ValueError(
            f"--table real runs locally; --executor {args.executor} is for Tables I-IV"
        )
    plan = real_plan_from_args(args)
    out = args.out  # checked and held by run_command
    torch.set_num_threads(args.threads)
    t0 = time.perf_counter()
    argv = without_real_root(args.argv)
    plan = replace(plan, extra={"command": " ".join(["python -m vsg_sim.experiments", *argv])})

    def log(msg: str) -> None:
        if not args.quiet:
            print(msg, file=sys.stderr, flush=True)

    data = load_real_data(args.real_root)
    counts = data.counts
    log(f"real data {args.real_root}: {counts['references']} references, {counts['pairs']} pairs")
    how = StudyRun(out, not args.no_progress, log, args.resume, args.restart)
    res = run_real_study(RealContext(data, plan), how)
    print(res["markdown"])
    print(f"wrote {out} in {time.perf_counter() - t0:.1f} s")
    return 0


def run(args: argparse.Namespace) -> int:
    if args.table == "real" or args.real_root is not None:
        return run_real(args)
    if args.table is not None:
        return run_study(args)
    if args.data_seeds is not None:
        return run_replicated(args)
    from vsg_sim.data.reader import load_dataset
    from vsg_sim.data.taxonomy import default_taxonomy
    from vsg_sim.learning.evaluation import load_truth
    from vsg_sim.synth import resolve_data_root

    plan = plan_from_args(args)
    executor = make_executor(executor_config_from_args(args))
    out = args.out  # checked and held by run_command
    torch.set_num_threads(args.threads)
    seed_everything(plan.seeds[0])
    t0 = time.perf_counter()
    taxonomy = default_taxonomy()
    root = resolve_data_root(args.data)
    dataset = load_dataset(root, taxonomy)
    truth = load_truth(root)
    command = " ".join(["python -m vsg_sim.experiments", *args.argv])
    plan = replace(plan, extra={"data": str(root), "command": command})

    def log(msg: str) -> None:
        if not args.quiet:
            print(msg, file=sys.stderr, flush=True)

    log(f"data {root}: {len(dataset)} scenes, loaded in {time.perf_counter() - t0:.1f} s")
    note = final_row_note(plan.split)
    if note:
        log(f"{note} (Tables I-IV read test, as the paper did)")
    results = run_experiments(
        dataset,
        taxonomy,
        plan,
        out,
        truth,
        progress=not args.no_progress,
        log=log,
        executor=executor,
        threads=args.threads,
        resume=args.resume,
        restart=args.restart,
    )
    print(results["markdown"])
    print(f"wrote {out} in {time.perf_counter() - t0:.1f} s")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    return run_command(run, args, out="out")


if __name__ == "__main__":
    sys.exit(main())
