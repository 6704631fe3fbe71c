"""Evaluation of a checkpoint on a data set split (what ``python -m vsg_sim.evaluate`` prints).

Per variability, the metrics of :mod:`vsg_sim.learning.metrics` at 0.5 and at the checkpoint's
validation-chosen thresholds, and the overall micro accuracy / recall, on ALL ordered scan pairs
of the split. Beside the model it evaluates the class-frequency prior fitted on the same
training split. On synthetic data (a ground-truth sidecar present) it also evaluates the model,
the prior and the Bayes oracle on the split's reference -> rescan pairs, the only pairs the
generator's true probabilities describe, and reports the gap ``oracle - model``; there, beside
the realised-label metrics, the EXPECTED metrics against the true probabilities
(:mod:`vsg_sim.learning.expected`) of the model, the fitted class prior and the reference
predictors of :mod:`vsg_sim.learning.oracles` (ideal class prior, activity-blind oracle, Bayes
oracle), the within-class sensitivity (class weighting x inclusion threshold), and paired
scene-bootstrap BCa intervals of model - class prior (method, unit and scene count recorded).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from vsg_sim.data.scene import Dataset, Split
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.learning.checkpoint import Checkpoint
from vsg_sim.learning.dataset import TruthMapping, make_splits, scene_graphs
from vsg_sim.learning.expected import ExpectedConfig, TruthRows
from vsg_sim.learning.expected_section import expected_section, format_expected
from vsg_sim.learning.inference import predict_graphs
from vsg_sim.learning.metrics import format_report, gap, report
from vsg_sim.learning.models import get_model
from vsg_sim.learning.oracles import (
    ScenePredictions,
    blind_oracle_scenes,
    ideal_prior_scenes,
    scores_on_graphs,
)


def load_truth(root: Path) -> TruthMapping | None:
    """The synthetic generator's true probabilities for ``root``, or ``None`` if it has none
    (real 3RScan data, or a folder without ``synthetic_ground_truth.json``)."""
    from vsg_sim.synth import GROUND_TRUTH_FILE, load_ground_truth

    if not (Path(root) / GROUND_TRUTH_FILE).is_file():
        return None
    return truth_mapping(load_ground_truth(root))


def synthetic_references(
    root: Path, dataset: Dataset, taxonomy: Taxonomy
) -> dict[str, ScenePredictions]:
    """The ideal class prior and the activity-blind oracle of the synthetic set at ``root``
    (:mod:`vsg_sim.learning.oracles`; replaying the generator takes a few seconds)."""
    from vsg_sim.synth import load_ground_truth

    truth = load_ground_truth(root)
    return {
        "ideal_class_prior": ideal_prior_scenes(dataset, truth),
        "activity_blind_oracle": blind_oracle_scenes(root, taxonomy),
    }


def truth_mapping(truth: Iterable[Any]) -> TruthMapping:
    """``{(reference id, rescan id): (instance ids, (N, 3) probabilities)}`` from a
    :class:`vsg_sim.synth.GeneratorTruth` (an iterable of ``PairTruth``)."""
    return {
        (str(p.reference_id), str(p.rescan_id)): (p.instance_ids, p.probabilities) for p in truth
    }


def evaluate_checkpoint(
    ck: Checkpoint,
    dataset: Dataset,
    split: Split = "test",
    truth: TruthMapping | None = None,
    with_prior: bool = True,
    references: Mapping[str, ScenePredictions] | None = None,
    expected: ExpectedConfig | None = None,
) -> dict[str, Any]:
    """Metrics of ``ck`` (and the class prior, and on synthetic data the oracle) on ``split``.

    The splits are re-derived exactly as in training (3RScan ``type``; the seeded hold-out if
    the data has no validation scenes), so the prior is fitted on the same training scenes.
    With ``truth``, ``expected`` (default :class:`ExpectedConfig`) sets the expected metrics of
    the reference pairs; ``references`` adds named per-scene predictors to them (e.g.
    ``ideal_class_prior``, ``activity_blind_oracle`` from :mod:`vsg_sim.learning.oracles`).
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
        ref_graphs, ref_keys = scene_graphs(
            scenes, ck.spec, cfg.labels, truth, reference_source_only=True
        )
        kept = [k for k, g in enumerate(ref_graphs) if "p_true" in g]
        ref_graphs = [ref_graphs[k] for k in kept]
        ref_keys = [ref_keys[k] for k in kept]
        if ref_graphs:
            oracle = get_model("bayes_oracle")
            model_preds = predict_graphs(ck.model, ref_graphs)
            sub = {
                ck.model.name: report(model_preds, ck.thresholds),
                "bayes_oracle": report(predict_graphs(oracle, ref_graphs)),
            }
            scores = {ck.model.name: model_preds.prob}
            if prior is not None:
                prior_preds = predict_graphs(prior, ref_graphs)
                sub["class_prior"] = report(prior_preds)
                scores["class_prior"] = prior_preds.prob
            rows = TruthRows.from_graphs(ref_graphs, [k.scene_id for k in ref_keys])
            for name, per_scene in (references or {}).items():
                scores[name] = scores_on_graphs(ref_graphs, ref_keys, per_scene)
            scores["bayes_oracle"] = rows.p_true
            pairs = [(ck.model.name, "class_prior")] if "class_prior" in scores else []
            out["reference_pairs"] = {
                "pairs": len(ref_graphs),
                "reports": sub,
                "gap_to_oracle": gap(sub[ck.model.name], sub["bayes_oracle"]),
                "expected": expected_section(scores, rows, expected, pairs),
            }
    return out


def clean_json(obj: Any) -> Any:
    """NaN -> None for strict JSON."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: clean_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [clean_json(v) for v in obj]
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
        if "expected" in ref:
            lines.append("\n" + format_expected(ref["expected"]))
    return "\n".join(lines)
