"""The run journal: one JSON line per finished pair, appended and fsync'ed as pairs finish.

Line 1 is the header: the journal's format, the run's :func:`config_fingerprint` (a hash over
every option that changes the results, the data set's index file and the checkpoint's bytes)
with the options themselves, and the planned jobs. Each later line is one finished pair: its
episodes with full-precision floats (and the driven trajectories of the pairs the recording
shows) and the worker that ran it. The runner builds its results from these records whether a
pair ran now or in an interrupted run, so a resumed run gives exactly the figures of an
uninterrupted one.

Reading tolerates what a kill leaves: a last line without its newline is dropped (and cut off
before the next append); any other unreadable line is an error naming the file and line.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from vsg_sim.benchmark.config import (
    MODEL_PLANNERS,
    BenchmarkConfig,
    BenchmarkError,
    EpisodeResult,
    PairJob,
)
from vsg_sim.data.fileio import OutputError, fsync_dir
from vsg_sim.runtime import WorkerInfo

JOURNAL_KIND = "vsg_sim.benchmark.journal"
JOURNAL_VERSION = 1
#: Options that do not change any figure (where and how fast the run goes).
NEUTRAL_OPTIONS = frozenset({"out", "workers"})


def _file_digest(path: Path) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def config_fingerprint(config: BenchmarkConfig, root: str) -> tuple[str, dict[str, Any]]:
    """``(hash, options)``: every option of ``config`` except :data:`NEUTRAL_OPTIONS`, the data
    root, and digests of its ``3RScan.json`` and of the checkpoint when a planner uses the model
    (so a regenerated data set or a retrained model at the same path counts as another run)."""
    import vsg_sim
    from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT

    options = {k: v for k, v in asdict(config).items() if k not in NEUTRAL_OPTIONS}
    options["data"] = str(root)
    options["data_index_sha256"] = _file_digest(Path(root) / "3RScan.json")
    if MODEL_PLANNERS & set(config.planners):
        checkpoint = config.checkpoint or DEFAULT_CHECKPOINT
        options["checkpoint"] = str(checkpoint)
        options["checkpoint_sha256"] = _file_digest(checkpoint)
    options["vsg_sim_version"] = vsg_sim.__version__
    options = json.loads(json.dumps(options, default=str))  # tuples -> lists, paths -> text
    text = json.dumps(options, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest(), options


def job_to_json(job: PairJob) -> list[Any]:
    return [job.index, job.scene_id, job.prior_id, job.realised_id, list(job.n_values)]


def job_from_json(d: Sequence[Any]) -> PairJob:
    index, scene_id, prior_id, realised_id, ns = d
    return PairJob(int(index), str(scene_id), str(prior_id), str(realised_id), tuple(ns))


@dataclass
class PairRecord:
    """A journalled pair: its episodes (floats exact), the worker, the job's seconds."""

    job: int
    episodes: list[EpisodeResult]
    worker: WorkerInfo
    wall_s: float

    def to_json(self) -> dict[str, Any]:
        return {
            "job": self.job,
            "episodes": [asdict(e) for e in self.episodes],
            "worker": self.worker.to_json(),
            "wall_s": self.wall_s,
        }

    @staticmethod
    def from_json(d: Mapping[str, Any]) -> PairRecord:
        episodes = []
        for e in d["episodes"]:
            e = dict(e)
            e["distance_to_change"] = [float(x) for x in e["distance_to_change"]]
            e["trajectory"] = [tuple(p) for p in e.get("trajectory", [])]
            episodes.append(EpisodeResult(**e))
        return PairRecord(
            int(d["job"]), episodes, WorkerInfo.from_json(d["worker"]), float(d["wall_s"])
        )


@dataclass
class JournalState:
    """What a journal holds: the header and the finished pairs by job index."""

    path: Path
    header: dict[str, Any]
    records: dict[int, PairRecord] = field(default_factory=dict)
    valid_bytes: int = 0  # the length of its complete lines

    @property
    def jobs(self) -> list[PairJob]:
        return [job_from_json(j) for j in self.header["jobs"]]


def new_header(
    config_hash: str, options: Mapping[str, Any], jobs: Sequence[PairJob], run_id: str
) -> dict[str, Any]:
    return {
        "kind": JOURNAL_KIND,
        "version": JOURNAL_VERSION,
        "run_id": run_id,
        "config_hash": config_hash,
        "config": dict(options),
        "jobs": [job_to_json(j) for j in jobs],
    }


def read_journal(path: Path) -> JournalState:
    """Parse a journal (see the module docstring for what is tolerated)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise OutputError(f"{path}: cannot read the journal ({exc.strerror})") from None
    complete = data[: data.rfind(b"\n") + 1]  # a line without its newline was cut by a kill
    lines = complete.split(b"\n")[:-1]
    if not lines:
        raise BenchmarkError(f"{path}: the journal is empty (no header line); pass --restart")
    header = _parse(path, 1, lines[0])
    if header.get("kind") != JOURNAL_KIND or header.get("version") != JOURNAL_VERSION:
        raise BenchmarkError(
            f"{path}:1: not a version {JOURNAL_VERSION} benchmark journal; pass --restart"
        )
    state = JournalState(path, header, valid_bytes=len(complete))
    for k, line in enumerate(lines[1:], start=2):
        try:
            record = PairRecord.from_json(_parse(path, k, line))
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, BenchmarkError):
                raise
            raise BenchmarkError(
                f"{path}:{k}: not a pair record ({exc}); --restart discards the journal"
            ) from None
        state.records.setdefault(record.job, record)
    return state


def _parse(path: Path, lineno: int, line: bytes) -> dict[str, Any]:
    try:
        d = json.loads(line)
    except (UnicodeDecodeError, ValueError):
        raise BenchmarkError(
            f"{path}:{lineno}: not a JSON line; the journal is damaged (--restart discards it)"
        ) from None
    if not isinstance(d, dict):
        raise BenchmarkError(
            f"{path}:{lineno}: not a JSON object; the journal is damaged (--restart discards it)"
        )
    return d


def check_same_run(state: JournalState, config_hash: str, options: Mapping[str, Any]) -> None:
    """Refuse to resume a journal written with other options (the message lists them)."""
    if state.header.get("config_hash") == config_hash:
        return
    old = state.header.get("config", {})
    differ = sorted(k for k in set(old) | set(options) if old.get(k) != options.get(k))
    shown = ", ".join(f"{k} ({old.get(k)!r} -> {options.get(k)!r})" for k in differ[:4])
    raise BenchmarkError(
        f"{state.path}: the run there used other options, so --resume would mix two runs "
        f"(differs in: {shown or 'the configuration hash'}); resume with the same options, or "
        "pass --restart to discard it"
    )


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
