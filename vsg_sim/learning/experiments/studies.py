"""Shared machinery of the studies behind ``experiments --table expected|futures|context``.

A study trains configurations (:class:`StudyPlan` sets the training setting) on a synthetic
set and scores each run with the expected metrics of :mod:`vsg_sim.learning.expected` on the
TEST reference -> rescan pairs, the written real-format split (futures only ever label
training and validation pairs). :class:`StudyData` holds one loaded set with its test rows and
the reference predictors (ideal class prior, activity-blind oracle, Bayes oracle); every run
(:func:`run_scored`) records its (M, 3) test scores, training time and peak RSS, and with a
journal folder it is written there as it finishes and read back instead of retrained (same
data config, training config and seed: the same numbers, since training is bit-identical on
one torch thread), so an interrupted study resumes and tables share runs.

Peak RSS is the high-water mark of this process during the run (``/proc/self/status`` VmHWM,
reset before the run through ``/proc/self/clear_refs``; where that is not possible, the
process's lifetime peak, marked so): it includes the loaded data set.
"""

from __future__ import annotations

import hashlib
import json
import resource
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from torch_geometric.data import Data

from vsg_sim.data.fileio import atomic_write_bytes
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
from vsg_sim.learning.training import TrainConfig, train
from vsg_sim.synth import SampledOutcomes, load_ground_truth

#: Bump when a change of the code changes the numbers a journalled run holds.
JOURNAL_VERSION = 1
#: The training setting the studies default to (measured best on seed 0, README).
BEST_FUTURES = 64
BEST_PAIRS = "reference"
BEST_EDGE_RELATIONS = "both"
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
        quick: the ``--quick`` budget (recorded).
        journal: folder of journalled runs (``None``: none).
        extra: ``data`` / ``command`` for the outputs.
    """

    seeds: tuple[int, ...] = (0, 1, 2)
    epochs: int = TrainConfig.epochs
    patience: int = TrainConfig.patience
    futures: int = BEST_FUTURES
    pairs: str = BEST_PAIRS
    edge_relations: str = BEST_EDGE_RELATIONS
    expected: ExpectedConfig = field(default_factory=ExpectedConfig)
    quick: bool = False
    journal: Path | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.seeds:
            raise ValueError("StudyPlan.seeds needs at least one seed")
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


@dataclass
class StudyData:
    """One loaded synthetic set: test rows, reference predictors and futures per seed."""

    root: Path
    dataset: Dataset
    taxonomy: Taxonomy
    rows: TruthRows
    keys: list[PairKey]
    graphs: list[Data]  # the test reference -> rescan graphs behind ``rows``
    references: dict[str, np.ndarray]
    config_text: str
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


def load_study_data(root: Path, dataset: Dataset, taxonomy: Taxonomy) -> StudyData:
    """The test rows and reference predictors of the synthetic set ``root`` (``dataset`` is
    its loaded content)."""
    from vsg_sim.synth import CONFIG_FILE

    try:
        config_text = (Path(root) / CONFIG_FILE).read_text(encoding="utf-8")
    except OSError as exc:
        raise TrainingError(f"{root}: the studies need a synthetic data set ({exc})") from None
    synth_truth = load_ground_truth(root)
    mapping = truth_mapping(synth_truth)
    scenes = dataset.split("test")
    if not scenes:
        raise TrainingError(f"{root}: no test scenes to score on")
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
    return StudyData(Path(root), dataset, taxonomy, rows, keys, graphs, references, config_text)


@dataclass(frozen=True)
class RunScores:
    """One trained run scored on the test reference -> rescan pairs."""

    scores: np.ndarray  # (M, 3) in the row order of StudyData.rows
    seconds: float
    peak_rss_mb: float
    peak_rss_scope: str  # "run" or "process"
    epochs_run: int
    best_epoch: int
    train_pairs: int
    journalled: bool = False


def reset_peak_rss() -> bool:
    """Reset this process's RSS high-water mark (Linux); False where that is not possible."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def peak_rss_mb() -> float:
    """This process's RSS high-water mark in MB (VmHWM; else ``ru_maxrss``)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def journal_key(data: StudyData, config: TrainConfig) -> str:
    doc = {
        "journal": JOURNAL_VERSION,
        "data": json.loads(data.config_text),
        "train": config.to_dict(),
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()[:20]


def run_scored(data: StudyData, config: TrainConfig, journal: Path | None = None) -> RunScores:
    """Train ``config`` on ``data`` and score it on the test rows (or read the journal)."""
    path = (
        journal / f"{config.model}-s{config.seed}-{journal_key(data, config)}.npz"
        if journal
        else None
    )
    if path is not None and path.is_file():
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
            scores = np.asarray(z["scores"], dtype=np.float64)
        if scores.shape == data.rows.p_true.shape:
            return RunScores(scores=scores, journalled=True, **meta)
    seed_everything(config.seed)
    futures = data.futures(config.futures - 1, config.seed) if config.futures > 1 else None
    scope = "run" if reset_peak_rss() else "process"
    t0 = time.perf_counter()
    res = train(data.dataset, data.taxonomy, config, futures=futures)
    assert res.splits is not None
    graphs, keys = scene_graphs(
        res.splits.test, res.spec, config.labels, reference_source_only=True
    )
    if [(k.scene_id, k.target_id) for k in keys] != [(k.scene_id, k.target_id) for k in data.keys]:
        raise TrainingError("the run's test pairs differ from the study's rows")
    scores = predict_graphs(res.model, graphs).prob
    out = RunScores(
        scores=scores,
        seconds=time.perf_counter() - t0,
        peak_rss_mb=peak_rss_mb(),
        peak_rss_scope=scope,
        epochs_run=len(res.history),
        best_epoch=res.best_epoch,
        train_pairs=res.num_train_pairs,
    )
    if path is not None:
        import io

        meta = {
            k: getattr(out, k)
            for k in (
                "seconds",
                "peak_rss_mb",
                "peak_rss_scope",
                "epochs_run",
                "best_epoch",
                "train_pairs",
            )
        }
        buf = io.BytesIO()
        np.savez(buf, scores=scores.astype(np.float64), meta=np.array(json.dumps(meta)))
        atomic_write_bytes(path, buf.getvalue())
    return out


def run_all(
    data: StudyData,
    configs: list[TrainConfig],
    plan: StudyPlan,
    progress: bool,
    log: Callable[[str], None],
    desc: str,
) -> list[RunScores]:
    """:func:`run_scored` for every config, with a progress bar and one line per run."""
    from tqdm.auto import tqdm

    out = []
    bar = tqdm(configs, desc=desc, unit="run", disable=not progress)
    for cfg in bar:
        bar.set_postfix_str(f"{cfg.model} K={cfg.futures} seed {cfg.seed}")
        r = run_scored(data, cfg, plan.journal)
        out.append(r)
        with tqdm.external_write_mode():
            log(
                f"{desc}: {cfg.model} K={cfg.futures} seed {cfg.seed}: "
                + (
                    "journalled"
                    if r.journalled
                    else f"{r.epochs_run} epochs in {r.seconds:.0f} s, peak RSS {r.peak_rss_mb:.0f} MB"
                )
            )
    bar.close()
    return out
