"""The paper's tables as tasks of the runtime: one task per distinct (configuration, seed).

Rows of different tables that train the same configuration (the default DeltaVSG is a row of
all four) share one task per seed. :func:`run_task` is pure in its inputs (a
:class:`RunContext` and a :class:`RunTask`), so where it runs does not change a number: the
runtime's executors run it in this process, in spawned local processes or as Ray tasks (the
context travels once; each task sets the torch thread count, and training seeds itself).
:data:`TASK_CODEC` is the journal form of tasks and results, so that ``--resume`` continues
an interrupted run (:func:`vsg_sim.runtime.run_journalled`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from vsg_sim.data.scene import Dataset
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.learning.dataset import TruthMapping
from vsg_sim.learning.experiments.runs import RunOutcome, oracle_outcome, run_one
from vsg_sim.learning.training import TrainConfig
from vsg_sim.runtime import TaskCodec, Work


@dataclass(frozen=True)
class RunContext:
    """What every task reads: the data set, its taxonomy, the ground truth, the budget."""

    dataset: Dataset
    taxonomy: Taxonomy
    truth: TruthMapping | None
    max_train_pairs: int | None
    threads: int = 1


@dataclass(frozen=True)
class RunTask:
    """One training run.

    Attributes:
        key: :func:`~vsg_sim.learning.experiments.plan.config_key` of the configuration.
        label: the table rows it serves (for logs).
        config: the configuration with its seed.
        keep_predictions: keep the test predictions (for the figures).
        with_oracle: also score the Bayes oracle on this run's splits (once per seed).
    """

    key: str
    label: str
    config: TrainConfig
    keep_predictions: bool
    with_oracle: bool

    @property
    def task_key(self) -> str:
        """The task's key in the journal: configuration and seed."""
        return f"{self.key}|seed={self.config.seed}"


@dataclass
class TaskResult:
    """A finished task: the run's outcome and the oracle's (if asked)."""

    outcome: RunOutcome
    oracle: RunOutcome | None


def run_task(context: RunContext, task: RunTask) -> TaskResult:
    """Train and score one configuration (and the oracle on its splits, if asked)."""
    import torch

    torch.set_num_threads(context.threads)
    outcome, res = run_one(
        context.dataset,
        context.taxonomy,
        task.config,
        context.truth,
        context.max_train_pairs,
        task.keep_predictions,
    )
    oracle = (
        oracle_outcome(res, context.truth)
        if task.with_oracle and context.truth is not None
        else None
    )
    return TaskResult(outcome, oracle)


def same_context(context: RunContext) -> RunContext:
    """The executor's set-up: the context is the spec (it holds the loaded data set)."""
    return context


def run_work(context: RunContext) -> Work[RunContext, RunContext, RunTask, TaskResult]:
    """The tasks' :class:`~vsg_sim.runtime.Work`."""
    return Work(context, same_context, run_task)


def _task_to_json(t: RunTask) -> dict[str, Any]:
    return {
        "key": t.key,
        "label": t.label,
        "config": t.config.to_dict(),
        "keep_predictions": t.keep_predictions,
        "with_oracle": t.with_oracle,
    }


def _task_from_json(d: dict[str, Any]) -> RunTask:
    return RunTask(
        str(d["key"]),
        str(d["label"]),
        TrainConfig.from_dict(d["config"]),
        bool(d["keep_predictions"]),
        bool(d["with_oracle"]),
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
