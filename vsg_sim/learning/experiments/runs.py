"""Training and scoring one configuration (one seed), and the Bayes oracle's row.

A run is scored on one split (the paper's tables: test) and carries, beside its metrics, a
95% scene-bootstrap interval of its AUROC per variability (:func:`auroc_intervals`: scenes
resampled with replacement, every entry of a drawn scene counted as often as the scene was
drawn, percentile interval; seeded, so every model of a run gets the same draws).
"""

from __future__ import annotations

import random
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import torch

from vsg_sim.data.scene import Dataset
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.learning.concordance import rank_index
from vsg_sim.learning.dataset import PairKey, TruthMapping, scene_graphs
from vsg_sim.learning.embedding import VARIABILITIES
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
    #: variability -> the 95% scene-bootstrap interval of the AUROC (all pairs; ``None``:
    #: not computed, e.g. a journal of an earlier version)
    auroc_ci95: dict[str, list[float | None]] | None = None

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


#: Scene-bootstrap replicates of :func:`auroc_intervals` and their seed.
BOOTSTRAP_REPLICATES = 1000
BOOTSTRAP_SEED = 0


def auroc_intervals(
    preds: Predictions,
    keys: list[PairKey],
    replicates: int = BOOTSTRAP_REPLICATES,
    seed: int = BOOTSTRAP_SEED,
) -> dict[str, list[float | None]]:
    """Per variability: the 95% percentile interval of the AUROC of ``preds`` over scene
    bootstrap replicates (``keys[g]`` is the pair of graph ``g``; ``preds.graph`` maps every
    row to its graph). ``[None, None]`` where it is undefined (one scene, or no replicate
    with both outcomes)."""
    if preds.graph is None:
        raise ValueError("auroc_intervals needs predictions with graph indices")
    scene_names = sorted({k.scene_id for k in keys})
    index = {name: i for i, name in enumerate(scene_names)}
    graph_scene = np.array([index[k.scene_id] for k in keys], dtype=np.int64)
    rng = np.random.default_rng(seed)
    n = len(scene_names)
    mult = rng.multinomial(n, np.full(n, 1.0 / n), replicates).astype(np.float64) if n else None
    out: dict[str, list[float | None]] = {}
    for k, var in enumerate(VARIABILITIES):
        m = preds.mask[:, k]
        if mult is None or n < 2 or not m.any():
            out[var] = [None, None]
            continue
        y = preds.y[m, k].astype(np.float64)
        vals = _bootstrap_auroc(preds.prob[m, k], y, graph_scene[preds.graph[m]], n, mult)
        vals = vals[np.isfinite(vals)]
        out[var] = (
            [float(np.percentile(vals, 2.5)), float(np.percentile(vals, 97.5))]
            if vals.size
            else [None, None]
        )
    return out


def _bootstrap_auroc(
    scores: np.ndarray, y: np.ndarray, scenes: np.ndarray, n: int, mult: np.ndarray
) -> np.ndarray:
    """(R,) AUROC of every replicate of scene multiplicities ``mult`` (R, n). A pair of a
    positive of scene a and a negative of scene b counts ``mult[a] * mult[b]`` times, so the
    (n, n) concordance between scenes, computed once over the tie groups of the scores, gives
    every replicate: ``U = w C w``, with the positive and negative weights ``w @ pos``."""
    ranks = rank_index(scores)  # tie groups sorted by score
    groups = ranks.onehot.shape[1]
    flat = ranks.onehot.indices * n + scenes  # (group, scene) of every entry
    pos = np.bincount(flat, weights=y, minlength=groups * n).reshape(groups, n)
    neg = np.bincount(flat, weights=1.0 - y, minlength=groups * n).reshape(groups, n)
    below = np.cumsum(neg, axis=0) - neg  # negatives of each scene strictly below the group
    concordant = pos.T @ (below + 0.5 * neg)  # (n, n): positives of a over negatives of b
    u = np.einsum("ra,ab,rb->r", mult, concordant, mult)
    den = (mult @ pos.sum(0)) * (mult @ neg.sum(0))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, u / np.where(den > 0, den, 1.0), np.nan)


def run_one(
    dataset: Dataset,
    taxonomy: Taxonomy,
    config: TrainConfig,
    truth: TruthMapping | None,
    max_train_pairs: int | None = None,
    keep_predictions: bool = False,
    split: str = "test",
) -> tuple[RunOutcome, TrainResult]:
    """Train ``config`` and score it on ``split`` (all pairs; reference pairs if ``truth``)."""
    seed_everything(config.seed)
    res = train(dataset, taxonomy, config, max_train_pairs=max_train_pairs)
    assert res.splits is not None
    scored = getattr(res.splits, split)
    if not scored:
        raise ValueError(f"the data set has no {split} scenes (3RScan type {split!r}) to score on")
    graphs, keys = scene_graphs(scored, res.spec, config.labels)
    preds = predict_graphs(res.model, graphs)
    ref_preds = None
    ref_rep = None
    if truth is not None:
        ref = reference_graphs(res, truth, split)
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
        auroc_ci95=auroc_intervals(preds, keys),
    )
    return outcome, res


def reference_graphs(res: TrainResult, truth: TruthMapping, split: str) -> list[Any]:
    assert res.splits is not None
    scenes = getattr(res.splits, split)
    graphs, _ = scene_graphs(scenes, res.spec, res.config.labels, truth, reference_source_only=True)
    return [g for g in graphs if "p_true" in g]


def oracle_outcome(res: TrainResult, truth: TruthMapping, split: str = "test") -> RunOutcome | None:
    """The Bayes oracle on the ``split`` reference -> rescan pairs of ``res``'s splits, with its
    thresholds chosen on the validation reference pairs (``None`` if no pair has the truth)."""
    test = reference_graphs(res, truth, split)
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
