"""Checkpoints: a trained model with everything needed to use it (``torch.save`` of plain data).

A checkpoint stores the weights, calibration, training configuration, fitted embedding,
taxonomy digest, feature layout and validation thresholds. It is read with
``weights_only=True`` (no code is unpickled) and checked on load: every weight finite, the
calibration slopes positive (a slope <= 0 would invert or erase every ranking), the thresholds
probabilities, and the taxonomy (by default the project's) and feature layout those it was
trained with.
"""

from __future__ import annotations

import dataclasses
import io
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from vsg_sim.data.fileio import atomic_write_bytes, first_lines
from vsg_sim.data.taxonomy import Taxonomy, default_taxonomy
from vsg_sim.learning.calibration import identity_calibration
from vsg_sim.learning.embedding import VARIABILITIES, EmbeddingSpec, FeatureLayout
from vsg_sim.learning.models import ChangeModel, ModelError, model_class
from vsg_sim.learning.training import TrainConfig, TrainResult

#: Format tag of checkpoints written by :func:`save_checkpoint`.
CHECKPOINT_FORMAT = "vsg_sim.checkpoint/1"


class CheckpointError(ValueError):
    """A checkpoint file is unreadable, truncated, or does not fit the data."""


@dataclass
class Checkpoint:
    """A loaded checkpoint: the model (eval mode), its embedding and what it was trained with."""

    model: ChangeModel
    spec: EmbeddingSpec
    config: TrainConfig
    taxonomy_digest: str
    thresholds: tuple[float, float, float]
    metadata: dict[str, Any]

    @property
    def layout(self) -> FeatureLayout:
        return self.spec.layout


