"""Shared machinery of the studies behind ``experiments --table expected|futures|context``.

A study trains configurations (:class:`StudyPlan` sets the training setting) on a synthetic
set and scores each run with the expected metrics of :mod:`vsg_sim.learning.expected` on the
reference -> rescan pairs of ONE split, ``StudyPlan.split``: the VALIDATION split by default
(a study compares settings, and choices are made on validation), the test split only with an
explicit ``--split test``, for the final row. Training never sees test scenes; it uses the
validation scenes for early stopping, calibration and thresholds (futures label training and
validation pairs), so validation scores are a fair criterion to select between candidates but
slightly optimistic for each (:mod:`vsg_sim.learning.selection`). :class:`StudyData` holds
one loaded set with the rows of the scored split and the reference predictors (ideal class
prior, activity-blind oracle, Bayes oracle); every run (:func:`score_run`) records its (M, 3)
scores on those rows, training time and peak RSS. A study plans
all its runs as :class:`StudyTask` s and runs them once through the runtime
(:func:`run_study`): each finished run is journalled in ``out/.study-TABLE-run/``, ``resume``
continues an interrupted study (training is bit-identical on one torch thread, so a resumed
study has the numbers of an uninterrupted one), and the outputs appear as one set.

Peak RSS is the high-water mark of this process during the run (the runtime's
:func:`~vsg_sim.runtime.peak_rss_mb`, reset before the run; where that is not possible, the
process's lifetime peak, marked so): it includes the loaded data set.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from torch_geometric.data import Data

from vsg_sim.data.scene import Dataset
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.learning.dataset import PairKey, TrainingError, scene_graphs
from vsg_sim.learning.embedding import EmbeddingConfig
from vsg_sim.learning.evaluation import truth_mapping
from vsg_sim.learning.expected import ExpectedConfig, TruthRows
from vsg_sim.learning.experiments.runs import seed_everything
from vsg_sim.learning.inference import predict_graphs
from vsg_sim.learning.oracles import (
    blind_oracle_scenes,
    ideal_prior_scenes,
    scores_on_graphs,
)
from vsg_sim.learning.sampled_outcomes import load_sampled_outcomes
from vsg_sim.learning.selection import (
    DEFAULT_SETTING,
    check_split,
    setting_record,
    training_selection,
)
from vsg_sim.learning.training import TrainConfig, train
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
from vsg_sim.synth import SampledOutcomes, load_ground_truth

#: Bump when a change of the code changes the numbers a journalled run holds.
STUDY_VERSION = 2
#: The training setting the studies default to (:data:`vsg_sim.learning.selection.DEFAULT_SETTING`;
#: where it was chosen: ``DEFAULT_SETTING_SELECTED_ON``).
BEST_FUTURES: int = DEFAULT_SETTING["futures"]
BEST_PAIRS: str = DEFAULT_SETTING["pairs"]
BEST_EDGE_RELATIONS: str = DEFAULT_SETTING["edge_relations"]
#: The reference predictors' row names.
IDEAL_PRIOR = "ideal_class_prior"
BLIND_ORACLE = "activity_blind_oracle"
ORACLE = "bayes_oracle"


@dataclass(frozen=True)
class StudyPlan:
    """What a study trains and how it scores.

    Attributes:
        seeds: training seeds (they also seed the futures).
        epochs, patience: the training budget.
        futures: labels per training reference pair (the setting; the futures study varies
            it).
        pairs: training pairs, ``"reference"`` or ``"all"``.
        edge_relations: the embedding's ``edge_relations``.
        expected: Monte Carlo and bootstrap settings.
        split: the split whose reference -> rescan pairs every run is scored on:
            ``"validation"`` (default: to compare and choose) or ``"test"`` (the final row).
        quick: the ``--quick`` budget (recorded).
        extra: ``data`` / ``command`` for the outputs.
    """

    seeds: tuple[int, ...] = (0, 1, 2)
    epochs: int = TrainConfig.epochs
    patience: int = TrainConfig.patience
    futures: int = BEST_FUTURES
    pairs: str = BEST_PAIRS
    edge_relations: str = BEST_EDGE_RELATIONS
    expected: ExpectedConfig = field(default_factory=ExpectedConfig)
    split: str = "validation"
    quick: bool = False
    extra: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.seeds:
            raise ValueError("StudyPlan.seeds needs at least one seed")
        check_split(self.split, "StudyPlan.split")
        self.config("deltavsg", self.seeds[0])  # TrainConfig validates the setting

    def config(self, model: str, seed: int, futures: int | None = None) -> TrainConfig:
        """The TrainConfig of ``model`` at this plan's setting (``futures`` overrides K)."""
        emb = replace(EmbeddingConfig(), edge_relations=self.edge_relations)  # type: ignore[arg-type]
        return TrainConfig(
            model=model,
            embedding=emb,
            epochs=self.epochs,
            patience=self.patience,
            futures=self.futures if futures is None else futures,
            pairs=self.pairs,  # type: ignore[arg-type]
            seed=seed,
        )

    def setting(self) -> str:
        """One line naming the training setting."""
        return (
            f"K = {self.futures} futures per training reference pair, pairs={self.pairs}, "
            f"edge_relations={self.edge_relations}, up to {self.epochs} epochs (patience "
            f"{self.patience}), seeds {list(self.seeds)}"
        )

    def provenance(self, data: StudyData, candidates: Sequence[str]) -> dict[str, Any]:
        """The fields every study document records: the scored split, what was chosen where
        (``selected_on``: each run's epoch, calibration and thresholds, on validation), where
        the training setting came from, and the candidates compared."""
        return {
            "split": data.split,
            "selected_on": "validation",
            "selection": training_selection(self.config("deltavsg", self.seeds[0])),
            **setting_record(
                {
                    "futures": self.futures,
                    "pairs": self.pairs,
                    "edge_relations": self.edge_relations,
                }
            ),
            "candidates": list(candidates),
        }


