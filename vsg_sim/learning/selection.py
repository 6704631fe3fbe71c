"""Where choices are made: the ``selected_on`` record of every results document.

The rule (issue 20, DESIGN.md "Statistics"): every choice behind a figure (model variant,
futures K, pair set, edge relations, calibration, thresholds, the best epoch, any tuned
constant) is made on the VALIDATION split; the test split is read once, for the final row.
Every results JSON (the studies, the paper's tables, ``evaluate --json``,
``benchmarks/learning_variants.py``, the benchmark's ``results.json``, a checkpoint's
``<out>.json``) says so in two fields:

* ``selected_on``: ``"validation"`` when a choice behind its figures was made (on the
  validation split), ``"none"`` when nothing was chosen. Never ``"test"``.
* ``selection``: what was chosen where, in words (per choice).

A training run always chooses on validation: the best epoch (early stopping on the validation
mean AUROC; trainable models), the Platt calibration (fitted on validation) and the
per-variability thresholds (maximising validation F1). Scoring a run on validation is
therefore a fair criterion to SELECT between settings (every candidate got the same
treatment), but its validation figures are slightly optimistic for each candidate (its epoch
was chosen on the same scenes): the final row is read on test.

The training SETTING of the studies and of the shipped model (:data:`DEFAULT_SETTING`) was
chosen on the TEST split before issue 20 and re-selected on VALIDATION since (the futures
study and a 2 x 2 grid of pairs x edge relations, ``benchmarks/select_setting.py``), which
chose the same setting; documents built on it record ``setting_selected_on``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from vsg_sim.learning.models import model_class
from vsg_sim.learning.training_config import TrainConfig

VALIDATION = "validation"
NONE = "none"
#: The values ``selected_on`` may take.
SELECTED_ON: tuple[str, ...] = (VALIDATION, NONE)
#: The splits a comparison may be scored on (``--split``): validation to choose, test once.
SCORED_SPLITS: tuple[str, ...] = ("validation", "test")

#: The training setting of the studies and of the shipped model (futures K, pairs, relations).
DEFAULT_SETTING: Mapping[str, Any] = {
    "futures": 64,
    "pairs": "reference",
    "edge_relations": "both",
}
#: Where :data:`DEFAULT_SETTING` was chosen (module docstring): on validation
#: (benchmarks/results/selection/selection.md; before issue 20 it had been chosen on test,
#: and the re-selection on validation chose the same setting).
DEFAULT_SETTING_SELECTED_ON = "validation"
#: Why, in one line (written beside ``setting_selected_on``).
DEFAULT_SETTING_NOTE = (
    "K = 64 futures, reference pairs and both edge relations: the best candidates on the "
    "validation split (benchmarks/results/selection/selection.md, python "
    "benchmarks/select_setting.py)"
)


def training_selection(config: TrainConfig) -> dict[str, str]:
    """What a training run of ``config`` chooses, and on which split (all on validation)."""
    out: dict[str, str] = {}
    if model_class(config.model).trainable:
        out["epoch"] = (
            f"validation: early stopping on the validation mean AUROC (patience {config.patience})"
        )
        if config.calibration == "platt":
            out["calibration"] = "validation: Platt map per variability fitted on validation"
    out["thresholds"] = "validation: per variability, maximising validation F1"
    return out


def training_record(config: TrainConfig) -> dict[str, Any]:
    """``{"selected_on": "validation", "selection": ...}`` of one training run."""
    return {"selected_on": VALIDATION, "selection": training_selection(config)}


def setting_record(setting: Mapping[str, Any]) -> dict[str, Any]:
    """Where a training ``setting`` (futures, pairs, edge relations) came from: the default
    (:data:`DEFAULT_SETTING_SELECTED_ON`) or given by the caller (``"none"``: not selected)."""
    if {k: setting.get(k) for k in DEFAULT_SETTING} == dict(DEFAULT_SETTING):
        return {
            "setting_selected_on": DEFAULT_SETTING_SELECTED_ON,
            "setting_note": DEFAULT_SETTING_NOTE
            if DEFAULT_SETTING_SELECTED_ON != VALIDATION
            else "the best setting of the futures study on the validation split",
        }
    return {"setting_selected_on": NONE, "setting_note": "given on the command line"}


def check_split(split: str, what: str = "--split") -> str:
    """``split`` if it is one of :data:`SCORED_SPLITS`, else ValueError naming ``what``."""
    if split not in SCORED_SPLITS:
        raise ValueError(f"{what} must be one of {', '.join(SCORED_SPLITS)}, got {split!r}")
    return split


def final_row_note(split: str) -> str | None:
    """The warning a command prints when it scores on test: for the final row only."""
    if split != "test":
        return None
    return (
        "note: scored on the TEST split, which is for the final row only; compare and choose "
        "settings with --split validation"
    )


def checkpoint_record(
    metadata: Mapping[str, Any], path: Path | str | None = None
) -> dict[str, Any]:
    """Where the choices behind a checkpoint were made: its metadata's record (written by
    ``train``), else its card ``<path>.json`` (the shipped model's), else what every
    checkpoint of :func:`vsg_sim.learning.training.train` did (epoch, calibration and
    thresholds on validation) with its setting ``"not recorded"``."""
    keys = ("selected_on", "selection", "setting_selected_on", "setting_note")
    if "selected_on" in metadata:
        return {k: metadata[k] for k in keys if k in metadata}
    if path is not None:
        card = Path(str(path) + ".json")
        try:
            doc = json.loads(card.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            doc = None
        if isinstance(doc, dict) and "selected_on" in doc:
            return {k: doc[k] for k in keys if k in doc} | {"source": card.name}
    return {
        "selected_on": VALIDATION,
        "selection": "epoch, calibration and thresholds on validation (what train does)",
        "setting_selected_on": "not recorded",
    }
