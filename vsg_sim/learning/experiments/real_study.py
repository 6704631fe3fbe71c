"""``experiments --table real``: DeltaVSG against the class prior on the public real metadata.

The data (:mod:`~vsg_sim.learning.experiments.real_data`): the reference -> rescan pairs of
the 3RScan references that the public 3DSSG subset covers (47 validation references), their
scene graphs (classes and relations, no geometry) and the real moved / removed labels of
``3RScan.json``; or the validation references of a 3RScan-format folder reduced to the same
(a synthetic set: what the protocol detects at this size where the context is known).

Models (:data:`REAL_MODELS`): DeltaVSG, ``deltavsg_prior`` (ours: DeltaVSG on top of the class
prior's log-odds) and the class prior; every model is compared with the class prior.

Protocol, per training seed (:class:`RealPlan`):

* **scene-grouped K-fold cross-validation**: the references are dealt into ``folds`` folds by
  a seeded permutation (a reference's pairs and objects stay in its fold); every fold is held
  out once;
* on the other folds, a seeded share ``validation_fraction`` of the references (at least one)
  is the **inner validation split**: DeltaVSG trains on the rest
  (:func:`~vsg_sim.learning.training.fit_graphs`, the project's loop: focal loss, square-root
  positive weights, Adam, early stopping on the inner validation mean AUROC), then its Platt
  calibration is fitted on the inner validation split. The held-out fold is read once, for its
  scores. The **class prior** (smoothed class rates, no choices to make) is fitted on all the
  training folds;
* the held-out scores of the K folds are stacked into one score per (object, pair).

Scoring (:mod:`~vsg_sim.learning.experiments.real_report`): pooled AUROC, and within-class
AUROC by :func:`vsg_sim.learning.concordance.within_class_auroc` (the project's default:
pairs formed inside a group, group AUROCs averaged weighted by entries over the groups that
show both outcomes) with **(class, fold)** as the group: scores of different folds come from
different models, and a class prior fitted without the held-out fold ranks the folds of one
class against their own rates (a leave-out bias below 0.5); inside a (class, fold) group the
class prior ties, exactly 0.5. Mean +- std over the seeds; each difference model - class
prior with a **paired percentile bootstrap over references** (clusters: a resampled
reference brings all its pairs and objects; the same seeded multiplicities for both models and
every seed; the replicate statistic is the seed-mean difference).

The runs go through the runtime like the other studies: each (seed, fold, model) is one
journalled task in ``out/.study-real-run/`` (``--resume`` continues), and ``real.md`` /
``real.json`` are committed as one set.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
import torch
from torch_geometric.data import Data

from vsg_sim.learning.calibration import fit_platt
from vsg_sim.learning.embedding import EmbeddingSpec, fit_embedding
from vsg_sim.learning.experiments.real_data import (
    REAL_EMBEDDING,
    RealData,
    RealRows,
    labelled_graphs,
    row_table,
)
from vsg_sim.learning.experiments.real_report import Bootstrap, score_real, write_real
from vsg_sim.learning.experiments.runs import seed_everything
from vsg_sim.learning.experiments.studies import StudyRun
from vsg_sim.learning.inference import predict_graphs, predict_logits
from vsg_sim.learning.models import build_model
from vsg_sim.learning.training import TrainConfig, fit_graphs
from vsg_sim.runtime import (
    LocalExecutor,
    RunFolder,
    SignalGuard,
    TaskCodec,
    Work,
    fingerprint,
    peak_rss_mb,
    reset_peak_rss,
    run_journalled,
)
from vsg_sim.runtime.journal import array_from_json, array_to_json

#: Bump when a change of the code changes the numbers a journalled run holds.
REAL_VERSION = 1
#: The models trained; every one is compared with the last, the class prior (model - prior).
#: ``deltavsg_prior`` (ours) is DeltaVSG predicting a correction to the class prior's
#: log-odds: it starts from the class rates, which 30-odd training references teach a plain
#: DeltaVSG poorly.
REAL_MODELS: tuple[str, ...] = ("deltavsg", "deltavsg_prior", "class_prior")
OUTPUTS = ("real.json", "real.md")
#: Bootstrap replicates under ``--quick``.
QUICK_REAL_BOOTSTRAP = 200
JOB = "study-real"
#: Salts of the seeded draws (folds, inner validation), apart from training's own seeding.
_FOLD_SALT = 7301
_VALIDATION_SALT = 7302


@dataclass(frozen=True)
class RealPlan:
    """What ``--table real`` trains and how it scores (module docstring).

    Attributes:
        seeds: training seeds; each deals its own folds.
        folds: K of the scene-grouped cross-validation (>= 2).
        epochs, patience: DeltaVSG's training budget (early stopping on the inner validation).
        bootstrap: replicates of the reference-clustered bootstrap.
        bootstrap_seed: seeds the bootstrap multiplicities (the same for both models: paired).
        validation_fraction: share of the training folds' references held out as the inner
            validation split (at least one reference).
        level: the interval's coverage.
        quick: the ``--quick`` budget (recorded).
        extra: ``command`` / ``data`` for the outputs.
    """

    seeds: tuple[int, ...] = (0, 1, 2)
    folds: int = 5
    epochs: int = TrainConfig.epochs
    patience: int = TrainConfig.patience
    bootstrap: int = 2000
    bootstrap_seed: int = 0
    validation_fraction: float = 0.15
    level: float = 0.95
    quick: bool = False
    extra: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"RealPlan.seeds needs distinct seeds, got {self.seeds!r}")
        for name in ("folds", "bootstrap"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < (2 if name == "folds" else 1):
                low = 2 if name == "folds" else 1
                raise ValueError(f"RealPlan.{name} must be an integer >= {low}, got {v!r}")
        if not 0.0 < self.validation_fraction < 1.0:
            raise ValueError(
                f"RealPlan.validation_fraction must lie in (0, 1), got {self.validation_fraction}"
            )
        if not 0.0 < self.level < 1.0:
            raise ValueError(f"RealPlan.level must lie in (0, 1), got {self.level}")
        self.config(REAL_MODELS[0], self.seeds[0])  # TrainConfig validates the budget

    def config(self, model: str, seed: int) -> TrainConfig:
        """The TrainConfig of one run (library defaults but the embedding and the budget)."""
        return TrainConfig(
            model=model,
            embedding=REAL_EMBEDDING,
            epochs=self.epochs,
            patience=self.patience,
            seed=seed,
        )

    def to_json(self) -> dict[str, Any]:
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "extra"}
        d["seeds"] = list(self.seeds)
        return d


@dataclass(frozen=True)
class RealTask:
    """One run: a model trained on the folds other than ``fold`` of seed ``seed``'s folds."""

    seed: int
    fold: int
    model: str

    @property
    def key(self) -> str:
        return f"{self.model}-s{self.seed}-f{self.fold}"