@dataclass
class StudyData:
    """One loaded synthetic set: the scored split's rows, reference predictors and futures per
    seed."""

    root: Path
    dataset: Dataset
    taxonomy: Taxonomy
    rows: TruthRows
    keys: list[PairKey]
    graphs: list[Data]  # the scored split's reference -> rescan graphs behind ``rows``
    references: dict[str, np.ndarray]
    config_text: str
    split: str = "validation"
    _futures: dict[int, SampledOutcomes] = field(default_factory=dict)

    def futures(self, count: int, seed: int) -> SampledOutcomes:
        """At least ``count`` futures per pair of the training and validation scenes."""
        have = self._futures.get(seed)
        if have is None or have.count < count:
            ids = [
                s.scene_id
                for s in (*self.dataset.split("train"), *self.dataset.split("validation"))
            ]
            self._futures[seed] = load_sampled_outcomes(self.root, count, seed, scenes=ids)
        return self._futures[seed]


def load_study_data(
    root: Path, dataset: Dataset, taxonomy: Taxonomy, split: str = "validation"
) -> StudyData:
    """The rows (reference -> rescan pairs of ``split``) and reference predictors of the
    synthetic set ``root`` (``dataset`` is its loaded content).

    Raises:
        TrainingError: not a synthetic set, or no scenes of ``split`` (the validation rows
            must be the data set's own validation scenes, the ones every run stops on).
    """
    from vsg_sim.synth import CONFIG_FILE

    check_split(split)
    try:
        config_text = (Path(root) / CONFIG_FILE).read_text(encoding="utf-8")
    except OSError as exc:
        raise TrainingError(f"{root}: the studies need a synthetic data set ({exc})") from None
    synth_truth = load_ground_truth(root)
    mapping = truth_mapping(synth_truth)
    scenes = dataset.split(split)  # type: ignore[arg-type]
    if not scenes:
        raise TrainingError(
            f"{root}: no {split} scenes (3RScan type {split!r}) to score on"
            + (
                "; pass --split test or a data set with validation scenes"
                if split != "test"
                else ""
            )
        )
    # any embedding will do: the rows only need labels, true probabilities and classes
    from vsg_sim.learning.embedding import fit_embedding

    spec = fit_embedding([s.reference for s in scenes], taxonomy, EmbeddingConfig())
    graphs, keys = scene_graphs(scenes, spec, None, mapping, reference_source_only=True)
    rows = TruthRows.from_graphs(graphs, [k.scene_id for k in keys])
    references = {
        IDEAL_PRIOR: scores_on_graphs(graphs, keys, ideal_prior_scenes(dataset, synth_truth)),
        BLIND_ORACLE: scores_on_graphs(graphs, keys, blind_oracle_scenes(root, taxonomy)),
        ORACLE: rows.p_true,
    }
    return StudyData(
        Path(root), dataset, taxonomy, rows, keys, graphs, references, config_text, split
    )


