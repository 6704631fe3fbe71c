"""``python -m vsg_sim.train``: train a change-prediction model and write a checkpoint.

Example (the shipped default model)::

    python -m vsg_sim.train --model deltavsg --seed 0 --out assets/models/deltavsg_default.pt

``--data`` defaults to the embedded synthetic data set; ``--data-seed S`` trains on the default
synthetic set generated with seed ``S`` (a checkpoint per data set for the replicated
benchmark: ``--out DIR/deltavsg-dataS-seedT.pt``). Every flag's default comes from
:class:`vsg_sim.learning.training.TrainConfig` / :class:`vsg_sim.learning.embedding.EmbeddingConfig`. Beside the
checkpoint the command writes ``<out>.splits.txt`` (``scene_id<TAB>split``) and
``<out>.json`` (configuration, validation metrics, timing, ``selected_on`` and ``selection``:
the epoch, calibration and thresholds are chosen on validation; ``setting_selected_on``: where
the training setting of the flags was chosen, :mod:`vsg_sim.learning.selection`; the data set's
``data_index_sha256`` and ``data_seed``). ``--futures K`` (synthetic data only)
trains on K outcomes of every training reference -> rescan pair: the written one and K - 1
drawn from the generator's change process (:mod:`vsg_sim.learning.sampled_outcomes`).
``--perception LEVEL`` (``realistic``, ``poor``; ``--perception-seed S``) trains and validates
on PERCEIVED reference graphs (:mod:`vsg_sim.learning.perceived_training`: a fresh perceived
copy of the training references every epoch, the true labels of the detected objects; early
stopping, calibration and thresholds on a perceived copy of the validation references); the
card records the level and seed under ``perception``. After every
epoch the run's state is saved in ``<out>.progress.pt``: ``--resume`` continues a killed run
from its last epoch to the checkpoint an uninterrupted run writes
(:mod:`vsg_sim.learning.training_progress`), ``--restart`` discards it. Expected errors
print one line and exit with status 2 (``VSG_SIM_DEBUG=1`` shows the traceback).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch

from vsg_sim.cli.common import run_command
from vsg_sim.data.fileio import atomic_write_text
from vsg_sim.data.labels import POSITION_RULES, LabelConfig
from vsg_sim.data.perception import PERCEPTION_LEVELS
from vsg_sim.data.taxonomy import GROUP_LEVELS
from vsg_sim.learning.embedding import EDGE_FRAMES, EDGE_RELATIONS, NODE_ENCODINGS, EmbeddingConfig
from vsg_sim.learning.models import model_names
from vsg_sim.learning.training import (
    CALIBRATIONS,
    FUTURE_WEIGHTS,
    PAIR_SETS,
    POS_WEIGHTS,
    SAMPLINGS,
    TrainConfig,
)

_T = TrainConfig()
_E = EmbeddingConfig()
_L = LabelConfig()
#: Fields of :class:`TrainConfig` (``embedding.*``, ``labels.*`` for the nested configs) that
#: no flag sets, and why (none: every field has one; ``tests/cli/test_flags_match_configs.py``).
FIELDS_WITHOUT_FLAGS: dict[str, str] = {}
#: Flags that say how a run starts, not what it makes (left out of the recorded command).
_RUN_FLAGS = ("--resume", "--restart")


def _on(flag: bool) -> str:
    return "on" if flag else "off"


def _parse_value(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _model_kwargs(items: Sequence[str]) -> dict[str, Any]:
    out = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"--model-arg expects KEY=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        out[k.strip()] = _parse_value(v.strip())
    return out


def add_config_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of :class:`TrainConfig` and its embedding / label configs (shared by CLIs)."""
    _add_training_arguments(p)
    _add_embedding_arguments(p)
    p.add_argument("--epsilon", type=float, default=_L.epsilon, help="position epsilon, metres")
    p.add_argument("--position-rule", default=_L.position_rule, choices=POSITION_RULES)


