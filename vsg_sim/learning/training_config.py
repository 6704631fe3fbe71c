"""The configuration of a training run: :class:`TrainConfig`, one source of its defaults.

Saved in every checkpoint (:meth:`TrainConfig.to_dict`) and read back from it; the command
lines build their flags from it. :mod:`vsg_sim.learning.training` runs it and re-exports every
name of this module.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

from vsg_sim.data.labels import LabelConfig
from vsg_sim.data.perception import perception_config
from vsg_sim.learning.dataset import TrainingError
from vsg_sim.learning.embedding import EmbeddingConfig
from vsg_sim.learning.models import model_class
from vsg_sim.suggestions import suggest

PosWeight = Literal["inverse", "sqrt", "none"]
POS_WEIGHTS: tuple[PosWeight, ...] = ("inverse", "sqrt", "none")
Sampling = Literal["uniform", "positives"]
SAMPLINGS: tuple[Sampling, ...] = ("uniform", "positives")
Calibration = Literal["platt", "none"]
CALIBRATIONS: tuple[Calibration, ...] = ("platt", "none")
FutureWeight = Literal["pair", "future"]
FUTURE_WEIGHTS: tuple[FutureWeight, ...] = ("pair", "future")
PairSet = Literal["all", "reference"]
PAIR_SETS: tuple[PairSet, ...] = ("all", "reference")

#: Fields :meth:`TrainConfig.to_dict` leaves out at these values (added after checkpoints
#: had been written: a default configuration keeps its recorded form).
_OMITTED_DEFAULTS: dict[str, Any] = {"perception": "none", "perception_seed": 0}


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run depends on (saved in the checkpoint).

    Attributes:
        model: registry name (:func:`vsg_sim.learning.models.model_names`).
        model_kwargs: hyper-parameters passed to the model constructor (the input sizes come
            from the fitted embedding).
        embedding: node / edge embedding options.
        labels: how change labels are derived.
        epochs: maximum number of epochs.
        batch_size: graphs (scan pairs) per step.
        lr, weight_decay: Adam settings.
        gamma: focal-loss focusing parameter (0 = cross-entropy; the paper uses 0.5).
        pos_weight: positive-class weights from the training split: ``"sqrt"`` (default, the
            square root of n_neg / n_pos), ``"inverse"`` (n_neg / n_pos, the paper; with 2 %
            removals that is a weight of ~45, which overfit the label noise) or ``"none"``.
        sampling: ``"uniform"`` shuffling, or ``"positives"`` importance sampling of pairs with
            probability proportional to 1 + their number of positive labels.
        patience: epochs without a better validation mean AUROC before stopping.
        validation_fraction: if the data has no validation scenes, this share of the training
            scenes (seeded, scene level) is held out instead.
        seed: drives initialisation, dropout, shuffling, the fallback split and the
            ``max_train_pairs`` subset.
        calibration: ``"platt"`` (default): after training, a Platt map per variability is
            fitted on the validation split (:mod:`vsg_sim.learning.calibration`; rankings unchanged,
            probabilities calibrated); ``"none"``: raw sigmoid outputs. Non-trainable models
            (class prior, oracle) are never recalibrated.
        futures: labels per training reference -> rescan pair: 1 is the written rescan only;
            K > 1 adds K - 1 further outcomes drawn from the synthetic generator's change
            process (:mod:`vsg_sim.learning.sampled_outcomes`; needs ``train(futures=...)``). Pairs with
            a rescan as source, validation and test keep their one realised outcome.
        future_weight: ``"pair"`` (default): the K futures of a pair share its weight (1/K
            each; the loss sees the pair's average label, batches hold ``batch_size`` pairs);
            ``"future"``: every future counts as a pair of its own. Validation reference pairs
            get the same K futures, each counted (early stopping and calibration see them).
        pairs: ``"all"`` (default) ordered scan pairs of the training scenes, or only the
            ``"reference"`` -> rescan pairs (the pairs futures exist for).
        perception: a level of :data:`vsg_sim.data.perception.PERCEPTION_LEVELS`: ``"none"``
            (default) trains on the annotated graphs; another level trains and validates on
            PERCEIVED reference graphs with the TRUE labels of the detected objects
            (:mod:`vsg_sim.learning.perceived_training`: a fresh perceived copy of every
            training reference per epoch, one fixed copy of the validation references).
        perception_seed: seeds the perception noise (with the epoch and the scene id).

    :meth:`to_dict` leaves out ``perception`` / ``perception_seed`` where they have their
    defaults, so a default run's recorded configuration (and the fingerprint of its
    progress file) is the one written before these fields existed.
    """

    model: str = "deltavsg"
    model_kwargs: Mapping[str, Any] = field(default_factory=dict)
    embedding: EmbeddingConfig = field(default_factory=EmbeddingConfig)
    labels: LabelConfig = field(default_factory=LabelConfig)
    epochs: int = 30
    batch_size: int = 16
    lr: float = 3e-3
    weight_decay: float = 0.0
    gamma: float = 0.5
    pos_weight: PosWeight = "sqrt"
    sampling: Sampling = "uniform"
    patience: int = 6
    validation_fraction: float = 0.15
    seed: int = 0
    calibration: Calibration = "platt"
    futures: int = 1
    future_weight: FutureWeight = "pair"
    pairs: PairSet = "all"
    perception: str = "none"
    perception_seed: int = 0

    def __post_init__(self) -> None:
        model_class(self.model)  # raises with suggestions
        for name in ("epochs", "batch_size", "patience", "futures"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise TrainingError(f"TrainConfig.{name} must be a positive integer, got {v!r}")
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise TrainingError(f"TrainConfig.lr must be > 0, got {self.lr!r}")
        if not (math.isfinite(self.weight_decay) and self.weight_decay >= 0):
            raise TrainingError(f"TrainConfig.weight_decay must be >= 0, got {self.weight_decay!r}")
        if not (math.isfinite(self.gamma) and self.gamma >= 0):
            raise TrainingError(f"TrainConfig.gamma must be >= 0, got {self.gamma!r}")
        if self.pos_weight not in POS_WEIGHTS:
            raise TrainingError(suggest(str(self.pos_weight), list(POS_WEIGHTS), "pos_weight"))
        if self.sampling not in SAMPLINGS:
            raise TrainingError(suggest(str(self.sampling), list(SAMPLINGS), "sampling"))
        if self.future_weight not in FUTURE_WEIGHTS:
            raise TrainingError(
                suggest(str(self.future_weight), list(FUTURE_WEIGHTS), "future_weight")
            )
        if self.pairs not in PAIR_SETS:
            raise TrainingError(suggest(str(self.pairs), list(PAIR_SETS), "pairs"))
        if self.calibration not in CALIBRATIONS:
            raise TrainingError(suggest(str(self.calibration), list(CALIBRATIONS), "calibration"))
        if not 0.0 < self.validation_fraction < 1.0:
            raise TrainingError(
                f"TrainConfig.validation_fraction must lie in (0, 1), got {self.validation_fraction}"
            )
        try:
            perception_config(self.perception, "TrainConfig.perception")
        except ValueError as exc:
            raise TrainingError(str(exc)) from None
        seed = self.perception_seed
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise TrainingError(
                f"TrainConfig.perception_seed must be an integer >= 0, got {seed!r}"
            )
        if not isinstance(self.embedding, EmbeddingConfig):
            raise TrainingError("TrainConfig.embedding must be an EmbeddingConfig")
        if not isinstance(self.labels, LabelConfig):
            raise TrainingError("TrainConfig.labels must be a LabelConfig")
        object.__setattr__(self, "model_kwargs", dict(self.model_kwargs))

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["model_kwargs"] = dict(self.model_kwargs)
        for name, default in _OMITTED_DEFAULTS.items():
            if d[name] == default:
                del d[name]  # a default run records what it recorded before the field
        return d

    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> TrainConfig:
        d = dict(d)
        known = {f.name for f in dataclasses.fields(TrainConfig)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise TrainingError(f"unknown TrainConfig fields {unknown}")
        if "embedding" in d:
            d["embedding"] = EmbeddingConfig(**d["embedding"])
        if "labels" in d:
            d["labels"] = LabelConfig(**d["labels"])
        return TrainConfig(**d)
