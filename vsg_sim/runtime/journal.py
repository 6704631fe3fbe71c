"""The run journal: one JSON line per finished task, appended and fsync'ed as tasks finish.

Line 1 is the header: the journal format, the job (``benchmark``, ``experiments``, a study),
the run's fingerprint (:func:`fingerprint`: a hash over every option that changes the results,
with the options themselves) and the planned tasks. Each later line is one finished task: its
key, its result as the job encoded it (floats at full precision), the worker that ran it and
its seconds. A job builds its outputs from these records whether a task ran now or in an
interrupted run, so a resumed run gives exactly the figures of an uninterrupted one.

Reading tolerates what a kill leaves: a last line without its newline is dropped (and cut off
before the next append); any other unreadable line is an error naming the file and line.
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from itertools import zip_longest
from pathlib import Path
from typing import Any

import numpy as np

from vsg_sim.data.fileio import OutputError, fsync_dir
from vsg_sim.runtime.workers import WorkerInfo

JOURNAL_KIND = "vsg_sim.runtime.journal"
JOURNAL_VERSION = 2

__all__ = [
    "JOURNAL_KIND",
    "JOURNAL_VERSION",
    "JournalError",
    "JournalState",
    "JournalWriter",
    "TaskRecord",
    "array_from_json",
    "array_to_json",
    "check_same_run",
    "differing_options",
    "file_digest",
    "fingerprint",
    "new_header",
    "read_journal",
]


class JournalError(ValueError):
    """A journal that cannot be read or resumed; the message names the file and the fix."""


def file_digest(path: Path | str) -> str | None:
    """sha256 of a file's bytes (``None`` if it cannot be read): an input in a fingerprint, so
    that a regenerated data set or a retrained model at the same path counts as another run."""
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def fingerprint(options: Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
    """``(hash, options)``: the options as JSON (tuples as lists, paths as text) and a sha256
    over their canonical text; the package version is added."""
    import vsg_sim

    doc = json.loads(json.dumps({**options, "vsg_sim_version": vsg_sim.__version__}, default=str))
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest(), doc


def array_to_json(a: np.ndarray | None) -> dict[str, Any] | None:
    """An array as JSON, exactly (dtype, shape and the raw bytes in base64): results with
    many numbers (per-object scores) stay compact in a journal line and come back bit-equal."""
    if a is None:
        return None
    arr = np.ascontiguousarray(a)
    return {
        "dtype": arr.dtype.str,
        "shape": list(arr.shape),
        "base64": base64.b64encode(arr.tobytes()).decode("ascii"),
    }


def array_from_json(d: dict[str, Any] | None) -> np.ndarray | None:
    """The inverse of :func:`array_to_json` (a writable copy)."""
    if d is None:
        return None
    raw = base64.b64decode(d["base64"])
    return np.frombuffer(raw, dtype=np.dtype(d["dtype"])).reshape(d["shape"]).copy()


@dataclass
class TaskRecord:
    """A journalled task: its key, its encoded result, the worker, the task's seconds."""

    key: str
    result: Any
    worker: WorkerInfo
    wall_s: float

    def to_json(self) -> dict[str, Any]:
        return {
            "task": self.key,
            "result": self.result,
            "worker": self.worker.to_json(),
            "wall_s": self.wall_s,
        }

    @staticmethod
    def from_json(d: Mapping[str, Any]) -> TaskRecord:
        return TaskRecord(
            str(d["task"]), d["result"], WorkerInfo.from_json(d["worker"]), float(d["wall_s"])
        )


@dataclass
class JournalState:
    """What a journal holds: the header and the finished tasks by key."""

    path: Path
    header: dict[str, Any]
    records: dict[str, TaskRecord] = field(default_factory=dict)
    valid_bytes: int = 0  # the length of its complete lines

    @property
    def tasks(self) -> list[Any]:
        """The planned tasks, as the job encoded them."""
        return list(self.header["tasks"])


