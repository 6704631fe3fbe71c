"""Which executor runs a job's tasks: :class:`ExecutorConfig` (the ``--executor``,
``--workers`` and ``--address`` flags of ``benchmark`` and ``experiments``)."""

from __future__ import annotations

from dataclasses import dataclass

from vsg_sim.runtime.workers import ExecutorError

EXECUTORS: tuple[str, ...] = ("local", "ray")
#: Re-runs of a task whose worker process died (killed, out of memory, a lost node), for both
#: executors (Ray's ``max_retries``; the local pool's own count); then the run stops with
#: :class:`~vsg_sim.runtime.WorkerDied` and keeps its journal.
MAX_RETRIES = 3


@dataclass(frozen=True)
class ExecutorConfig:
    """Which executor runs the tasks.

    Attributes:
        kind: ``local`` (this process, or a pool of local processes) or ``ray``.
        workers: local processes or Ray tasks at a time; ``None``: the command's default
            locally, every CPU of the Ray instance or cluster.
        address: Ray cluster address (``None``: start a local Ray instance); ``ray`` only.
    """

    kind: str = "local"
    workers: int | None = None
    address: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in EXECUTORS:
            raise ExecutorError(
                f"unknown executor {self.kind!r}; choose among {', '.join(EXECUTORS)}"
            )
        if self.workers is not None and self.workers < 1:
            raise ExecutorError(f"workers must be >= 1, got {self.workers}")
        if self.address and self.kind != "ray":
            raise ExecutorError(f"--address {self.address} needs the ray executor (--executor ray)")
