"""A job's tasks through an executor, each result journalled as it finishes: the one resume.

:func:`run_journalled` is what the benchmark, the paper's tables and the studies share. In an
owned :class:`~vsg_sim.runtime.run_folder.RunFolder` it opens the journal (a new one with the
planned tasks, or, with ``resume``, the one of an interrupted or finished run with the same
fingerprint), runs the tasks the journal lacks through the executor, appends each result
before the next is counted (inside :meth:`SignalGuard.critical`, so a Ctrl-C never cuts a line)
and returns every result, decoded from its journal form whether it ran now or earlier: a
resumed run gives exactly the figures of an uninterrupted one. The job then writes its outputs
into ``folder.new_staging()`` and commits them as one set (:meth:`RunFolder.commit`).

SIGINT / SIGTERM (through the caller's :class:`~vsg_sim.runtime.SignalGuard`) stop the
workers and raise :class:`~vsg_sim.runtime.RunInterrupted` saying how many tasks are kept and
how to continue.
"""

from __future__ import annotations

import json
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from vsg_sim.runtime.executor import Executor, Outcome, Work, WorkerDied
from vsg_sim.runtime.journal import (
    JournalError,
    JournalState,
    JournalWriter,
    TaskRecord,
    check_same_run,
    new_header,
)
from vsg_sim.runtime.run_folder import RunFolder
from vsg_sim.runtime.signals import RunInterrupted, SignalGuard

T = TypeVar("T")
R = TypeVar("R")

__all__ = ["JournalledRun", "TaskCodec", "run_journalled"]


@dataclass(frozen=True)
class TaskCodec(Generic[T, R]):
    """How a job's tasks and results are written to the journal (JSON) and read back.

    Attributes:
        key: a task's unique key (the journal's record key).
        task_to_json, task_from_json: a task in the header's task list.
        result_to_json: ``(task, result) -> JSON``; floats at full precision.
        result_from_json: the inverse; every result the job uses comes through it.
    """

    key: Callable[[T], str]
    task_to_json: Callable[[T], Any]
    task_from_json: Callable[[Any], T]
    result_to_json: Callable[[T, R], Any]
    result_from_json: Callable[[Any], R]


@dataclass
class JournalledRun(Generic[T, R]):
    """Every task of the run with its result, as the journal holds them.

    Attributes:
        tasks: the planned tasks, in plan order.
        results: key -> decoded result, for every task.
        records: key -> the journal record (worker, seconds).
        resumed_keys: tasks whose results came from an earlier run's journal.
        run_id: the id of the run (kept across resumes).
        journal: the live journal's path.
    """

    tasks: list[T]
    results: dict[str, R]
    records: dict[str, TaskRecord]
    resumed_keys: frozenset[str]
    run_id: str
    journal: Any

    @property
    def resumed(self) -> int:
        """How many tasks came from an earlier run's journal."""
        return len(self.resumed_keys)

    def ordered(self, key: Callable[[T], str]) -> list[R]:
        """The results in plan order."""
        return [self.results[key(t)] for t in self.tasks]