@dataclass(frozen=True)
class FoldScores:
    """A run's held-out scores (rows of the fold's references, global row order) and costs."""

    scores: np.ndarray  # (M_fold, 3) probabilities
    seconds: float
    epochs_run: int
    best_epoch: int
    train_pairs: int
    validation_pairs: int
    peak_rss_mb: float
    journalled: bool = False

    def to_json(self) -> dict[str, Any]:
        d: dict[str, Any] = {f.name: getattr(self, f.name) for f in fields(self)}
        d["scores"] = array_to_json(self.scores)
        d.pop("journalled")
        return d

    @staticmethod
    def from_json(d: Mapping[str, Any]) -> FoldScores:
        return FoldScores(**{**d, "scores": array_from_json(d["scores"]), "journalled": True})


def assign_folds(num_references: int, folds: int, seed: int) -> np.ndarray:
    """(S,) fold of every reference: a seeded permutation dealt round-robin (sizes differ by
    at most one)."""
    if folds > num_references:
        raise ValueError(f"{folds} folds need at least {folds} references, got {num_references}")
    perm = np.random.default_rng(np.random.SeedSequence([seed, _FOLD_SALT])).permutation(
        num_references
    )
    out = np.empty(num_references, dtype=np.int64)
    out[perm] = np.arange(num_references) % folds
    return out


def inner_validation(train: np.ndarray, fraction: float, seed: int, fold: int) -> np.ndarray:
    """Sorted seeded share ``fraction`` (at least one) of the training references ``train``."""
    if len(train) < 2:
        raise ValueError("the inner validation split needs at least two training references")
    k = min(len(train) - 1, max(1, round(fraction * len(train))))
    rng = np.random.default_rng(np.random.SeedSequence([seed, fold, _VALIDATION_SALT]))
    return np.sort(rng.choice(train, size=k, replace=False))