def _add_training_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of :class:`TrainConfig`'s own fields."""
    p.add_argument("--model", default=_T.model, choices=model_names(), help=f"({_T.model})")
    p.add_argument(
        "--model-arg",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="model hyper-parameter, e.g. hidden_channels=32 (repeatable)",
    )
    p.add_argument("--epochs", type=int, default=_T.epochs, help=f"maximum epochs ({_T.epochs})")
    p.add_argument("--batch-size", type=int, default=_T.batch_size, help=f"({_T.batch_size})")
    p.add_argument("--lr", type=float, default=_T.lr, help=f"Adam learning rate ({_T.lr})")
    p.add_argument("--weight-decay", type=float, default=_T.weight_decay)
    p.add_argument("--gamma", type=float, default=_T.gamma, help=f"focal loss gamma ({_T.gamma})")
    p.add_argument("--pos-weight", default=_T.pos_weight, choices=POS_WEIGHTS)
    p.add_argument("--sampling", default=_T.sampling, choices=SAMPLINGS)
    p.add_argument("--patience", type=int, default=_T.patience, help=f"({_T.patience})")
    p.add_argument(
        "--validation-fraction",
        type=float,
        default=_T.validation_fraction,
        help="share of the training scenes held out if the data has no validation split "
        f"({_T.validation_fraction})",
    )
    p.add_argument(
        "--calibration",
        default=_T.calibration,
        choices=CALIBRATIONS,
        help=f"post-hoc probability calibration on validation ({_T.calibration})",
    )
    p.add_argument("--seed", type=int, default=_T.seed, help=f"({_T.seed})")
    p.add_argument(
        "--futures",
        type=int,
        default=_T.futures,
        help="labels per training reference -> rescan pair: the written one plus K - 1 drawn "
        f"from the synthetic generator's change process ({_T.futures})",
    )
    p.add_argument(
        "--future-weight",
        default=_T.future_weight,
        choices=FUTURE_WEIGHTS,
        help=f"pair: the K futures share a pair's weight; future: each counts ({_T.future_weight})",
    )
    p.add_argument(
        "--pairs",
        default=_T.pairs,
        choices=PAIR_SETS,
        help=f"training pairs: all ordered scan pairs, or reference -> rescan only ({_T.pairs})",
    )
    p.add_argument(
        "--perception",
        default=_T.perception,
        choices=tuple(PERCEPTION_LEVELS),
        help="train and validate on PERCEIVED reference graphs of this level (a fresh noise "
        "draw per epoch, true labels of the detected objects; vsg_sim.learning."
        f"perceived_training) ({_T.perception})",
    )
    p.add_argument(
        "--perception-seed",
        type=int,
        default=_T.perception_seed,
        help=f"seed of the perception noise ({_T.perception_seed})",
    )