def new_header(
    job: str, config_hash: str, options: Mapping[str, Any], tasks: Sequence[Any], run_id: str
) -> dict[str, Any]:
    return {
        "kind": JOURNAL_KIND,
        "version": JOURNAL_VERSION,
        "job": job,
        "run_id": run_id,
        "config_hash": config_hash,
        "config": dict(options),
        "tasks": list(tasks),
    }


def read_journal(path: Path, job: str | None = None) -> JournalState:
    """Parse a journal (see the module docstring for what is tolerated); ``job`` checks that it
    is that job's."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise OutputError(f"{path}: cannot read the journal ({exc.strerror})") from None
    complete = data[: data.rfind(b"\n") + 1]  # a line without its newline was cut by a kill
    lines = complete.split(b"\n")[:-1]
    if not lines:
        raise JournalError(f"{path}: the journal is empty (no header line); pass --restart")
    header = _parse(path, 1, lines[0])
    if header.get("kind") != JOURNAL_KIND or header.get("version") != JOURNAL_VERSION:
        raise JournalError(f"{path}:1: not a version {JOURNAL_VERSION} run journal; pass --restart")
    if job is not None and header.get("job") != job:
        raise JournalError(
            f"{path}:1: the journal of a {header.get('job')!r} run, not of {job!r}; pass --restart"
        )
    state = JournalState(path, header, valid_bytes=len(complete))
    for k, line in enumerate(lines[1:], start=2):
        try:
            record = TaskRecord.from_json(_parse(path, k, line))
        except JournalError:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise JournalError(
                f"{path}:{k}: not a task record ({exc}); --restart discards the journal"
            ) from None
        state.records.setdefault(record.key, record)
    return state


def _parse(path: Path, lineno: int, line: bytes) -> dict[str, Any]:
    try:
        d = json.loads(line)
    except (UnicodeDecodeError, ValueError):
        raise JournalError(
            f"{path}:{lineno}: not a JSON line; the journal is damaged (--restart discards it)"
        ) from None
    if not isinstance(d, dict):
        raise JournalError(
            f"{path}:{lineno}: not a JSON object; the journal is damaged (--restart discards it)"
        )
    return d


def check_same_run(state: JournalState, config_hash: str, options: Mapping[str, Any]) -> None:
    """Refuse to resume a journal written with other options (the message lists them)."""
    if state.header.get("config_hash") == config_hash:
        return
    shown = ", ".join(
        f"{name} ({_short(a)} -> {_short(b)})"
        for name, (a, b) in differing_options(state.header.get("config", {}), options)[:4]
    )
    raise JournalError(
        f"{state.path}: the run there used other options, so --resume would mix two runs "
        f"(differs in: {shown or 'the configuration hash'}); resume with the same options, or "
        "pass --restart to discard it"
    )


def read_progress_file(path: Path, load: Callable[[Path], Any], kind: str, label: str) -> Any:
    """A single-file training checkpoint, loaded by ``load`` and checked to be of ``kind``
    (``label`` names it in the error; a damaged or foreign file is a :class:`JournalError`)."""
    try:
        state = load(path)
    except Exception as exc:  # torch / pickle raise RuntimeError, EOFError, UnpicklingError ...
        raise JournalError(
            f"{path}: unreadable training progress ({type(exc).__name__}); pass "
            "--restart to discard it"
        ) from None
    if not isinstance(state, dict) or state.get("kind") != kind:
        raise JournalError(f"{path}: not a {label} file; pass --restart")
    return state


def open_progress_file(
    path: Path,
    resume: bool,
    restart: bool,
    read: Callable[[], dict[str, Any]],
    config_hash: str,
    options: Mapping[str, Any],
    finished: Callable[[dict[str, Any]], str],
) -> dict[str, Any] | None:
    """The rule of a training run's single-file checkpoint at start: the saved state to
    continue (``resume``; its options must be the same), or ``None`` for a new run (an
    interrupted one in ``path`` is refused unless ``restart`` discards it). ``finished``
    says how far a saved run got, for the refusal. A temporary file cut by a kill is removed.
    """
    for stray in path.parent.glob(f".{path.name}.*.tmp"):
        stray.unlink(missing_ok=True)
    exists = path.exists()
    if resume:
        if not exists:
            raise JournalError(
                f"{path}: nothing to resume (no progress of an earlier run); run without --resume"
            )
        state = read()
        check_same_run(JournalState(path, state["header"]), config_hash, options)
        return state
    if exists and not restart:
        raise JournalError(
            f"{path}: an interrupted training run ({finished(read())}); --resume continues it, "
            "--restart discards it"
        )
    path.unlink(missing_ok=True)
    return None


def _leaves(obj: Any, prefix: str, out: dict[str, list[Any]]) -> dict[str, list[Any]]:
    """Every scalar of nested dicts / lists by its path (``tasks[*].config.epochs``: list
    positions are one name, so a change in every task is named once), with the values of
    that path in order (one per task)."""
    if isinstance(obj, Mapping):
        for k, v in obj.items():
            _leaves(v, f"{prefix}.{k}" if prefix else str(k), out)
    elif isinstance(obj, list | tuple):
        for v in obj:
            _leaves(v, f"{prefix}[*]", out)
    else:
        out.setdefault(prefix, []).append(obj)
    return out


def _first_change(a: list[Any], b: list[Any]) -> tuple[Any, Any] | None:
    """The first (old, new) pair of one path's values that differ (``None`` past the end)."""
    return next(((x, y) for x, y in zip_longest(a, b) if x != y), None)