class RealContext:
    """The real data, the plan and the labelled graphs per fitted embedding (built once)."""

    def __init__(self, data: RealData, plan: RealPlan) -> None:
        self.data = data
        self.plan = plan
        self._graphs: dict[str, list[list[Data]]] = {}

    def folds(self, seed: int) -> np.ndarray:
        return assign_folds(len(self.data.scenes), self.plan.folds, seed)

    def graphs(self, spec: EmbeddingSpec) -> list[list[Data]]:
        """Per scene, its reference -> rescan graphs under ``spec`` (cached by its digest)."""
        key = spec.digest()
        if key not in self._graphs:
            self._graphs[key] = [
                labelled_graphs([s], spec, self.data.taxonomy) for s in self.data.scenes
            ]
        return self._graphs[key]


def _gather(per_scene: list[list[Data]], scenes: np.ndarray) -> tuple[list[Data], list[int]]:
    """The graphs of ``scenes`` and their source groups (one group per reference)."""
    graphs, groups = [], []
    for i in scenes.tolist():
        graphs += per_scene[i]
        groups += [i] * len(per_scene[i])
    return graphs, groups


def score_fold(context: RealContext, task: RealTask) -> FoldScores:
    """Train ``task``'s model on the other folds and score the held-out fold."""
    plan, data = context.plan, context.data
    seed_everything(task.seed)
    reset_peak_rss()
    t0 = time.perf_counter()
    folds = context.folds(task.seed)
    held_out = np.flatnonzero(folds == task.fold)
    train = np.flatnonzero(folds != task.fold)
    val = inner_validation(train, plan.validation_fraction, task.seed, task.fold)
    fit = np.setdiff1d(train, val)
    # binary class one-hot and a fixed tau: the fit only checks the scans (no learned state)
    spec = fit_embedding([data.scenes[i].reference for i in fit], data.taxonomy, REAL_EMBEDDING)
    per_scene = context.graphs(spec)
    config = plan.config(task.model, task.seed)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(task.seed)
        model = build_model(task.model, spec.layout)
    val_graphs, val_groups = _gather(per_scene, val)
    train_graphs, train_groups = _gather(per_scene, fit if type(model).trainable else train)
    history, best_epoch, _ = fit_graphs(
        model,
        train_graphs,
        val_graphs,
        config,
        train_groups=train_groups,
        val_groups=val_groups,
    )
    if type(model).trainable and config.calibration == "platt":
        logits, y, mask, _ = predict_logits(model, val_graphs)
        model.set_calibration(fit_platt(logits, y, mask))
    test_graphs, _ = _gather(per_scene, held_out)
    return FoldScores(
        scores=predict_graphs(model, test_graphs).prob,
        seconds=time.perf_counter() - t0,
        epochs_run=len(history),
        best_epoch=best_epoch,
        train_pairs=len(train_graphs),
        validation_pairs=len(val_graphs) if type(model).trainable else 0,
        peak_rss_mb=peak_rss_mb(),
    )


def _same(context: RealContext) -> RealContext:
    return context


REAL_CODEC: TaskCodec[RealTask, FoldScores] = TaskCodec(
    key=lambda t: t.key,
    task_to_json=lambda t: {"seed": t.seed, "fold": t.fold, "model": t.model},
    task_from_json=lambda d: RealTask(int(d["seed"]), int(d["fold"]), str(d["model"])),
    result_to_json=lambda _t, r: r.to_json(),
    result_from_json=FoldScores.from_json,
)


def real_tasks(plan: RealPlan) -> list[RealTask]:
    return [
        RealTask(seed, fold, model)
        for seed in plan.seeds
        for fold in range(plan.folds)
        for model in REAL_MODELS
    ]


def stacked_scores(
    context: RealContext, rows: RealRows, runs: Mapping[str, FoldScores], seed: int, model: str
) -> np.ndarray:
    """(M, 3) held-out scores of every row (the order of ``rows``) for one seed."""
    folds = context.folds(seed)
    out = np.full((len(rows.scene), 3), np.nan)
    for fold in range(context.plan.folds):
        sel = np.isin(rows.scene, np.flatnonzero(folds == fold))
        got = runs[RealTask(seed, fold, model).key].scores
        if got.shape != (int(sel.sum()), 3):
            raise ValueError(
                f"run {model} seed {seed} fold {fold}: {got.shape[0]} scores for "
                f"{int(sel.sum())} rows (a journal of other data?)"
            )
        out[sel] = got
    return out


