"""What the experiments train: the tables, their rows (configurations) and the budgets."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from vsg_sim.data.taxonomy import GROUP_LEVELS
from vsg_sim.learning.embedding import TAU_PERCENTILES, EmbeddingConfig
from vsg_sim.learning.selection import check_split
from vsg_sim.learning.training import TrainConfig

#: The learned and non-learned models of Table I (the oracle row is added on synthetic data).
TABLE1_MODELS: tuple[str, ...] = (
    "deltavsg",
    "deltavsg_prior",
    "mlp",
    "layout_transformer",
    "3dssg",
    "scg",
    "class_prior",
)
#: Metrics shown per variability in the tables (keys of :func:`vsg_sim.learning.evaluation.report`).
TABLE_METRICS: tuple[tuple[str, str], ...] = (
    ("accuracy@thr", "acc"),
    ("f1@thr", "F1"),
    ("auroc", "AUROC"),
)
#: Metrics kept per variability in the JSON.
JSON_METRICS: tuple[str, ...] = (
    "accuracy@thr",
    "f1@thr",
    "auroc",
    "auprc",
    "ece",
    "brier",
    "accuracy",
    "f1",
    "auroc_within",
    "auroc_within_class",
)
#: Node encodings of Table IV: (row label, encoding, PCA dimensions).
ENCODINGS: tuple[tuple[str, str, int], ...] = (
    ("binary", "binary", 120),
    ("pca120", "pca", 120),
    ("pca48", "pca", 48),
)
QUICK_EPOCHS = 5
QUICK_PATIENCE = 3
QUICK_TRAIN_PAIRS = 1500
#: Baselines left out of Table I by ``--quick`` (none: at the quick budget the slowest, scg and
#: 3dssg, train in ~30 s each on 2 CPU cores; list names here to drop them, their rows say so).
QUICK_SKIP: tuple[str, ...] = ()
#: Row order of Table III (the paper's).
TAXONOMY_ORDER: tuple[str, ...] = ("full", "nyu40", "rio27", "eigen13")
ORACLE = "bayes_oracle"
_BASE = TrainConfig()


@dataclass(frozen=True)
class Row:
    """One table row: a label and the configuration it trains (``config`` None: skipped)."""

    label: str
    config: TrainConfig | None
    note: str = ""


@dataclass(frozen=True)
class Table:
    """A table of the paper: key (``table1`` ...), title and its rows."""

    key: str
    title: str
    rows: tuple[Row, ...]


@dataclass(frozen=True)
class Plan:
    """What :func:`run_experiments` does.

    Attributes:
        seeds: one run of every distinct configuration per seed.
        models: the Table I models (registry names).
        skipped: Table I models left out (their rows say ``skipped``).
        tables: keys of the tables to produce (``table1`` ... ``table4``).
        epochs, patience: passed to every :class:`TrainConfig`.
        max_train_pairs: cap on the training pairs (``None``: all).
        split: the split every run is scored on: ``"test"`` (default: the paper's tables,
            which compare the paper's models as the paper did; each row's epoch, calibration
            and thresholds are chosen on validation) or ``"validation"`` (to choose, e.g. a
            tau or taxonomy of Tables II-IV, before reading test once).
        quick: the ``--quick`` budget was chosen (recorded in the outputs).
    """

    seeds: tuple[int, ...] = (0, 1, 2)
    models: tuple[str, ...] = TABLE1_MODELS
    skipped: tuple[str, ...] = ()
    tables: tuple[str, ...] = ("table1", "table2", "table3", "table4")
    epochs: int = _BASE.epochs
    patience: int = _BASE.patience
    max_train_pairs: int | None = None
    split: str = "test"
    quick: bool = False
    extra: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_split(self.split, "Plan.split")

    def base(self, model: str = "deltavsg", **embedding: Any) -> TrainConfig:
        """The library-default config for ``model`` with this plan's budget (seed 0)."""
        emb = replace(EmbeddingConfig(), **embedding) if embedding else EmbeddingConfig()
        return TrainConfig(model=model, embedding=emb, epochs=self.epochs, patience=self.patience)


def build_tables(plan: Plan) -> list[Table]:
    """The rows of the requested tables (configurations without a seed)."""
    out: list[Table] = []
    if "table1" in plan.tables:
        rows = [Row(m, plan.base(m)) for m in plan.models]
        rows += [
            Row(m, None, "skipped (--quick)" if plan.quick else "skipped") for m in plan.skipped
        ]
        out.append(
            Table(
                "table1",
                f"Table I: models ({plan.split} split, all ordered scan pairs)",
                tuple(rows),
            )
        )
    if "table2" in plan.tables:
        rows = [
            Row(f"tau p{p:g}", plan.base(tau_m=None, tau_percentile=float(p)))
            for p in TAU_PERCENTILES
        ]
        out.append(
            Table(
                "table2",
                "Table II: DeltaVSG, tau percentile of training pair distances",
                tuple(rows),
            )
        )
    if "table3" in plan.tables:
        levels = [lv for lv in TAXONOMY_ORDER if lv in GROUP_LEVELS]
        levels += [lv for lv in GROUP_LEVELS if lv not in levels]
        rows = [Row(level, plan.base(level=level)) for level in levels]
        out.append(Table("table3", "Table III: DeltaVSG, class taxonomy", tuple(rows)))
    if "table4" in plan.tables:
        rows = [Row(label, plan.base(encoding=enc, dim=dim)) for label, enc, dim in ENCODINGS]
        out.append(Table("table4", "Table IV: DeltaVSG, node embedding", tuple(rows)))
    return out


def config_key(config: TrainConfig) -> str:
    """Canonical text of a config without its seed (equal text: one run per seed)."""
    d = config.to_dict()
    d.pop("seed", None)
    return json.dumps(d, sort_keys=True, default=str)