def _add_embedding_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of :class:`EmbeddingConfig` (``--tau`` and ``--tau-percentile`` exclusive)."""
    p.add_argument("--level", default=_E.level, choices=GROUP_LEVELS, help="class taxonomy level")
    p.add_argument("--encoding", default=_E.encoding, choices=NODE_ENCODINGS)
    p.add_argument("--dim", type=int, default=_E.dim, help=f"PCA dimensions ({_E.dim})")
    tau = p.add_mutually_exclusive_group()
    tau.add_argument("--tau", type=float, default=None, help="edge distance threshold, metres")
    tau.add_argument(
        "--tau-percentile",
        type=float,
        default=None,
        help=f"tau as a percentile of training pair distances (default {_E.tau_percentile})",
    )
    p.add_argument("--edge-frame", default=_E.edge_frame, choices=EDGE_FRAMES)
    p.add_argument(
        "--attributes",
        action=argparse.BooleanOptionalAction,
        default=_E.use_attributes,
        help=f"append the attribute multi-hot to the class one-hot ({_on(_E.use_attributes)})",
    )
    p.add_argument(
        "--node-geometry",
        action=argparse.BooleanOptionalAction,
        default=_E.node_geometry,
        help=f"append 4 layout values to x ({_on(_E.node_geometry)})",
    )
    p.add_argument(
        "--edge-relations",
        default=_E.edge_relations,
        choices=EDGE_RELATIONS,
        help=f"predicates on an edge: the sender's only, or both directions ({_E.edge_relations})",
    )


def config_from_args(args: argparse.Namespace) -> TrainConfig:
    tau_m, tau_p = args.tau, args.tau_percentile
    if tau_m is None and tau_p is None:
        tau_p = _E.tau_percentile
    emb = EmbeddingConfig(
        level=args.level,
        encoding=args.encoding,
        dim=args.dim,
        tau_m=tau_m,
        tau_percentile=tau_p,
        edge_frame=args.edge_frame,
        use_attributes=args.attributes,
        node_geometry=args.node_geometry,
        edge_relations=args.edge_relations,
    )
    return TrainConfig(
        model=args.model,
        model_kwargs=_model_kwargs(args.model_arg),
        embedding=emb,
        labels=LabelConfig(epsilon=args.epsilon, position_rule=args.position_rule),
        epochs=args.epochs,
        batch_size=args.batch_size,
        lr=args.lr,
        weight_decay=args.weight_decay,
        gamma=args.gamma,
        pos_weight=args.pos_weight,
        sampling=args.sampling,
        patience=args.patience,
        validation_fraction=args.validation_fraction,
        seed=args.seed,
        calibration=args.calibration,
        futures=args.futures,
        future_weight=args.future_weight,
        pairs=args.pairs,
        perception=args.perception,
        perception_seed=args.perception_seed,
    )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m vsg_sim.train", description=__doc__.split("\n")[0])
    data = p.add_mutually_exclusive_group()
    data.add_argument("--data", type=Path, default=None, help="data set root (default: synthetic)")
    data.add_argument(
        "--data-seed",
        type=int,
        default=None,
        help="train on the default synthetic set generated with this seed (default 0)",
    )
    p.add_argument("--out", type=Path, default=None, help="checkpoint path (runs/MODEL-sSEED.pt)")
    p.add_argument(
        "--max-train-pairs",
        type=int,
        default=None,
        help="seeded subset of this many training pairs (smoke tests)",
    )
    p.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch threads (1: bit-identical runs; with more, float reductions vary run to run)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the run saved in OUT.progress.pt (same options) from its last epoch",
    )
    p.add_argument(
        "--restart", action="store_true", help="discard an interrupted run's OUT.progress.pt"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--quiet", action="store_true", help="no per-epoch lines")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_config_arguments(p)
    return p


def data_root(args: argparse.Namespace) -> Path:
    """``--data``, or the default synthetic set of ``--data-seed`` (default 0)."""
    from vsg_sim.synth import default_dataset_root, resolve_data_root

    if args.data_seed is not None:
        if args.data_seed < 0:
            raise ValueError(f"--data-seed must be >= 0, got {args.data_seed}")
        return default_dataset_root(args.data_seed)
    return resolve_data_root(args.data)


def provenance(args: argparse.Namespace, config: TrainConfig, root: Path) -> dict[str, Any]:
    """What the checkpoint and its ``<out>.json`` record of the data and of the choices: the
    data set (root, data seed, digest of its ``3RScan.json``), the command, ``selected_on`` /
    ``selection`` and where the setting came from (:mod:`vsg_sim.learning.selection`)."""
    from vsg_sim.learning.selection import setting_record, training_record
    from vsg_sim.runtime.journal import file_digest

    setting = {
        "futures": config.futures,
        "pairs": config.pairs,
        "edge_relations": config.embedding.edge_relations,
    }
    data_seed = args.data_seed if args.data_seed is not None else (0 if args.data is None else None)
    record = {
        "data": str(root),
        "data_seed": data_seed,
        "data_index_sha256": file_digest(Path(root) / "3RScan.json"),
        # the command that makes this checkpoint: a resume's --resume is not part of it
        "command": " ".join(
            ["python -m vsg_sim.train", *(a for a in args.argv if a not in _RUN_FLAGS)]
        ),
        **training_record(config),
        **setting_record(setting),
    }
    if config.perception != "none":  # a default run's card is the one written before
        record["perception"] = perception_record(config)
    return record


def perception_record(config: TrainConfig) -> dict[str, Any]:
    """What the card says of a run on perceived graphs: level, seed and its figures, what is
    trained and validated on (:mod:`vsg_sim.learning.perceived_training`)."""
    from dataclasses import asdict

    from vsg_sim.data.perception import perception_config
    from vsg_sim.learning.perceived_training import PERCEIVED

    return {
        "level": config.perception,
        "seed": config.perception_seed,
        "config": asdict(perception_config(config.perception)),
        "augmentation": "fresh per epoch (copy e of epoch e, seeded by seed, e and the scene id)",
        "validation": "one fixed perceived copy (copy 0) of the validation references at the "
        "same level: early stopping, Platt calibration and thresholds",
        "note": PERCEIVED,
    }


def training_progress(args: argparse.Namespace, config: TrainConfig, root: Path) -> Any:
    """The run's :class:`~vsg_sim.learning.training_progress.TrainingProgress` beside
    ``--out``, fingerprinted by every option that changes the checkpoint."""
    from vsg_sim.learning.training_progress import TrainingProgress, progress_path
    from vsg_sim.runtime.journal import file_digest

    options = {
        **config.to_dict(),
        "data": str(root),
        "data_index_sha256": file_digest(Path(root) / "3RScan.json"),
        "max_train_pairs": args.max_train_pairs,
        "threads": args.threads,
    }
    return TrainingProgress(progress_path(args.out), options, args.resume, args.restart)


def run(args: argparse.Namespace) -> int:
    from vsg_sim.data.reader import load_dataset
    from vsg_sim.data.taxonomy import default_taxonomy
    from vsg_sim.learning.checkpoint import save_checkpoint
    from vsg_sim.learning.sampled_outcomes import load_sampled_outcomes
    from vsg_sim.learning.training import train

    torch.set_num_threads(args.threads)
    config = config_from_args(args)
    out = args.out
    taxonomy = default_taxonomy()
    t0 = time.perf_counter()
    root = data_root(args)
    checkpoints = training_progress(args, config, root)
    checkpoints.start()  # refuses other options or an interrupted run before any work
    dataset = load_dataset(root, taxonomy)
    t_load = time.perf_counter() - t0

    def log(msg: str) -> None:
        if not args.quiet and not args.json:
            print(msg, file=sys.stderr, flush=True)

    futures = None
    if config.futures > 1:
        ids = [s.scene_id for s in (*dataset.split("train"), *dataset.split("validation"))]
        futures = load_sampled_outcomes(root, config.futures - 1, config.seed, scenes=ids)
    result = train(
        dataset,
        taxonomy,
        config,
        progress=not args.no_progress,
        log=log,
        max_train_pairs=args.max_train_pairs,
        futures=futures,
        checkpoints=checkpoints,
    )
    meta = provenance(args, config, root)
    save_checkpoint(out, result, metadata=meta)
    if result.splits is not None:
        atomic_write_text(out.with_name(out.name + ".splits.txt"), result.splits.to_text())
    summary: dict[str, Any] = {
        "checkpoint": str(out),
        "model": config.model,
        "parameters": result.model.num_parameters(),
        "checkpoint_bytes": out.stat().st_size,
        "train_pairs": result.num_train_pairs,
        "epochs_run": len(result.history),
        "best_epoch": result.best_epoch,
        "load_seconds": round(t_load, 2),
        "train_seconds": round(result.seconds, 2),
        "tau_m": result.spec.tau_m,
        "thresholds": list(result.thresholds),
        "validation": result.validation,
        "config": config.to_dict(),
        **{k: v for k, v in meta.items() if k != "command"},
    }
    atomic_write_text(out.with_name(out.name + ".json"), json.dumps(summary, indent=2) + "\n")
    checkpoints.finish()
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        v = result.validation
        aurocs = ", ".join(f"{k} {v[k]['auroc']:.3f}" for k in ("state", "position", "instance"))
        print(
            f"wrote {out} ({summary['checkpoint_bytes'] / 1e6:.2f} MB, "
            f"{summary['parameters']} parameters): {result.num_train_pairs} train pairs, "
            f"{len(result.history)} epochs (best {result.best_epoch}) in "
            f"{result.seconds:.1f} s; validation AUROC {aurocs}"
        )
    return 0


def run_guarded(args: argparse.Namespace) -> int:
    """:func:`run` with SIGINT / SIGTERM as a clean stop: exit 130 / 143 with a line saying
    what is kept (the state after the last finished epoch) and how to continue."""
    from vsg_sim.learning.training_progress import progress_path
    from vsg_sim.runtime import RunInterrupted, SignalGuard

    try:
        with SignalGuard():
            return run(args)
    except RunInterrupted as exc:
        progress = progress_path(args.out)
        exc.detail = (
            f"the run after its last finished epoch is kept in {progress}; run the same "
            "command with --resume to continue"
            if progress.exists()
            else "no epoch had finished; nothing is kept"
        )
        print(f"\n{exc}", file=sys.stderr)
        return exc.exit_code


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    if args.out is None:  # the default path, known before any work so that it can be held
        args.out = Path("runs") / f"{args.model}-s{args.seed}.pt"
    return run_command(run_guarded, args, out="out", kind="file")


if __name__ == "__main__":
    sys.exit(main())
