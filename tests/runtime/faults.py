"""A test-only fault: a task that SIGKILLs its own worker process, once or every time.

:class:`FaultyExecutor` wraps a real executor and the job's :class:`~vsg_sim.runtime.Work`:
the chosen task (by its ``index``) runs, then kills the worker process that ran it before
its result is sent back, as a crash or the OOM killer would. ``marker`` is a file that gets
one line per death: with ``always=False`` the task dies only while it does not exist (the
first time). It never kills the test process itself (an in-process executor).
"""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vsg_sim.runtime import Executor, Outcome, Work


@dataclass(frozen=True)
class Fault:
    index: int  #: the task (its ``index`` attribute) that kills its worker
    marker: str  #: one line per death
    always: bool = False
    test_pid: int = 0  #: the test process: never killed

    def deaths(self) -> int:
        try:
            return Path(self.marker).read_text().count("\n")
        except FileNotFoundError:
            return 0


def _faulty_setup(spec: tuple[Work[Any, Any, Any, Any], Fault]) -> tuple[Any, Any, Fault]:
    work, fault = spec
    return work.setup(work.spec), work.run, fault


def _faulty_run(context: tuple[Any, Any, Fault], task: Any) -> Any:
    inner, run, fault = context
    result = run(inner, task)  # the task runs; its worker dies before the result is sent
    pid = os.getpid()
    if getattr(task, "index", None) == fault.index and pid != fault.test_pid:
        if fault.always or not os.path.exists(fault.marker):
            with open(fault.marker, "a") as f:
                f.write(f"{pid}\n")
            os.kill(pid, signal.SIGKILL)
    return result


class FaultyExecutor:
    """``inner`` with ``fault`` injected into every job it runs."""

    def __init__(self, inner: Executor, fault: Fault) -> None:
        self.inner = inner
        self.fault = fault

    def describe(self) -> dict[str, Any]:
        return self.inner.describe()

    def map(self, work: Work[Any, Any, Any, Any], tasks: Sequence[Any]) -> Iterator[Outcome]:
        yield from self.inner.map(Work((work, self.fault), _faulty_setup, _faulty_run), tasks)


def fault(tmp: Path, index: int, always: bool = False) -> Fault:
    return Fault(index, str(tmp / f"died-{index}"), always, os.getpid())