def run_real_study(context: RealContext, how: StudyRun) -> dict[str, Any]:
    """Train every (seed, fold, model) once (journalled, resumable), then write ``real.md`` and
    ``real.json`` as one set; returns the results document."""
    plan = context.plan
    tasks = real_tasks(plan)
    config_hash, options = fingerprint(
        {
            "study": "real",
            "version": REAL_VERSION,
            "plan": {k: v for k, v in plan.to_json().items() if k not in ("bootstrap", "level")},
            "embedding": REAL_EMBEDDING.__dict__,
            "files": context.data.files,
        }
    )
    t0 = time.perf_counter()
    with SignalGuard() as guard, RunFolder(how.out, JOB, OUTPUTS) as folder:
        run = run_journalled(
            folder,
            work=Work(context, _same, score_fold),
            plan=lambda: tasks,
            codec=REAL_CODEC,
            config_hash=config_hash,
            options=options,
            executor=LocalExecutor(),  # one in-memory data set; the runs take seconds
            guard=guard,
            resume=how.resume,
            restart=how.restart,
            progress=how.progress,
            unit="run",
            on_outcome=lambda t, r: how.log(
                f"real: {t.model} seed {t.seed} fold {t.fold}: {r.epochs_run} epochs in "
                f"{r.seconds:.1f} s"
            ),
        )
        doc = results_document(context, dict(run.results), time.perf_counter() - t0)
        result = write_real(folder.new_staging(), doc)
        with guard.critical():
            folder.commit(run.run_id, config_hash)
    return result


def _runs_summary(runs: Mapping[str, FoldScores]) -> dict[str, Any]:
    """Training seconds (summed over the folds and seeds), epochs and the peak RSS."""
    out: dict[str, Any] = {}
    for task in sorted(runs):
        r, model = runs[task], task.split("-s")[0]
        d = out.setdefault(model, {"seconds": 0.0, "epochs_run": [], "best_epoch": []})
        d["seconds"] += r.seconds
        d["epochs_run"].append(r.epochs_run)
        d["best_epoch"].append(r.best_epoch)
    for d in out.values():
        d["seconds"] = round(d["seconds"], 2)
    out["peak_rss_mb"] = round(max(r.peak_rss_mb for r in runs.values()), 1)
    return out


def results_document(
    context: RealContext, runs: Mapping[str, FoldScores], seconds: float
) -> dict[str, Any]:
    """The results of ``real.json``: aggregates only (no scan id, object or score)."""
    plan, data = context.plan, context.data
    rows = row_table(data)
    scores = {
        m: [stacked_scores(context, rows, runs, s, m) for s in plan.seeds] for m in REAL_MODELS
    }
    folds = [context.folds(s) for s in plan.seeds]
    boot = Bootstrap(plan.bootstrap, plan.bootstrap_seed, plan.level)
    cells, diffs, coverage = score_real(rows, scores, folds, plan.folds, boot)
    return {
        "table": "real",
        "command": plan.extra.get("command"),
        # each held-out fold is scored once; DeltaVSG's epoch and calibration are chosen on an
        # inner validation split of the training folds, nothing is chosen between the rows
        "selected_on": "validation",
        "selection": {
            "epoch": "validation (inner split of the training folds): best mean AUROC",
            "calibration": "validation (inner split of the training folds): Platt",
            "rows": "none: DeltaVSG and the class prior are compared, not chosen between",
        },
        "split": "cross-validation (scene-grouped folds, each held-out fold scored once)",
        "data": {"source": data.source, "files": data.files, "counts": data.counts},
        "plan": plan.to_json(),
        "embedding": dict(REAL_EMBEDDING.__dict__),
        "labels": {
            "position": "listed in the rescan's 3RScan.json 'rigid' list (object survives)",
            "instance": "listed in the rescan's 3RScan.json 'removed' list",
            "state": "not scored: 3RScan.json has no state changes, the subset no states",
            "objects": "non-structural reference objects of the 3DSSG subset graph",
        },
        "within_class": {
            "function": "vsg_sim.learning.concordance.within_class_auroc (default)",
            "groups": "(class, fold): a held-out fold's class, scored by one model",
            "weighting": "entries (object, pair) of the groups with both outcomes",
            "coverage": coverage,
        },
        "interval": {
            "method": "percentile",
            "level": plan.level,
            "unit": "reference scan (with all its rescan pairs and objects)",
            "clusters": len(data.scenes),
            "replicates": plan.bootstrap,
            "paired": True,
            "seed": plan.bootstrap_seed,
            "statistic": "seed-mean (difference of) AUROC",
        },
        "rows": cells,
        "differences": diffs,
        "runs": _runs_summary(runs),
        "seconds": round(seconds, 1),
    }