@dataclass(frozen=True)
class RunScores:
    """One trained run scored on the study's rows (the scored split's reference pairs), and on
    the rows of each further data set of :attr:`StudyTask.score_on`."""

    scores: np.ndarray  # (M, 3) in the row order of StudyData.rows
    seconds: float
    peak_rss_mb: float
    peak_rss_scope: str  # "run" or "process"
    epochs_run: int
    best_epoch: int
    train_pairs: int
    journalled: bool = False  # read from an earlier run's journal (``--resume``)
    #: (M_j, 3) scores on the rows of ``StudyTask.score_on[j]`` (its own row order)
    scores_on: tuple[np.ndarray, ...] = ()

    def to_json(self) -> dict[str, Any]:
        d: dict[str, Any] = {f.name: getattr(self, f.name) for f in fields(self)}
        d["scores"] = array_to_json(self.scores)
        d.pop("journalled")
        if self.scores_on:
            d["scores_on"] = [array_to_json(a) for a in self.scores_on]
        else:
            d.pop("scores_on")  # the journals of single-set studies stay as they were
        return d

    @staticmethod
    def from_json(d: Mapping[str, Any]) -> RunScores:
        on = tuple(array_from_json(a) for a in d.get("scores_on", ()))
        return RunScores(
            **{**d, "scores": array_from_json(d["scores"]), "journalled": True, "scores_on": on}
        )


@dataclass(frozen=True)
class StudyTask:
    """One training run of a study: a configuration with its seed on a data set, scored on
    that set's rows and on the rows of every data set of ``score_on`` (other roots: a model
    trained at one generator setting scored at another)."""

    root: str
    config: TrainConfig
    score_on: tuple[str, ...] = ()

    @property
    def key(self) -> str:
        """``model-sSEED-HASH``: readable, and unique over the data set(s) and the config (a
        task without ``score_on`` has the key it had before the field existed)."""
        body: dict[str, Any] = {"root": self.root, "train": self.config.to_dict()}
        if self.score_on:
            body["score_on"] = list(self.score_on)
        doc = json.dumps(body, sort_keys=True)
        digest = hashlib.sha256(doc.encode()).hexdigest()[:16]
        return f"{self.config.model}-s{self.config.seed}-{digest}"


class StudyContext:
    """The study data of every data set a study trains on (loaded once per process)."""

    def __init__(self, default: StudyData) -> None:
        self._data: dict[str, StudyData] = {str(default.root): default}
        self.taxonomy = default.taxonomy
        self.split = default.split

    def data(self, root: str | Path) -> StudyData:
        """The study data of ``root`` (loaded on first use)."""
        from vsg_sim.data.reader import load_dataset

        key = str(root)
        if key not in self._data:
            self._data[key] = load_study_data(
                Path(root), load_dataset(Path(root), self.taxonomy), self.taxonomy, self.split
            )
        return self._data[key]


def variant_root(default_root: Path, log: Callable[[str], None], **changes: float) -> str:
    """The root of the synthetic set of ``default_root``'s config with ``changes`` (fields of
    :class:`vsg_sim.synth.SynthConfig`, e.g. ``context_strength=2.0``): ``default_root``
    itself when nothing changes, else the cached set (generated on first use)."""
    from vsg_sim.synth import SynthConfig, cached_dataset_root, read_config

    base = read_config(default_root)
    cfg = SynthConfig.from_json(base.to_json() | dict(changes))
    if cfg == base:
        return str(default_root)
    said = ", ".join(f"{k} = {v:g}" for k, v in changes.items())
    log(f"data set at {said} (generated on first use into the cache)")
    return str(cached_dataset_root(cfg))


