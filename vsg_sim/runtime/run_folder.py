"""The output folder of a long job: one run at a time, outputs as a set, nothing stale.

Every job that resumes (the benchmark, the paper's tables, the studies) writes its outputs
through a :class:`RunFolder`. Layout of ``out/`` (``JOB`` is the job's name, e.g.
``benchmark``)::

    results.json ... journal.jsonl the job's outputs and the journal of the run that made them
    manifest.json                 the committed set: run id, config hash, every file's sha256
    .vsg_sim.lock                 while a run is live: its pid, host, start (:mod:`.out_lock`)
    .JOB-run/                     only while a run is live or after one was interrupted
        journal.jsonl             the live journal (:mod:`~vsg_sim.runtime.journal`)
        staging/                  the next set, written here first

A run holds the folder's lock (:func:`~vsg_sim.runtime.out_lock.hold_output`, shared with
every command that writes an ``--out``) for its whole life, so two runs never share a folder.
Outputs are written into ``staging/``; its ``manifest.json``, written last, is the commit
point. Committing then
removes ``out/manifest.json`` (the folder reads as "being replaced"), renames every staged file
into ``out/``, removes files of the old set that the new one lacks and renames the manifest
in; each step is a rename on one file system, and a run that dies half-way is rolled forward
by the next one that opens the folder. A staging folder without a manifest, temporary files
of atomic writes (``.NAME.*.tmp``) and the journal of a run that finished are what dead runs
leave behind: they are removed when the folder is opened. :func:`verify_outputs` checks that
a folder holds one complete set.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from collections.abc import Sequence
from contextlib import AbstractContextManager
from pathlib import Path
from types import TracebackType
from typing import Any

from vsg_sim.data.fileio import OutputError, atomic_write_json, fsync_dir
from vsg_sim.runtime.journal import JournalState, read_journal
from vsg_sim.runtime.out_lock import hold_output

MANIFEST = "manifest.json"
JOURNAL = "journal.jsonl"
MANIFEST_KIND = "vsg_sim.runtime.manifest"
#: The job that owns its output folder (plain ``manifest.json`` / ``journal.jsonl``); every
#: other job prefixes its name, so several (the paper's tables and the studies) can share one
#: folder, each committing and replacing only its own set.
DEFAULT_JOB = "benchmark"


def manifest_name(job: str = DEFAULT_JOB) -> str:
    """The manifest file of ``job``'s committed set."""
    return MANIFEST if job == DEFAULT_JOB else f"{job}.{MANIFEST}"


def journal_name(job: str = DEFAULT_JOB) -> str:
    """The journal file of ``job`` (live in ``.JOB-run/``, committed beside the outputs)."""
    return JOURNAL if job == DEFAULT_JOB else f"{job}.{JOURNAL}"


_REPLACES = "replaces.json"
#: (folder, job) of the runs live in this process (a job entered twice is refused).
_LIVE_JOBS: set[tuple[str, str]] = set()


