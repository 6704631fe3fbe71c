"""Epoch checkpoints of a training run, so that ``python -m vsg_sim.train --resume`` continues.

At the end of every epoch :func:`~vsg_sim.learning.training.fit_graphs` hands the loop's whole
state to :meth:`TrainingProgress.save`: the model's weights, the optimiser's state (Adam's
moments and step counts), the shuffling generator's and torch's global RNG states (dropout),
the early-stopping state (best score, its epoch and weights, the epochs since) and the history.
It is written atomically (a temporary file and a rename) to ``OUT.progress.pt`` beside the
checkpoint, with a header naming the run's options (:func:`~vsg_sim.runtime.fingerprint`).
A resumed run restores every one of these exactly and runs the epochs that are left, so its
final checkpoint equals an uninterrupted run's bit for bit (timings aside; on one torch
thread, as the CLI runs by default). The file is removed once the outputs are written.

A resume with other options is refused naming the option that differs; a new run over an
interrupted one is refused too (``--resume`` continues it, ``--restart`` discards it).
"""

from __future__ import annotations

import io
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

from vsg_sim.data.fileio import atomic_write_bytes
from vsg_sim.runtime.journal import (
    JournalError,
    fingerprint,
    open_progress_file,
    read_progress_file,
)

#: Format tag of a progress file.
PROGRESS_KIND = "vsg_sim.training_progress/1"

__all__ = [
    "PROGRESS_KIND",
    "EarlyStopping",
    "EpochLoop",
    "TrainingProgress",
    "flat_options",
    "loop_state",
    "progress_path",
    "restore_loop",
]


def progress_path(out: Path | str) -> Path:
    """The progress file of the checkpoint ``out`` (``OUT.progress.pt``)."""
    out = Path(out)
    return out.with_name(out.name + ".progress.pt")


def flat_options(options: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested option dicts flattened to dotted names (``embedding.dim``), so that a refused
    resume names the one field that differs."""
    out: dict[str, Any] = {}
    for k, v in options.items():
        if isinstance(v, Mapping):
            out.update(flat_options(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


@dataclass
class TrainingProgress:
    """The progress file of one training run and how the run treats an existing one.

    Args:
        path: the progress file (:func:`progress_path`).
        options: every option that changes the result (flattened for the messages).
        resume: continue the run saved in ``path`` (its options must be the same).
        restart: discard an interrupted run in ``path`` instead of refusing to start.
    """

    path: Path
    options: dict[str, Any]
    resume: bool = False
    restart: bool = False

    def __post_init__(self) -> None:
        if self.resume and self.restart:
            raise JournalError("--resume and --restart exclude each other")
        self.path = Path(self.path)
        self.config_hash, self.options = fingerprint(flat_options(self.options))

    def start(self) -> dict[str, Any] | None:
        """The saved loop state to continue from (``resume``), or ``None`` for a new run.

        Raises:
            JournalError: nothing to resume, other options, a damaged file, or an interrupted
                run without ``resume`` / ``restart``.
        """
        return open_progress_file(
            self.path, self.resume, self.restart, self._read, self.config_hash, self.options,
            lambda state: f"{state['epoch']} epochs finished",
        )  # fmt: skip

    def _read(self) -> dict[str, Any]:
        return read_progress_file(
            self.path,
            lambda p: torch.load(p, map_location="cpu", weights_only=True),
            PROGRESS_KIND,
            "training progress",
        )

    def save(self, state: Mapping[str, Any]) -> None:
        """Write the loop's state after a finished epoch (atomically; a full disk is an
        :class:`~vsg_sim.data.fileio.OutputError` naming the file, the last one kept)."""
        header = {"config_hash": self.config_hash, "config": self.options}
        buf = io.BytesIO()
        torch.save({"kind": PROGRESS_KIND, "header": header, **state}, buf)
        atomic_write_bytes(self.path, buf.getvalue())

    def finish(self) -> None:
        """The run's outputs are written: nothing is left to resume."""
        self.path.unlink(missing_ok=True)


# --- the epoch loop's state ---------------------------------------------------------------
@dataclass
class EarlyStopping:
    """The best epoch by validation mean AUROC, its weights, and the epochs since it."""

    patience: int
    score: float = -math.inf
    epoch: int = 0
    state: dict[str, torch.Tensor] | None = None
    bad: int = 0

    def update(self, model: nn.Module, score: float, epoch: int) -> bool:
        """Record ``epoch``'s ``score`` (its weights if it is the best); True: stop now."""
        if score > self.score + 1e-4 or self.state is None:
            self.score, self.epoch, self.bad = score, epoch, 0
            self.state = {k: v.detach().clone() for k, v in model.state_dict().items()}
            return False
        self.bad += 1
        return self.bad >= self.patience


@dataclass
class EpochLoop:
    """What the epoch loop carries from epoch to epoch (besides model, optimiser, RNGs)."""

    history: list[dict[str, float]]
    best: EarlyStopping
    next_epoch: int = 1
    done: bool = False

    def epochs(self, last: int) -> range:
        """The epochs left to run."""
        return range(0) if self.done else range(self.next_epoch, last + 1)


def loop_state(
    loop: EpochLoop, epoch: int, model: nn.Module, opt: torch.optim.Optimizer, gen: torch.Generator
) -> dict[str, Any]:
    """Everything a resumed loop needs after ``epoch`` (:mod:`.training_progress`)."""
    best = loop.best
    return {
        "epoch": epoch,
        "done": loop.done,
        "history": loop.history,
        "best": {"score": best.score, "epoch": best.epoch, "state": best.state, "bad": best.bad},
        "model": model.state_dict(),
        "optimizer": opt.state_dict(),
        "generator": gen.get_state(),
        "torch_rng": torch.get_rng_state(),
    }


def restore_loop(
    saved: dict[str, Any] | None,
    model: nn.Module,
    opt: torch.optim.Optimizer,
    gen: torch.Generator,
    patience: int,
) -> EpochLoop:
    """Put the states of :func:`loop_state` back, exactly; the loop to continue (a new
    one without ``saved``)."""
    if saved is None:
        return EpochLoop([], EarlyStopping(patience))
    model.load_state_dict(saved["model"])
    opt.load_state_dict(saved["optimizer"])
    gen.set_state(saved["generator"])
    torch.set_rng_state(saved["torch_rng"])
    b = saved["best"]
    best = EarlyStopping(patience, float(b["score"]), int(b["epoch"]), b["state"], int(b["bad"]))
    # keys as the loop's own literals (interned): the checkpoint pickles them the same way
    history = [{sys.intern(str(k)): v for k, v in r.items()} for r in saved["history"]]
    return EpochLoop(history, best, int(saved["epoch"]) + 1, bool(saved["done"]))