def score_run(context: StudyContext, task: StudyTask) -> RunScores:
    """Train ``task``'s config on its data set and score it on the rows of the scored split
    (of its own set, then of every set of ``task.score_on``)."""
    data = context.data(task.root)
    config = task.config
    seed_everything(config.seed)
    futures = data.futures(config.futures - 1, config.seed) if config.futures > 1 else None
    scope = "run" if reset_peak_rss() else "process"
    t0 = time.perf_counter()
    res = train(data.dataset, data.taxonomy, config, futures=futures)
    assert res.splits is not None
    graphs, keys = scene_graphs(
        getattr(res.splits, data.split), res.spec, config.labels, reference_source_only=True
    )
    _check_rows(keys, data, task.root)
    scores_on = []
    for root in task.score_on:  # the same model on the rows of another set
        other = context.data(root)
        scenes = other.dataset.split(other.split)  # type: ignore[arg-type]
        on_graphs, on_keys = scene_graphs(
            scenes, res.spec, config.labels, reference_source_only=True
        )
        _check_rows(on_keys, other, root)
        scores_on.append(predict_graphs(res.model, on_graphs).prob)
    return RunScores(
        scores=predict_graphs(res.model, graphs).prob,
        seconds=time.perf_counter() - t0,
        peak_rss_mb=peak_rss_mb(),
        peak_rss_scope=scope,
        epochs_run=len(res.history),
        best_epoch=res.best_epoch,
        train_pairs=res.num_train_pairs,
        scores_on=tuple(scores_on),
    )


def _check_rows(keys: Sequence[PairKey], data: StudyData, root: str) -> None:
    if [(k.scene_id, k.target_id) for k in keys] != [(k.scene_id, k.target_id) for k in data.keys]:
        raise TrainingError(f"{root}: the run's {data.split} pairs differ from the study's rows")


def _same(context: StudyContext) -> StudyContext:
    return context


#: The journal form of study runs and their scores.
STUDY_CODEC: TaskCodec[StudyTask, RunScores] = TaskCodec(
    key=lambda t: t.key,
    task_to_json=lambda t: (
        {"root": t.root, "config": t.config.to_dict()}
        | ({"score_on": list(t.score_on)} if t.score_on else {})
    ),
    task_from_json=lambda d: StudyTask(
        str(d["root"]), TrainConfig.from_dict(d["config"]), tuple(d.get("score_on", ()))
    ),
    result_to_json=lambda _t, r: r.to_json(),
    result_from_json=RunScores.from_json,
)


@dataclass(frozen=True)
class StudyRun:
    """How a study runs: its output folder, progress, log and resume."""

    out: Path
    progress: bool = True
    log: Callable[[str], None] = lambda _m: None
    resume: bool = False
    restart: bool = False


def run_study(
    table: str,
    context: StudyContext,
    tasks: Sequence[StudyTask],
    how: StudyRun,
    outputs: Sequence[str],
    write: Callable[[Path, list[RunScores]], dict[str, Any]],
) -> dict[str, Any]:
    """Run every task of a study once (journalled, resumable), then ``write(folder, runs)``
    its outputs (``runs`` in task order) into the staging folder and commit them as one set.

    Returns:
        what ``write`` returned (the study's results document).
    """
    roots = sorted({r for t in tasks for r in (t.root, *t.score_on)})
    config_hash, options = fingerprint(
        {
            "study": table,
            "version": STUDY_VERSION,
            "split": context.split,
            "tasks": [STUDY_CODEC.task_to_json(t) for t in tasks],
            "data": {r: json.loads(context.data(r).config_text) for r in roots},
        }
    )
    with SignalGuard() as guard, RunFolder(how.out, f"study-{table}", outputs) as folder:
        run = run_journalled(
            folder,
            work=Work(context, _same, score_run),
            plan=lambda: list(tasks),
            codec=STUDY_CODEC,
            config_hash=config_hash,
            options=options,
            executor=LocalExecutor(),  # the studies share one in-memory data set per root
            guard=guard,
            resume=how.resume,
            restart=how.restart,
            progress=how.progress,
            unit="run",
            on_outcome=lambda task, r: how.log(_run_line(table, task, r)),
        )
        runs = [
            replace(run.results[t.key], journalled=t.key in run.resumed_keys) for t in run.tasks
        ]
        result = write(folder.new_staging(), runs)
        with guard.critical():
            folder.commit(run.run_id, config_hash)
    return result


def _run_line(table: str, task: StudyTask, r: RunScores) -> str:
    cfg = task.config
    return (
        f"{table}: {cfg.model} K={cfg.futures} seed {cfg.seed}: {r.epochs_run} epochs in "
        f"{r.seconds:.0f} s, peak RSS {r.peak_rss_mb:.0f} MB"
    )
