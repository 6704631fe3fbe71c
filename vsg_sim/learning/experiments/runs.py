"""Training and scoring one configuration (one seed), and the Bayes oracle's row."""

from __future__ import annotations

import random
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import torch

from vsg_sim.data.scene import Dataset
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.learning.dataset import TruthMapping, scene_graphs
from vsg_sim.learning.experiments.plan import ORACLE
from vsg_sim.learning.inference import predict_graphs
from vsg_sim.learning.metrics import Predictions, choose_thresholds, report
from vsg_sim.learning.models import get_model
from vsg_sim.learning.training import TrainConfig, TrainResult, train


@dataclass
class RunOutcome:
    """What one (configuration, seed) run leaves: test reports and, for plots, predictions."""

    report: dict[str, Any]
    reference_report: dict[str, Any] | None
    seconds: float
    epochs_run: int
    best_epoch: int
    train_pairs: int
    tau_m: float
    predictions: Predictions | None = None
    reference_predictions: Predictions | None = None

    def to_json(self) -> dict[str, Any]:
        """The journal form (reports as JSON, prediction arrays exactly)."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        for name in ("predictions", "reference_predictions"):
            d[name] = predictions_to_json(d[name])
        return d

    @staticmethod
    def from_json(d: dict[str, Any]) -> RunOutcome:
        d = dict(d)
        for name in ("predictions", "reference_predictions"):
            d[name] = predictions_from_json(d.get(name))
        return RunOutcome(**d)


def predictions_to_json(p: Predictions | None) -> dict[str, Any] | None:
    """:class:`Predictions` as JSON, every array exactly."""
    from vsg_sim.runtime.journal import array_to_json

    if p is None:
        return None
    return {f.name: array_to_json(getattr(p, f.name)) for f in fields(p)}


def predictions_from_json(d: dict[str, Any] | None) -> Predictions | None:
    from vsg_sim.runtime.journal import array_from_json

    if d is None:
        return None
    return Predictions(**{k: array_from_json(v) for k, v in d.items()})  # type: ignore[arg-type]


def seed_everything(seed: int) -> None:
    """Seed Python, NumPy and torch (training also forks its own seeded torch RNG)."""
    random.seed(seed)
    np.random.seed(seed)  # noqa: NPY002 - seeds any caller code on the legacy global RNG
    torch.manual_seed(seed)


def run_one(
    dataset: Dataset,
    taxonomy: Taxonomy,
    config: TrainConfig,
    truth: TruthMapping | None,
    max_train_pairs: int | None = None,
    keep_predictions: bool = False,
) -> tuple[RunOutcome, TrainResult]:
    """Train ``config`` and score it on the test split (all pairs; reference pairs if ``truth``)."""
    seed_everything(config.seed)
    res = train(dataset, taxonomy, config, max_train_pairs=max_train_pairs)
    assert res.splits is not None
    if not res.splits.test:
        raise ValueError("the data set has no test scenes (3RScan type 'test') to score on")
    graphs, _ = scene_graphs(res.splits.test, res.spec, config.labels)
    preds = predict_graphs(res.model, graphs)
    ref_preds = None
    ref_rep = None
    if truth is not None:
        ref = reference_graphs(res, truth, "test")
        if ref:
            ref_preds = predict_graphs(res.model, ref)
            ref_rep = report(ref_preds, res.thresholds)
    outcome = RunOutcome(
        report=report(preds, res.thresholds),
        reference_report=ref_rep,
        seconds=res.seconds,
        epochs_run=len(res.history),
        best_epoch=res.best_epoch,
        train_pairs=res.num_train_pairs,
        tau_m=float(res.spec.tau_m),
        predictions=preds if keep_predictions else None,
        reference_predictions=ref_preds if keep_predictions else None,
    )
    return outcome, res


def reference_graphs(res: TrainResult, truth: TruthMapping, split: str) -> list[Any]:
    assert res.splits is not None
    scenes = getattr(res.splits, split)
    graphs, _ = scene_graphs(scenes, res.spec, res.config.labels, truth, reference_source_only=True)
    return [g for g in graphs if "p_true" in g]


def oracle_outcome(res: TrainResult, truth: TruthMapping) -> RunOutcome | None:
    """The Bayes oracle on the test reference -> rescan pairs of ``res``'s splits, with its
    thresholds chosen on the validation reference pairs (``None`` if no pair has the truth)."""
    test = reference_graphs(res, truth, "test")
    if not test:
        return None
    oracle = get_model(ORACLE)
    val = reference_graphs(res, truth, "validation")
    thresholds = choose_thresholds(predict_graphs(oracle, val)) if val else (0.5, 0.5, 0.5)
    preds = predict_graphs(oracle, test)
    rep = report(preds, thresholds)
    return RunOutcome(
        report=rep,
        reference_report=rep,
        seconds=0.0,
        epochs_run=0,
        best_epoch=0,
        train_pairs=0,
        tau_m=float(res.spec.tau_m),
        predictions=preds,
        reference_predictions=preds,
    )