def differing_options(
    old: Mapping[str, Any], new: Mapping[str, Any]
) -> list[tuple[str, tuple[Any, Any]]]:
    """``(name, (old, new))`` of every option that differs, named down to the nested field
    that differs (``seed``, ``tasks[*].config.epochs``): top-level options first."""
    differ: list[tuple[str, tuple[Any, Any]]] = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        if a == b:
            continue
        if isinstance(a, Mapping | list | tuple) and isinstance(b, Mapping | list | tuple):
            la, lb = _leaves(a, key, {}), _leaves(b, key, {})
            nested = [
                (n, _first_change(la.get(n, []), lb.get(n, []))) for n in sorted(set(la) | set(lb))
            ]
            differ += [(n, v) for n, v in nested if v is not None] or [(key, (a, b))]
        else:
            differ.append((key, (a, b)))
    return sorted(differ, key=lambda d: ("[" in d[0] or "." in d[0], d[0]))


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class JournalWriter:
    """Appends lines to a journal, each written whole and fsync'ed."""

    def __init__(self, path: Path, truncate_to: int | None = None) -> None:
        self.path = Path(path)
        try:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
            if truncate_to is not None:
                os.ftruncate(self._fd, truncate_to)
        except OSError as exc:
            raise OutputError(f"{self.path}: cannot open the journal ({exc.strerror})") from None

    @classmethod
    def create(cls, path: Path, header: Mapping[str, Any]) -> JournalWriter:
        """A new journal holding only ``header`` (an existing file is replaced)."""
        Path(path).unlink(missing_ok=True)
        writer = cls(path)
        writer.append(header)
        fsync_dir(Path(path).parent)
        return writer

    def append(self, obj: Mapping[str, Any]) -> None:
        data = (json.dumps(obj, separators=(",", ":")) + "\n").encode()
        try:
            written = os.write(self._fd, data)
            while written < len(data):  # a short write: the rest, still one line
                written += os.write(self._fd, data[written:])
            os.fsync(self._fd)
        except OSError as exc:
            raise OutputError(f"{self.path}: cannot write the journal ({exc.strerror})") from None

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> JournalWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
