"""The paper's tables as tasks of the runtime: one task per distinct (configuration, seed).

Rows of different tables that train the same configuration (the default DeltaVSG is a row of
all four) share one task per seed. :func:`run_task` is pure in its inputs (a
:class:`RunContext` and a :class:`RunTask`), so where it runs does not change a number: the
runtime's executors run it in this process, in spawned local processes or as Ray tasks (the
context travels once; each task sets the torch thread count, and training seeds itself).
:data:`TASK_CODEC` is the journal form of tasks and results, so that ``--resume`` continues
an interrupted run (:func:`vsg_sim.runtime.run_journalled`).

Replication over data sets (``--data-seeds``): a task also names its ``data_seed``, and the
context holds the root of every data seed's synthetic set instead of one loaded data set;
each worker process loads a data set when a task first needs it and keeps the last one
(:class:`TaskContext`; the tasks are planned data seed by data seed, so each set is loaded
about once per worker).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vsg_sim.data.scene import Dataset
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.learning.dataset import TruthMapping
from vsg_sim.learning.experiments.runs import RunOutcome, oracle_outcome, run_one
from vsg_sim.learning.training import TrainConfig
from vsg_sim.runtime import TaskCodec, Work


@dataclass(frozen=True)
class RunContext:
    """What every task reads: the data set, its taxonomy, the ground truth, the budget.

    Attributes:
        dataset, truth: the one data set and its ground truth (``dataset`` None: the tasks
            name a data seed of ``roots``).
        split: the split every run is scored on (``"test"``: the paper's tables).
        roots: data seed -> data set root (replication over data sets).
    """

    dataset: Dataset | None
    taxonomy: Taxonomy
    truth: TruthMapping | None
    max_train_pairs: int | None
    threads: int = 1
    split: str = "test"
    roots: Mapping[int, str] = field(default_factory=dict)


@dataclass(frozen=True)
class RunTask:
    """One training run.

    Attributes:
        key: :func:`~vsg_sim.learning.experiments.plan.config_key` of the configuration.
        label: the table rows it serves (for logs).
        config: the configuration with its seed.
        keep_predictions: keep the test predictions (for the figures).
        with_oracle: also score the Bayes oracle on this run's splits (once per seed).
        data_seed: the data set of the run (replication; ``None``: the run's one data set).
    """

    key: str
    label: str
    config: TrainConfig
    keep_predictions: bool
    with_oracle: bool
    data_seed: int | None = None

    @property
    def task_key(self) -> str:
        """The task's key in the journal: configuration, seed (and data seed)."""
        key = f"{self.key}|seed={self.config.seed}"
        return key if self.data_seed is None else f"{key}|data={self.data_seed}"


@dataclass
class TaskResult:
    """A finished task: the run's outcome and the oracle's (if asked)."""

    outcome: RunOutcome
    oracle: RunOutcome | None


class TaskContext:
    """A worker's view of the :class:`RunContext`: the one data set, or (replication) the
    data set of the data seed a task names, loaded on first use; the last one is kept."""

    def __init__(self, spec: RunContext) -> None:
        self.spec = spec
        self._seed: int | None = None
        self._loaded: tuple[Dataset, TruthMapping | None] | None = None

    def data(self, data_seed: int | None) -> tuple[Dataset, TruthMapping | None]:
        """(data set, ground truth) of ``data_seed`` (``None``: the run's one data set)."""
        if data_seed is None:
            if self.spec.dataset is None:
                raise ValueError("a task without a data seed in a replicated run")
            return self.spec.dataset, self.spec.truth
        if self._loaded is None or self._seed != data_seed:
            from vsg_sim.data.reader import load_dataset
            from vsg_sim.learning.evaluation import load_truth

            if data_seed not in self.spec.roots:
                raise ValueError(f"no data set root for data seed {data_seed}")
            root = Path(self.spec.roots[data_seed])
            self._loaded = None  # free the previous set before loading the next
            self._loaded = (load_dataset(root, self.spec.taxonomy), load_truth(root))
            self._seed = data_seed
        return self._loaded


def run_task(context: TaskContext, task: RunTask) -> TaskResult:
    """Train and score one configuration (and the oracle on its splits, if asked)."""
    import torch

    spec = context.spec
    torch.set_num_threads(spec.threads)
    dataset, truth = context.data(task.data_seed)
    outcome, res = run_one(
        dataset,
        spec.taxonomy,
        task.config,
        truth,
        spec.max_train_pairs,
        task.keep_predictions,
        spec.split,
    )
    oracle = (
        oracle_outcome(res, truth, spec.split) if task.with_oracle and truth is not None else None
    )
    return TaskResult(outcome, oracle)


def open_context(spec: RunContext) -> TaskContext:
    """The executor's set-up, once per worker process."""
    return TaskContext(spec)


def run_work(context: RunContext) -> Work[RunContext, TaskContext, RunTask, TaskResult]:
    """The tasks' :class:`~vsg_sim.runtime.Work`."""
    return Work(context, open_context, run_task)


def _task_to_json(t: RunTask) -> dict[str, Any]:
    return {
        "key": t.key,
        "label": t.label,
        "config": t.config.to_dict(),
        "keep_predictions": t.keep_predictions,
        "with_oracle": t.with_oracle,
    } | ({} if t.data_seed is None else {"data_seed": t.data_seed})


def _task_from_json(d: dict[str, Any]) -> RunTask:
    return RunTask(
        str(d["key"]),
        str(d["label"]),
        TrainConfig.from_dict(d["config"]),
        bool(d["keep_predictions"]),
        bool(d["with_oracle"]),
        None if d.get("data_seed") is None else int(d["data_seed"]),
    )


def _result_to_json(_task: RunTask, r: TaskResult) -> dict[str, Any]:
    return {"outcome": r.outcome.to_json(), "oracle": r.oracle.to_json() if r.oracle else None}


def _result_from_json(d: dict[str, Any]) -> TaskResult:
    oracle = d.get("oracle")
    return TaskResult(
        RunOutcome.from_json(d["outcome"]), RunOutcome.from_json(oracle) if oracle else None
    )


#: The journal form of the paper's tasks and their results.
TASK_CODEC: TaskCodec[RunTask, TaskResult] = TaskCodec(
    key=lambda t: t.task_key,
    task_to_json=_task_to_json,
    task_from_json=_task_from_json,
    result_to_json=_result_to_json,
    result_from_json=_result_from_json,
)