def checkpoint_dict(
    result: TrainResult, metadata: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """The plain dict :func:`save_checkpoint` writes (tensors and built-in types only)."""
    return {
        "format": CHECKPOINT_FORMAT,
        "model": result.config.model,
        "hparams": dict(result.model.hparams),
        "state_dict": {k: v.detach().cpu() for k, v in result.model.state_dict().items()},
        "config": result.config.to_dict(),
        "embedding": result.spec.to_dict(),
        "layout": result.spec.layout.to_dict(),
        "taxonomy_digest": result.taxonomy_digest,
        "thresholds": [float(t) for t in result.thresholds],
        "metadata": {
            "best_epoch": result.best_epoch,
            "history": result.history,
            "pos_weight": result.pos_weight,
            "seconds": result.seconds,
            "num_train_pairs": result.num_train_pairs,
            "torch": str(torch.__version__),
            **(dict(metadata) if metadata else {}),
        },
    }


def save_checkpoint(
    path: Path | str, result: TrainResult, metadata: Mapping[str, Any] | None = None
) -> Path:
    """Write ``result`` atomically with ``torch.save``; returns the path."""
    buf = io.BytesIO()
    torch.save(checkpoint_dict(result, metadata), buf)
    path = Path(path)
    atomic_write_bytes(path, buf.getvalue())
    return path


def load_checkpoint(
    path: Path | str,
    taxonomy: Taxonomy | None = None,
    layout: FeatureLayout | None = None,
) -> Checkpoint:
    """Load a checkpoint (``weights_only``: no code is unpickled) and rebuild the model.

    Args:
        taxonomy: the taxonomy of the data it will be used on; must be the one the checkpoint
            was trained with (default: the project's :func:`default_taxonomy`, what every
            loader reads data with unless told otherwise).
        layout: if given, must equal the checkpoint's feature layout.

    Raises:
        CheckpointError: missing / truncated / foreign file, non-finite weights, a calibration
            slope <= 0, thresholds outside [0, 1], or a taxonomy or layout mismatch.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: checkpoint file not found")
    try:
        raw = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises RuntimeError, EOFError, UnpicklingError, ...
        size = os.path.getsize(path)
        raise CheckpointError(
            f"{path}: cannot read checkpoint ({size} bytes; truncated or not a vsg_sim "
            f"checkpoint): {type(exc).__name__}: {first_lines(exc, 1)}"
        ) from exc
    if not isinstance(raw, dict) or raw.get("format") != CHECKPOINT_FORMAT:
        found = raw.get("format") if isinstance(raw, dict) else type(raw).__name__
        raise CheckpointError(
            f"{path}: not a vsg_sim checkpoint (format {found!r}, expected {CHECKPOINT_FORMAT!r})"
        )
    try:
        spec = EmbeddingSpec.from_dict(raw["embedding"])
        config = TrainConfig.from_dict(raw["config"])
        stored_layout = FeatureLayout.from_dict(raw["layout"])
        digest = str(raw["taxonomy_digest"])
        thresholds = tuple(float(t) for t in raw["thresholds"])
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(f"{path}: malformed checkpoint ({exc!r})") from exc
    taxonomy = taxonomy or default_taxonomy()
    if taxonomy.digest() != digest:
        raise CheckpointError(
            f"{path}: the checkpoint was trained with taxonomy {digest[:12]}, but the data uses "
            f"taxonomy {taxonomy.digest()[:12]} ({taxonomy.num_classes} classes, "
            f"{taxonomy.num_attributes} attributes, {taxonomy.num_relationships} predicates); "
            "class ids would mean different things. Retrain on this data "
            "(python -m vsg_sim.train) or read the data with the checkpoint's taxonomy."
        )
    if layout is not None and layout != stored_layout:
        diff = "; ".join(stored_layout.differences(layout))
        raise CheckpointError(f"{path}: feature layout differs from the checkpoint's: {diff}")
    if stored_layout != spec.layout:
        raise CheckpointError(f"{path}: inconsistent checkpoint (layout vs embedding spec)")
    model, config = _rebuild_model(raw, config, path)
    _check_calibration(model.calibration, path)
    if len(thresholds) != 3:
        raise CheckpointError(f"{path}: expected 3 thresholds, found {len(thresholds)}")
    if not all(math.isfinite(x) and 0.0 <= x <= 1.0 for x in thresholds):
        raise CheckpointError(f"{path}: thresholds {list(thresholds)} are not all in [0, 1]")
    return Checkpoint(
        model=model,
        spec=spec,
        config=config,
        taxonomy_digest=digest,
        thresholds=(thresholds[0], thresholds[1], thresholds[2]),
        metadata=dict(raw.get("metadata", {})),
    )


def _rebuild_model(
    raw: Mapping[str, Any], config: TrainConfig, path: Path
) -> tuple[ChangeModel, TrainConfig]:
    """The checkpoint's model with its weights, in eval mode (and the config it implies)."""
    try:
        with torch.random.fork_rng(devices=[]):
            model = model_class(str(raw["model"]))(**raw["hparams"])
        state = dict(raw["state_dict"])
        if "calibration" not in state:  # written before calibration existed: raw outputs
            state["calibration"] = identity_calibration(int(model.calibration.shape[1]))
            config = dataclasses.replace(config, calibration="none")
        _check_finite(state, path)
        model.load_state_dict(state)
    except (ModelError, TypeError, RuntimeError, KeyError) as exc:
        raise CheckpointError(
            f"{path}: cannot rebuild model {raw.get('model')!r} (wrong architecture for its "
            f"weights, or a damaged file): {first_lines(exc)}"
        ) from exc
    model.eval()
    return model, config


def _check_finite(state: Mapping[str, Any], path: Path) -> None:
    """Every floating-point tensor of the state dict is finite (NaN weights give NaN output)."""
    for name, tensor in state.items():
        if isinstance(tensor, torch.Tensor) and tensor.is_floating_point():
            bad = int((~torch.isfinite(tensor)).sum())
            if bad:
                raise CheckpointError(
                    f"{path}: weight {name!r} holds {bad} non-finite values (of "
                    f"{tensor.numel()}); the training diverged or the file is damaged"
                )


def _check_calibration(calibration: torch.Tensor, path: Path) -> None:
    """Platt slopes ``a > 0``: a slope <= 0 inverts (or flattens) every ranking silently."""
    slopes = calibration[0].tolist()
    bad = [f"{v} {a:g}" for v, a in zip(VARIABILITIES, slopes, strict=True) if not a > 0]
    if bad:
        raise CheckpointError(
            f"{path}: calibration slope must be > 0 for every variability, got {', '.join(bad)} "
            "(refit the calibration: python -m vsg_sim.train ... --calibration platt)"
        )
