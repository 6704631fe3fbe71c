"""Learning: scene graphs -> per-object change probabilities (a Variable Scene Graph).

Embedding (:mod:`~vsg_sim.learning.embedding`), DeltaVSG and the baselines
(:mod:`~vsg_sim.learning.models`), training data (:mod:`~vsg_sim.learning.dataset`), training
(:mod:`~vsg_sim.learning.training`), training on futures (:mod:`~vsg_sim.learning.sampled_outcomes`),
Platt calibration, checkpoints, metrics, expected metrics against the generator's true
probabilities with paired scene bootstraps (:mod:`~vsg_sim.learning.expected`, on the batched
AUROC of :mod:`~vsg_sim.learning.concordance`), the reference predictors of synthetic data
(:mod:`~vsg_sim.learning.oracles`), evaluation, prediction, and the experiments: the paper's
tables and the studies (:mod:`~vsg_sim.learning.experiments`).

>>> from vsg_sim.learning import Predictor
>>> vsg = Predictor.from_checkpoint().predict(scan)   # the shipped model
>>> vsg.probabilities                                 # (N, 3): state, position, instance
"""

from __future__ import annotations

from vsg_sim.learning.checkpoint import (
    Checkpoint,
    CheckpointError,
    load_checkpoint,
    save_checkpoint,
)
from vsg_sim.learning.dataset import Splits, TrainingError, TruthMapping, make_splits, scene_graphs
from vsg_sim.learning.embedding import EmbeddingConfig, EmbeddingSpec, fit_embedding, scan_graph
from vsg_sim.learning.evaluation import evaluate_checkpoint, load_truth
from vsg_sim.learning.expected import ExpectedConfig, TruthRows, expected_report
from vsg_sim.learning.inference import PredictionError, predict_graphs, predict_logits
from vsg_sim.learning.metrics import Predictions, report
from vsg_sim.learning.models import ChangeModel, get_model, model_names
from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT, Predictor, VariableSceneGraph
from vsg_sim.learning.sampled_outcomes import load_sampled_outcomes
from vsg_sim.learning.training import TrainConfig, TrainResult, train

__all__ = [
    "DEFAULT_CHECKPOINT",
    "ChangeModel",
    "Checkpoint",
    "CheckpointError",
    "EmbeddingConfig",
    "EmbeddingSpec",
    "ExpectedConfig",
    "PredictionError",
    "Predictions",
    "Predictor",
    "Splits",
    "TrainConfig",
    "TrainResult",
    "TrainingError",
    "TruthMapping",
    "TruthRows",
    "VariableSceneGraph",
    "evaluate_checkpoint",
    "expected_report",
    "fit_embedding",
    "get_model",
    "load_checkpoint",
    "load_sampled_outcomes",
    "load_truth",
    "make_splits",
    "model_names",
    "predict_graphs",
    "predict_logits",
    "report",
    "save_checkpoint",
    "scan_graph",
    "scene_graphs",
    "train",
]
