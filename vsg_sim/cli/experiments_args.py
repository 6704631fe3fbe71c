"""``python -m vsg_sim.experiments``: from its arguments to the plans of the tables and studies.

The budget rules of ``--quick``, the parsers of the comma-separated flags and the plan builders
(:class:`~vsg_sim.learning.experiments.Plan`, :class:`StudyPlan`, :class:`RealPlan`), apart from
the parser and the runners of :mod:`vsg_sim.cli.experiments`.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from vsg_sim.cli.common import field_default
from vsg_sim.learning.expected import ExpectedConfig
from vsg_sim.learning.experiments import (
    ORACLE,
    QUICK_EPOCHS,
    QUICK_PATIENCE,
    QUICK_SKIP,
    QUICK_TRAIN_PAIRS,
    TABLE1_MODELS,
    Plan,
)
from vsg_sim.learning.experiments.context_study import (
    CONTEXT_MODELS,
)
from vsg_sim.learning.experiments.futures_study import (
    FUTURES_MODELS,
)
from vsg_sim.learning.experiments.misspecification_study import (
    MISSPEC_MODELS,
    QUICK_TEST_STRENGTHS,
    QUICK_TRAIN_STRENGTHS,
    RATE_SCALES,
    TEST_STRENGTHS,
    TRAIN_STRENGTHS,
    EvalSet,
    eval_sets,
)
from vsg_sim.learning.experiments.real_study import QUICK_REAL_BOOTSTRAP, RealPlan
from vsg_sim.learning.experiments.studies import (
    StudyPlan,
)
from vsg_sim.learning.models import model_class
from vsg_sim.learning.training import TrainConfig

STUDIES: tuple[str, ...] = ("expected", "futures", "context", "misspecification")
#: Models of the studies under --quick.
QUICK_STUDY_MODELS: dict[str, tuple[str, ...]] = {
    "expected": ("deltavsg", "mlp", "class_prior"),
    "futures": ("deltavsg", "class_prior"),
    "context": ("deltavsg", "class_prior"),
    "misspecification": ("deltavsg", "class_prior"),
}
QUICK_DRAWS = 1000
QUICK_BOOTSTRAP = 200
#: Fields of :class:`Plan` (paper tables) and :class:`StudyPlan` (``--table``) that no flag
#: sets, and why; every other field has a flag whose default is the field's
#: (``tests/cli/test_flags_match_configs.py`` checks both).
FIELDS_WITHOUT_FLAGS: dict[str, dict[str, str]] = {
    "Plan": {
        "skipped": "derived: the Table I models --quick leaves out (QUICK_SKIP)",
        "extra": "written by the command: the data root and the command line",
    },
    "StudyPlan": {
        "expected.seed": "one seed for every model's draws and bootstrap (paired comparisons)",
        "expected.min_both": "part of the within-class AUROC's definition, not a budget",
        "expected.bootstrap_draws": "outcome draws per bootstrap replicate; set in ExpectedConfig",
        "extra": "written by the command: the data root and the command line",
    },
    "RealPlan": {
        "bootstrap_seed": "one seed of the bootstrap multiplicities (paired comparisons)",
        "validation_fraction": "the inner validation split's share; part of the protocol",
        "level": "the interval's coverage (95%), part of the protocol",
        "extra": "written by the command: the command line",
    },
}


def plan_default(name: str) -> Any:
    return field_default(Plan, name)


def study_default(name: str) -> Any:
    return field_default(StudyPlan, name)


def parse_seeds(text: str, flag: str = "--seeds") -> tuple[int, ...]:
    """``"0,1,2"`` -> ``(0, 1, 2)``; raises ValueError on anything else or duplicates."""
    try:
        seeds = tuple(int(s) for s in text.split(",") if s.strip())
    except ValueError:
        raise ValueError(f"{flag} expects comma-separated integers, got {text!r}") from None
    if not seeds:
        raise ValueError(f"{flag} needs at least one seed")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"{flag} has duplicates: {text!r}")
    if any(s < 0 for s in seeds):
        raise ValueError(f"{flag} seeds must be >= 0, got {text!r}")
    return seeds


def parse_models(text: str) -> tuple[str, ...]:
    """Comma-separated registry names; unknown names raise with the known names listed."""
    names = tuple(s.strip() for s in text.split(",") if s.strip())
    if not names:
        raise ValueError("--models needs at least one model")
    for name in names:
        model_class(name)  # raises ModelError listing the known models
        if name == ORACLE:
            raise ValueError(
                f"{ORACLE} is added to Table I automatically on synthetic data; "
                f"choose among {', '.join(TABLE1_MODELS)}"
            )
    return names


def parse_tables(text: str) -> tuple[str, ...]:
    """``"1,2"`` -> ``("table1", "table2")``."""
    out = []
    for part in (s.strip() for s in text.split(",") if s.strip()):
        key = part if part.startswith("table") else f"table{part}"
        if key not in ("table1", "table2", "table3", "table4"):
            raise ValueError(f"unknown table {part!r}; choose among 1, 2, 3, 4")
        out.append(key)
    if not out:
        raise ValueError("--tables needs at least one table")
    return tuple(dict.fromkeys(out))


def parse_numbers(text: str, flag: str, kind: type = int) -> tuple[Any, ...]:
    """``"1,2,4"`` -> ``(1, 2, 4)`` (``kind`` int or float); raises ValueError naming ``flag``."""
    try:
        vals = tuple(kind(s) for s in text.split(",") if s.strip())
    except ValueError:
        raise ValueError(f"{flag} expects comma-separated numbers, got {text!r}") from None
    if not vals or len(set(vals)) != len(vals):
        raise ValueError(f"{flag} needs distinct values, got {text!r}")
    return vals


def training_budget(
    args: argparse.Namespace, plan: type = Plan
) -> tuple[tuple[int, ...], int, int]:
    """(seeds, max epochs, patience): explicit flags, else the ``--quick`` defaults, else the
    defaults of ``plan`` (:class:`Plan` or :class:`StudyPlan`)."""
    quick = bool(args.quick)

    def pick(given: Any, quick_value: Any, name: str) -> Any:
        if given is not None:
            return given
        return quick_value if quick else field_default(plan, name)

    seeds = pick(None if args.seeds is None else parse_seeds(args.seeds), (0,), "seeds")
    return (
        seeds,
        pick(args.epochs, QUICK_EPOCHS, "epochs"),
        pick(args.patience, QUICK_PATIENCE, "patience"),
    )


def study_plan_from_args(args: argparse.Namespace) -> StudyPlan:
    """The :class:`StudyPlan` of ``--table`` (``--quick`` defaults, explicit flags win)."""
    quick = bool(args.quick)
    seeds, epochs, patience = training_budget(args, StudyPlan)
    default: ExpectedConfig = study_default("expected")
    expected = replace(
        default,
        draws=args.draws if args.draws is not None else (QUICK_DRAWS if quick else default.draws),
        bootstrap=args.bootstrap
        if args.bootstrap is not None
        else (QUICK_BOOTSTRAP if quick else default.bootstrap),
    )
    return StudyPlan(
        seeds=seeds,
        epochs=epochs,
        patience=patience,
        futures=args.futures,
        pairs=args.pairs,
        edge_relations=args.edge_relations,
        expected=expected,
        split=args.split if args.split is not None else study_default("split"),
        quick=quick,
    )


def study_models(args: argparse.Namespace) -> tuple[str, ...]:
    if args.models is not None:
        return parse_models(args.models)
    if args.quick:
        return QUICK_STUDY_MODELS[args.table]
    return {
        "expected": TABLE1_MODELS,
        "futures": FUTURES_MODELS,
        "context": CONTEXT_MODELS,
        "misspecification": MISSPEC_MODELS,
    }[args.table]


def _synth_values(
    text: str | None, flag: str, field: str, default: tuple[float, ...]
) -> tuple[float, ...]:
    """Comma-separated values of a :class:`vsg_sim.synth.SynthConfig` field (``default`` when
    ``text`` is None); a value the generator refuses raises ValueError naming ``flag``."""
    from vsg_sim.synth import SynthConfig

    values = default if text is None else parse_numbers(text, flag, float)
    for v in values:
        try:
            SynthConfig.from_json({field: v})
        except ValueError as exc:
            raise ValueError(f"{flag}: {exc}") from None
    return tuple(float(v) for v in values)


def misspecification_settings(args: argparse.Namespace) -> tuple[tuple[float, ...], list[EvalSet]]:
    """(training strengths, test sets) of ``--table misspecification``: ``--train-strengths``,
    ``--test-strengths`` and ``--rate-scales`` (``--quick``: fewer strengths)."""
    if args.strengths is not None:
        raise ValueError(
            "--strengths is the context study's; --table misspecification takes "
            "--train-strengths and --test-strengths"
        )
    quick = bool(args.quick)
    train = _synth_values(
        args.train_strengths,
        "--train-strengths",
        "context_strength",
        QUICK_TRAIN_STRENGTHS if quick else TRAIN_STRENGTHS,
    )
    test = _synth_values(
        args.test_strengths,
        "--test-strengths",
        "context_strength",
        QUICK_TEST_STRENGTHS if quick else TEST_STRENGTHS,
    )
    if args.rate_scales is not None and args.rate_scales.strip().lower() == "none":
        rates: tuple[float, ...] = ()
    else:
        rates = _synth_values(args.rate_scales, "--rate-scales", "class_rate_scale", RATE_SCALES)
    return train, eval_sets(test, rates)


def plan_from_args(args: argparse.Namespace) -> Plan:
    """The :class:`Plan` of the parsed command line (``--quick`` defaults, explicit flags win)."""
    quick = bool(args.quick)
    seeds, epochs, patience = training_budget(args)
    if args.models is not None:
        models = parse_models(args.models)
        skipped: tuple[str, ...] = ()
    elif quick:
        models = tuple(m for m in plan_default("models") if m not in QUICK_SKIP)
        skipped = tuple(m for m in plan_default("models") if m in QUICK_SKIP)
    else:
        models, skipped = plan_default("models"), plan_default("skipped")
    max_pairs = args.max_train_pairs
    if max_pairs is None and quick:
        max_pairs = QUICK_TRAIN_PAIRS
    if max_pairs is not None and max_pairs < 1:
        raise ValueError(f"--max-train-pairs must be >= 1, got {max_pairs}")
    tables = parse_tables(args.tables)
    # validate the budget early (TrainConfig raises on bad values)
    TrainConfig(epochs=epochs, patience=patience)
    return Plan(
        seeds=seeds,
        models=models,
        skipped=skipped,
        tables=tables,
        epochs=epochs,
        patience=patience,
        max_train_pairs=max_pairs,
        split=args.split if args.split is not None else plan_default("split"),
        quick=quick,
    )


def real_plan_from_args(args: argparse.Namespace) -> RealPlan:
    """The :class:`RealPlan` of ``--table real``: ``--quick`` is one seed and
    :data:`QUICK_REAL_BOOTSTRAP` replicates (the full training budget: the runs take seconds);
    explicit flags win."""

    def pick(given: Any, quick_value: Any, name: str) -> Any:
        if given is not None:
            return given
        return quick_value if args.quick else field_default(RealPlan, name)

    return RealPlan(
        seeds=pick(None if args.seeds is None else parse_seeds(args.seeds), (0,), "seeds"),
        folds=args.folds,
        epochs=pick(args.epochs, field_default(RealPlan, "epochs"), "epochs"),
        patience=pick(args.patience, field_default(RealPlan, "patience"), "patience"),
        bootstrap=pick(args.bootstrap, QUICK_REAL_BOOTSTRAP, "bootstrap"),
        quick=bool(args.quick),
    )


def without_real_root(argv: Sequence[str]) -> list[str]:
    """The command line with the ``--real-root`` folder written as ``DIR`` (the outputs name no
    path of this machine)."""
    out = []
    for prev, arg in zip(["", *argv], argv, strict=False):
        if prev == "--real-root":
            arg = "DIR"
        elif arg.startswith("--real-root="):
            arg = "--real-root=DIR"
        out.append(arg)
    return out
