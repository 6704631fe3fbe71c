"""``python -m vsg_sim.evaluate``: metrics of a checkpoint on a data set's test split.

::

    python -m vsg_sim.evaluate --checkpoint C [--data DIR] [--split test] [--json]

Reports, per variability, the metrics of :mod:`vsg_sim.evaluation` at 0.5 and at the
checkpoint's validation-chosen thresholds, and the overall micro accuracy / recall, on ALL
ordered scan pairs of the split. Beside the model it evaluates the class-frequency prior fitted
on the same training split (``--no-prior`` skips it). On synthetic data (a ground-truth sidecar
present) it also evaluates the model, the prior and the Bayes oracle on the split's
reference -> rescan pairs, the only pairs the generator's true probabilities describe, and
reports the gap ``oracle - model``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import torch

from vsg_sim.cli import run_command
from vsg_sim.evaluation import format_report, gap, predict_graphs, report
from vsg_sim.models import get_model
from vsg_sim.scene import Dataset, Split
from vsg_sim.training import Checkpoint, GroundTruth, load_checkpoint, make_splits, scene_graphs


def load_truth(root: Path) -> GroundTruth | None:
    """The synthetic generator's true probabilities for ``root``, or ``None`` if it has none
    (real 3RScan data, or a folder without ``synthetic_ground_truth.json``)."""
    from vsg_sim.synth import GROUND_TRUTH_FILE, load_ground_truth

    if not (Path(root) / GROUND_TRUTH_FILE).is_file():
        return None
    return truth_mapping(load_ground_truth(root))


def truth_mapping(truth: Iterable[Any]) -> GroundTruth:
    """``{(reference id, rescan id): (instance ids, (N, 3) probabilities)}`` from a
    :class:`vsg_sim.synth.GroundTruth` (an iterable of ``PairTruth``)."""
    return {
        (str(p.reference_id), str(p.rescan_id)): (p.instance_ids, p.probabilities) for p in truth
    }


def evaluate_checkpoint(
    ck: Checkpoint,
    dataset: Dataset,
    split: Split = "test",
    truth: GroundTruth | None = None,
    with_prior: bool = True,
) -> dict[str, Any]:
    """Metrics of ``ck`` (and the class prior, and on synthetic data the oracle) on ``split``.

    The splits are re-derived exactly as in training (3RScan ``type``; the seeded hold-out if
    the data has no validation scenes), so the prior is fitted on the same training scenes.
    """
    cfg = ck.config
    splits = make_splits(dataset, cfg.validation_fraction, cfg.seed)
    scenes = getattr(splits, split)
    if not scenes:
        raise ValueError(f"the data set has no {split!r} scenes to evaluate on")
    graphs, _ = scene_graphs(scenes, ck.spec, cfg.labels)
    out: dict[str, Any] = {
        "split": split,
        "scenes": len(scenes),
        "pairs": len(graphs),
        "model": ck.model.name,
        "thresholds": list(ck.thresholds),
        "all_pairs": {ck.model.name: report(predict_graphs(ck.model, graphs), ck.thresholds)},
    }
    prior = None
    if with_prior and ck.model.name != "class_prior":
        train_graphs, _ = scene_graphs(splits.train, ck.spec, cfg.labels)
        prior = get_model("class_prior", num_classes=ck.spec.num_groups)
        prior.fit_statistics(train_graphs)
        out["all_pairs"]["class_prior"] = report(predict_graphs(prior, graphs))
    if truth is not None:
        ref_graphs, _ = scene_graphs(scenes, ck.spec, cfg.labels, truth, reference_source_only=True)
        ref_graphs = [g for g in ref_graphs if "p_true" in g]
        if ref_graphs:
            oracle = get_model("bayes_oracle")
            sub = {
                ck.model.name: report(predict_graphs(ck.model, ref_graphs), ck.thresholds),
                "bayes_oracle": report(predict_graphs(oracle, ref_graphs)),
            }
            if prior is not None:
                sub["class_prior"] = report(predict_graphs(prior, ref_graphs))
            out["reference_pairs"] = {
                "pairs": len(ref_graphs),
                "reports": sub,
                "gap_to_oracle": gap(sub[ck.model.name], sub["bayes_oracle"]),
            }
    return out


def _clean(obj: Any) -> Any:
    """NaN -> None for strict JSON."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    return obj


def format_evaluation(res: dict[str, Any]) -> str:
    lines = [f"{res['split']} split: {res['scenes']} scenes, {res['pairs']} ordered scan pairs"]
    for name, rep in res["all_pairs"].items():
        lines.append(format_report(rep, f"\n[{name}] all pairs"))
    ref = res.get("reference_pairs")
    if ref:
        lines.append(f"\nreference -> rescan pairs ({ref['pairs']}), where the oracle is defined:")
        for name, rep in ref["reports"].items():
            lines.append(format_report(rep, f"\n[{name}]"))
        g = ref["gap_to_oracle"]
        lines.append(
            "\nAUROC gap to the oracle: "
            + ", ".join(f"{v} {g[v]['auroc']:+.3f}" for v in ("state", "position", "instance"))
        )
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m vsg_sim.evaluate", description=__doc__.split("\n")[0]
    )
    p.add_argument("--checkpoint", type=Path, required=True)
    p.add_argument("--data", type=Path, default=None, help="data set root (default: synthetic)")
    p.add_argument("--split", default="test", choices=("train", "validation", "test"))
    p.add_argument("--no-prior", action="store_true", help="skip the class-prior baseline")
    p.add_argument("--json", action="store_true", help="print JSON")
    return p


def run(args: argparse.Namespace) -> int:
    from vsg_sim.rscan import load_dataset
    from vsg_sim.taxonomy import default_taxonomy
    from vsg_sim.train import resolve_data_root

    torch.set_num_threads(2)
    taxonomy = default_taxonomy()
    ck = load_checkpoint(args.checkpoint, taxonomy=taxonomy)
    root = resolve_data_root(args.data)
    dataset = load_dataset(root, taxonomy)
    res = evaluate_checkpoint(ck, dataset, args.split, load_truth(root), not args.no_prior)
    res["checkpoint"] = str(args.checkpoint)
    res["data"] = str(root)
    print(json.dumps(_clean(res), indent=2) if args.json else format_evaluation(res))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return run_command(run, build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