def run_dir_name(job: str) -> str:
    """The folder of a live or interrupted ``job`` run inside its output folder."""
    return f".{job}-run"


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_manifest(out: Path, job: str = DEFAULT_JOB) -> dict[str, Any] | None:
    """The committed manifest of ``job`` in ``out`` (``None`` if there is none)."""
    path = Path(out) / manifest_name(job)
    if not path.exists():
        return None
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise OutputError(f"{path}: unreadable manifest ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("kind") != MANIFEST_KIND:
        raise OutputError(f"{path}: not a run manifest")
    return manifest


def verify_outputs(out: Path, job: str = DEFAULT_JOB) -> dict[str, Any]:
    """The manifest of ``out`` after checking that every file it lists is there, unchanged.

    Raises:
        OutputError: no manifest (no run finished here, or one is being committed), or a file
            missing or different; the message names it.
    """
    manifest = read_manifest(out, job)
    name_of = manifest_name(job)
    if manifest is None:
        raise OutputError(f"{out}: no {name_of}: no complete run in this folder")
    for name, meta in manifest["files"].items():
        path = Path(out) / name
        if not path.is_file():
            raise OutputError(f"{path}: listed in {name_of} but missing")
        if _sha256(path) != meta["sha256"]:
            raise OutputError(f"{path}: differs from the run named in {name_of}")
    return manifest


def roll_forward(out: Path, staging: Path, job: str = DEFAULT_JOB) -> None:
    """Finish committing ``staging`` (which holds its manifest) into ``out``; idempotent."""
    manifest_file = manifest_name(job)
    manifest = json.loads((staging / manifest_file).read_text())
    replaces_path = staging / _REPLACES
    replaces = json.loads(replaces_path.read_text()) if replaces_path.exists() else []
    (out / manifest_file).unlink(missing_ok=True)
    for name in manifest["files"]:
        if (staging / name).exists():
            os.replace(staging / name, out / name)
    for name in set(replaces) - set(manifest["files"]) - {manifest_file}:
        (out / name).unlink(missing_ok=True)
    os.replace(staging / manifest_file, out / manifest_file)
    fsync_dir(out)
    shutil.rmtree(staging, ignore_errors=True)


class RunFolder:
    """``out`` owned by this run (a context manager: lock, recovery, clean-up).

    Args:
        out: the output folder (it must exist).
        job: the job's name (the live folder is ``.JOB-run``; journals of other jobs are
            refused).
        outputs: names of the files the job writes (their stale temporary files are removed).
    """

    def __init__(self, out: Path, job: str = "benchmark", outputs: Sequence[str] = ()) -> None:
        self.out = Path(out)
        self.job = job
        self.manifest = manifest_name(job)
        self.journal = journal_name(job)
        self.outputs = (*outputs, self.journal, self.manifest)
        self.run_dir = self.out / run_dir_name(job)
        self.live_journal = self.run_dir / self.journal
        self.staging = self.run_dir / "staging"
        self._hold: AbstractContextManager[Path] | None = None
        self._key = ("", job)

    def __enter__(self) -> RunFolder:
        key = (os.path.realpath(self.out), self.job)
        if key in _LIVE_JOBS:  # the folder lock is re-entrant within a process: not a job
            raise OutputError(
                f"{self.out}: another {self.job} run (pid {os.getpid()}) is writing to this folder"
            )
        hold = hold_output(self.out, "folder")
        hold.__enter__()  # refuses a folder that another live process holds
        try:
            self.run_dir.mkdir(exist_ok=True)
        except OSError as exc:
            hold.__exit__(None, None, None)
            raise OutputError(f"{self.run_dir}: cannot create ({exc.strerror})") from None
        self._hold, self._key = hold, key
        _LIVE_JOBS.add(key)
        try:
            self._recover()
        except BaseException:
            self._unlock()
            raise
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if not self.live_journal.exists():  # nothing to resume: leave no trace
            shutil.rmtree(self.staging, ignore_errors=True)
            (self.run_dir / "lock").unlink(missing_ok=True)  # a lock of older versions
            try:
                self.run_dir.rmdir()
            except OSError:
                pass
        self._unlock()

    def _unlock(self) -> None:
        if self._hold is not None:
            _LIVE_JOBS.discard(self._key)
            hold, self._hold = self._hold, None
            hold.__exit__(None, None, None)

    def _recover(self) -> None:
        """Roll a dead run's commit forward, or drop its half-written staging; drop strays."""
        if (self.staging / self.manifest).exists():
            roll_forward(self.out, self.staging, self.job)
            self.live_journal.unlink(missing_ok=True)  # that run had finished
        shutil.rmtree(self.staging, ignore_errors=True)
        manifest = read_manifest(self.out, self.job)
        names = set(self.outputs) | set(manifest["files"] if manifest else ())
        for path in self.out.glob(".*.tmp"):
            stem = path.name[1:].rsplit(".", 2)[0] if path.name.count(".") >= 3 else ""
            if stem in names and path.is_file():
                path.unlink(missing_ok=True)

    # --- journals ---------------------------------------------------------------------------

    def unfinished(self) -> JournalState | None:
        """The journal of an interrupted run in this folder, if there is one."""
        return read_journal(self.live_journal, self.job) if self.live_journal.exists() else None

    def committed_journal(self) -> Path | None:
        """The journal of the committed set (a finished run), if there is one."""
        manifest = read_manifest(self.out, self.job)
        if manifest is None or self.journal not in manifest["files"]:
            return None
        path = self.out / self.journal
        return path if path.exists() else None

    def adopt_committed_journal(self) -> JournalState | None:
        """Copy the finished run's journal to the live one (to resume a finished run)."""
        path = self.committed_journal()
        if path is None:
            return None
        shutil.copyfile(path, self.live_journal)
        return read_journal(self.live_journal, self.job)

    def discard_unfinished(self) -> None:
        self.live_journal.unlink(missing_ok=True)

    # --- the set ----------------------------------------------------------------------------

    def new_staging(self) -> Path:
        shutil.rmtree(self.staging, ignore_errors=True)
        self.staging.mkdir(parents=True)
        return self.staging

    def commit(self, run_id: str, config_hash: str) -> dict[str, Any]:
        """Make the staged files (and the live journal) the folder's set; returns the manifest."""
        staging = self.staging
        try:
            shutil.copyfile(self.live_journal, staging / self.journal)
        except OSError as exc:
            raise OutputError(f"{staging / self.journal}: cannot write ({exc.strerror})") from None
        entries = sorted(p for p in staging.iterdir() if not p.name.startswith("."))
        dirs = [p.name for p in entries if not p.is_file()]
        if dirs:
            raise OutputError(f"{staging}: outputs must be files, found folders {dirs}")
        files = {p.name: {"sha256": _sha256(p), "bytes": p.stat().st_size} for p in entries}
        old = read_manifest(self.out, self.job)
        atomic_write_json(staging / _REPLACES, sorted(old["files"]) if old else [])
        manifest = {
            "kind": MANIFEST_KIND,
            "run_id": run_id,
            "config_hash": config_hash,
            "files": files,
        }
        atomic_write_json(staging / self.manifest, manifest)  # the commit point
        roll_forward(self.out, staging, self.job)
        self.live_journal.unlink(missing_ok=True)
        return manifest
