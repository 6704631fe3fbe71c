"""``python -m vsg_sim.evaluate``: metrics of a checkpoint on a data set's test split.

::

    python -m vsg_sim.evaluate --checkpoint C [--data DIR] [--split test] [--json]

It evaluates ONE checkpoint, chosen elsewhere, so its default split stays test (the final row
of a checkpoint whose setting was chosen on validation); it prints a note that the test split
is for the final row only, and ``--split validation`` is the split to compare checkpoints on.
``--json`` records ``split``, ``selected_on`` (the checkpoint's epoch, calibration and
thresholds: validation) and the checkpoint's own record (:mod:`vsg_sim.learning.selection`).

Reports, per variability, the metrics of :mod:`vsg_sim.learning.metrics` at 0.5 and at the
checkpoint's validation-chosen thresholds, and the overall micro accuracy / recall, on ALL
ordered scan pairs of the split. Beside the model it evaluates the class-frequency prior fitted
on the same training split (``--no-prior`` skips it). On synthetic data (a ground-truth sidecar
present) it also evaluates the model, the prior and the Bayes oracle on the split's
reference -> rescan pairs, the only pairs the generator's true probabilities describe, and
reports the gap ``oracle - model``, and there the expected metrics against the true
probabilities (pooled and within-class AUROC, log-loss, Brier; Monte Carlo with ``--draws``
seeded draws) of the model, the class prior, the ideal class prior, the activity-blind oracle
and the oracle, with paired scene-bootstrap intervals of model - class prior.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import torch

from vsg_sim.cli.common import run_command
from vsg_sim.learning.checkpoint import load_checkpoint
from vsg_sim.learning.evaluation import (
    clean_json,
    evaluate_checkpoint,
    format_evaluation,
    load_truth,
    synthetic_references,
)
from vsg_sim.learning.expected import ExpectedConfig
from vsg_sim.learning.selection import checkpoint_record, final_row_note


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m vsg_sim.evaluate", description=__doc__.split("\n")[0]
    )
    p.add_argument("--checkpoint", type=Path, required=True)
    p.add_argument("--data", type=Path, default=None, help="data set root (default: synthetic)")
    p.add_argument(
        "--split",
        default="test",
        choices=("train", "validation", "test"),
        help="split evaluated (test: the final row only; compare checkpoints on validation)",
    )
    p.add_argument("--no-prior", action="store_true", help="skip the class-prior baseline")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument(
        "--draws",
        type=int,
        default=ExpectedConfig.draws,
        help=f"outcome draws of the expected metrics on synthetic data ({ExpectedConfig.draws})",
    )
    p.add_argument(
        "--bootstrap",
        type=int,
        default=ExpectedConfig.bootstrap,
        help=f"scene-bootstrap replicates of the differences ({ExpectedConfig.bootstrap})",
    )
    p.add_argument("--expected-seed", type=int, default=0, help="seed of draws and bootstrap (0)")
    return p


def run(args: argparse.Namespace) -> int:
    from vsg_sim.data.reader import load_dataset
    from vsg_sim.data.taxonomy import default_taxonomy
    from vsg_sim.synth import resolve_data_root

    torch.set_num_threads(2)
    taxonomy = default_taxonomy()
    ck = load_checkpoint(args.checkpoint, taxonomy=taxonomy)
    root = resolve_data_root(args.data)
    dataset = load_dataset(root, taxonomy)
    expected = ExpectedConfig(draws=args.draws, bootstrap=args.bootstrap, seed=args.expected_seed)
    truth = load_truth(root)
    references = synthetic_references(root, dataset, taxonomy) if truth is not None else None
    res = evaluate_checkpoint(
        ck, dataset, args.split, truth, not args.no_prior, references, expected
    )
    res["checkpoint"] = str(args.checkpoint)
    res["data"] = str(root)
    record = checkpoint_record(ck.metadata, args.checkpoint)
    res["selected_on"] = record["selected_on"]
    res["checkpoint_selection"] = record
    note = final_row_note(args.split)
    if note:
        print(note, file=sys.stderr, flush=True)
    print(json.dumps(clean_json(res), indent=2) if args.json else format_evaluation(res))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return run_command(run, build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