def run_journalled(
    folder: RunFolder,
    *,
    work: Work[Any, Any, T, R],
    plan: Callable[[], Sequence[T]],
    codec: TaskCodec[T, R],
    config_hash: str,
    options: dict[str, Any],
    executor: Executor,
    guard: SignalGuard,
    resume: bool = False,
    restart: bool = False,
    progress: bool = True,
    unit: str = "task",
    on_outcome: Callable[[T, R], None] | None = None,
) -> JournalledRun[T, R]:
    """Run the tasks the journal lacks; return every task's result (see the module docstring).

    Args:
        folder: the entered run folder.
        work: what the tasks run.
        plan: the tasks of a new run (not called when resuming: they come from the journal).
        codec: the journal form of tasks and results.
        config_hash, options: the run's fingerprint (:func:`~vsg_sim.runtime.journal.fingerprint`).
        executor: where the tasks run.
        guard: the caller's signal guard.
        resume: continue the journal in ``folder`` (its options must be the same).
        restart: discard an interrupted run in ``folder`` instead of refusing to start.
        progress: show a progress bar.
        unit: what a task is, in messages and the bar (``pair``, ``run``).
        on_outcome: called with each task finished now and its decoded result (for logs).

    Raises:
        JournalError: nothing to resume, another run's options, a damaged journal, or an
            interrupted run in the folder without ``resume`` / ``restart``.
        RunInterrupted: a signal; finished tasks are kept.
    """
    from tqdm.auto import tqdm

    if resume and restart:
        raise JournalError("resume and restart exclude each other")
    state, writer = _open(folder, plan, codec, config_hash, options, resume, restart, unit)
    tasks = [codec.task_from_json(t) for t in state.tasks]
    todo = [t for t in tasks if codec.key(t) not in state.records]
    resumed = frozenset(state.records)
    results = {k: codec.result_from_json(r.result) for k, r in state.records.items()}
    bar = tqdm(
        total=len(tasks), initial=len(resumed), desc=folder.job, unit=unit, disable=not progress
    )
    stream = executor.map(work, todo)
    try:
        for outcome in stream:
            key, result = _journal(outcome, codec, state, writer, guard)
            results[key] = result
            bar.update()
            if on_outcome is not None:
                with tqdm.external_write_mode():
                    on_outcome(outcome.task, result)
    except RunInterrupted as exc:
        exc.detail = (
            f"{len(state.records)} of {len(tasks)} {unit}s finished and are kept in "
            f"{state.path}; run the same command with --resume to continue"
        )
        raise
    except WorkerDied as exc:
        raise WorkerDied(
            f"{exc}; {len(state.records)} of {len(tasks)} {unit}s finished and are kept in "
            f"{state.path}; run the same command with --resume to continue",
            exc.tasks,
        ) from None
    finally:
        close = getattr(stream, "close", None)
        if close is not None:
            close()  # stops the workers if the loop ended early
        writer.close()
        bar.close()
    return JournalledRun(
        tasks, results, dict(state.records), resumed, str(state.header["run_id"]), state.path
    )


def _open(
    folder: RunFolder,
    plan: Callable[[], Sequence[T]],
    codec: TaskCodec[T, R],
    config_hash: str,
    options: dict[str, Any],
    resume: bool,
    restart: bool,
    unit: str,
) -> tuple[JournalState, JournalWriter]:
    """The journal to continue (``resume``) or a new one with the planned tasks."""
    if resume:
        state = folder.unfinished() or folder.adopt_committed_journal()
        if state is None:
            raise JournalError(
                f"{folder.out}: nothing to resume (no journal of an earlier run); run without --resume"
            )
        check_same_run(state, config_hash, options)
        return state, JournalWriter(state.path, truncate_to=state.valid_bytes)
    old = folder.unfinished() if not restart and folder.live_journal.exists() else None
    if old is not None and old.records:  # a journal without a finished task keeps nothing
        raise JournalError(
            f"{folder.out} holds an interrupted run ({len(old.records)} of {len(old.tasks)} "
            f"{unit}s finished); --resume continues it, --restart discards it"
        )
    folder.discard_unfinished()
    tasks = [codec.task_to_json(t) for t in plan()]
    header = new_header(folder.job, config_hash, options, tasks, uuid.uuid4().hex)
    writer = JournalWriter.create(folder.live_journal, header)
    return JournalState(folder.live_journal, header), writer


def _journal(
    outcome: Outcome[T, R],
    codec: TaskCodec[T, R],
    state: JournalState,
    writer: JournalWriter,
    guard: SignalGuard,
) -> tuple[str, R]:
    """Append a finished task and return it as a resume would read it back."""
    key = codec.key(outcome.task)
    record = TaskRecord(
        key, codec.result_to_json(outcome.task, outcome.result), outcome.worker, outcome.wall_s
    )
    line = record.to_json()
    with guard.critical():
        writer.append(line)
        state.records[key] = TaskRecord.from_json(json.loads(json.dumps(line)))
    return key, codec.result_from_json(state.records[key].result)
