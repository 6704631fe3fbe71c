"""Training variants tried against the oracle gap: AUROC on reference -> rescan pairs.

    python benchmarks/learning_variants.py [--seed 0] [--variants default,geom,...]
        [--data DIR] [--epochs N] [--split validation|test] [--json PATH]

Each variant is the library's default :class:`~vsg_sim.learning.training.TrainConfig` with a few fields
changed, or trained on fewer training pairs / scenes (:data:`VARIANTS`). For each, it trains on the default synthetic set (seed 0) and prints
the AUROC per variability on the reference -> rescan pairs of ``--split`` beside the Bayes
oracle, the gap, the AUROC on all ordered pairs of the split, the ECE on the reference pairs,
the best / last epoch and the training time. The variants are candidates to choose between,
so the split is VALIDATION by default (each run's epoch, calibration and thresholds are chosen
on it too: a fair criterion between variants, slightly optimistic for each); ``--split test``
reads test, for the final row only (a note on stderr says so). ``--json PATH`` writes the
candidates, their figures and ``selected_on`` / ``split`` (:mod:`vsg_sim.learning.selection`).
One seed per variant: differences under ~0.005 are within the seed-to-seed spread of Table I.
``--data`` and ``--epochs`` (the maximum, default :class:`TrainConfig`'s) make smoke runs,
e.g. ``--variants default --epochs 1``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from vsg_sim.data.reader import load_dataset
from vsg_sim.data.scene import Dataset
from vsg_sim.data.taxonomy import default_taxonomy
from vsg_sim.learning.dataset import scene_graphs
from vsg_sim.learning.embedding import VARIABILITIES, EmbeddingConfig
from vsg_sim.learning.evaluation import load_truth
from vsg_sim.learning.experiments.tables import strict_json
from vsg_sim.learning.inference import predict_graphs
from vsg_sim.learning.metrics import report
from vsg_sim.learning.models import get_model
from vsg_sim.learning.selection import SCORED_SPLITS, final_row_note, training_record
from vsg_sim.learning.training import TrainConfig, train
from vsg_sim.synth import resolve_data_root

#: name -> TrainConfig fields ("embedding": EmbeddingConfig fields; "max_train_pairs": a seeded
#: subset of the training pairs; "train_scenes": a seeded share of the training SCENES).
VARIANTS: dict[str, dict[str, Any]] = {
    "default": {},
    "node_geometry": {"embedding": {"node_geometry": True}},
    "edge_relations_both": {"embedding": {"edge_relations": "both"}},
    "weight_decay_1e-4": {"weight_decay": 1e-4},
    "dropout_0.5_wd_1e-4": {"model_kwargs": {"dropout": 0.5}, "weight_decay": 1e-4},
    "encoder_32": {"model_kwargs": {"encoder_channels": 32}},
    "bce_unweighted": {"gamma": 0.0, "pos_weight": "none"},
    "deltavsg_prior": {"model": "deltavsg_prior"},
    "aggr_related": {"model_kwargs": {"aggr": "related"}},
    "aggr_related_tau_p100": {
        "model_kwargs": {"aggr": "related"},
        "embedding": {"tau_percentile": 100.0},
    },
    "tau_p25": {"embedding": {"tau_percentile": 25.0}},
    "pca48": {"embedding": {"encoding": "pca", "dim": 48}},
    "train_pairs_800": {"max_train_pairs": 800},
    "train_pairs_1600": {"max_train_pairs": 1600},
    "train_scenes_25%": {"train_scenes": 0.25},
    "train_scenes_50%": {"train_scenes": 0.5},
}


def subsample_train_scenes(dataset: Dataset, share: float, seed: int) -> Dataset:
    """``dataset`` with a seeded ``share`` of its training scenes (validation and test kept)."""
    train_ids = [s.scene_id for s in dataset.scenes if s.split == "train"]
    rng = np.random.default_rng(seed)
    keep = set(rng.choice(train_ids, size=max(1, round(share * len(train_ids))), replace=False))
    scenes = tuple(s for s in dataset.scenes if s.split != "train" or s.scene_id in keep)
    return replace(dataset, scenes=scenes)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated names")
    parser.add_argument("--data", type=Path, default=None, help="(the default synthetic set)")
    parser.add_argument(
        "--epochs", type=int, default=TrainConfig.epochs, help=f"({TrainConfig.epochs})"
    )
    parser.add_argument(
        "--split",
        default="validation",
        choices=SCORED_SPLITS,
        help="split scored (validation: to choose; test: the final row only)",
    )
    parser.add_argument("--json", type=Path, default=None, help="write the results here")
    args = parser.parse_args(argv)
    names = [v for v in args.variants.split(",") if v]
    unknown = [v for v in names if v not in VARIANTS]
    if unknown:
        print(f"unknown variants {unknown}; known: {', '.join(VARIANTS)}", file=sys.stderr)
        return 2
    torch.set_num_threads(2)
    tax = default_taxonomy()
    root = resolve_data_root(args.data)
    dataset = load_dataset(root, tax)
    truth = load_truth(root)
    if truth is None:
        print(f"{root}: no synthetic ground truth", file=sys.stderr)
        return 2
    note = final_row_note(args.split)
    if note:
        print(note, file=sys.stderr)
    print(
        "| variant | ref AUROC s / p / i | gap to oracle | all-pairs AUROC | ref ECE | epoch best/run | s |"
    )
    print("|---|---|---|---|---|---|---|")
    oracle: list[float] | None = None
    rows: list[dict[str, Any]] = []
    for name in names:
        fields = dict(VARIANTS[name])
        emb = fields.pop("embedding", {})
        max_pairs = fields.pop("max_train_pairs", None)
        share = fields.pop("train_scenes", None)
        data = dataset if share is None else subsample_train_scenes(dataset, share, args.seed)
        cfg = TrainConfig(
            seed=args.seed, epochs=args.epochs, embedding=EmbeddingConfig(**emb), **fields
        )
        res = train(data, tax, cfg, max_train_pairs=max_pairs)
        assert res.splits is not None
        scored = getattr(res.splits, args.split)  # the scenes the run itself used as that split
        ref, _ = scene_graphs(scored, res.spec, cfg.labels, truth, reference_source_only=True)
        rep = report(predict_graphs(res.model, ref), res.thresholds)
        every, _ = scene_graphs(scored, res.spec, cfg.labels)
        rep_all = report(predict_graphs(res.model, every), res.thresholds)
        if oracle is None:
            o = report(predict_graphs(get_model("bayes_oracle"), ref))
            oracle = [float(o[v]["auroc"]) for v in VARIABILITIES]
            print(f"| bayes oracle | {' / '.join(f'{x:.3f}' for x in oracle)} | | | | | |")
        a = [float(rep[v]["auroc"]) for v in VARIABILITIES]

        def fmt(xs: list[float]) -> str:
            return " / ".join(f"{x:.3f}" for x in xs)

        print(
            f"| {name} | {fmt(a)} | {fmt([o - x for o, x in zip(oracle, a, strict=True)])} | "
            f"{fmt([float(rep_all[v]['auroc']) for v in VARIABILITIES])} | "
            f"{fmt([float(rep[v]['ece']) for v in VARIABILITIES])} | "
            f"{res.best_epoch}/{len(res.history)} | {res.seconds:.0f} |",
            flush=True,
        )
        rows.append(
            {
                "variant": name,
                "fields": VARIANTS[name],
                "config": cfg.to_dict(),
                **training_record(cfg),
                "reference_auroc": dict(zip(VARIABILITIES, a, strict=True)),
                "all_pairs_auroc": {v: float(rep_all[v]["auroc"]) for v in VARIABILITIES},
                "reference_ece": {v: float(rep[v]["ece"]) for v in VARIABILITIES},
                "best_epoch": res.best_epoch,
                "epochs_run": len(res.history),
                "seconds": res.seconds,
            }
        )
    if args.json is not None:
        write_json(args, root, rows, oracle)
    return 0


def write_json(
    args: argparse.Namespace, root: Path, rows: list[dict[str, Any]], oracle: list[float] | None
) -> None:
    """The candidates (variants), their figures on the split, and where they were chosen."""
    best = max(rows, key=lambda r: float(np.nanmean(list(r["reference_auroc"].values()))))
    doc = {
        "script": "benchmarks/learning_variants.py",
        "data": str(root),
        "seed": args.seed,
        "epochs": args.epochs,
        "split": args.split,
        "selected_on": "validation",
        "selection": "each run's epoch, calibration and thresholds on validation; the best "
        f"variant (mean reference AUROC) on the {args.split} split",
        "candidates": [r["variant"] for r in rows],
        "best": best["variant"],
        "bayes_oracle_reference_auroc": None
        if oracle is None
        else dict(zip(VARIABILITIES, oracle, strict=True)),
        "rows": rows,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(strict_json(doc), indent=2) + "\n")


if __name__ == "__main__":
    sys.exit(main())
