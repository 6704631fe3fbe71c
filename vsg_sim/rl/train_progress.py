"""Checkpoints of a PPO training run, so that ``vsg-sim rl train --resume`` continues it.

At the start of a rollout (after the previous update, before any step of the next), at the
first such boundary after every ``checkpoint_every`` env steps, :class:`PPOProgress` writes
``OUT/train.progress.pkl`` atomically (a temporary file and a rename): the whole sb3 model
(``model.save``: weights, Adam's state, the step and update counters, the last observation
and episode starts), every training env as it stands mid-episode (each env pickled by its
own worker through :meth:`~vsg_sim.rl.training.ScaledReward.snapshot`: the MuJoCo or table
state, the env's and the ``n`` draw's generators, the time limit's step count), the episode
counters of the ``VecMonitor``, the global RNG states that sb3 draws from (torch: actions;
numpy: the minibatch order; ``random``), the finished episodes' distances and the seconds
trained. A resumed run loads the model with the envs (no reset), puts every state back and
trains the steps left, so its final policy equals an uninterrupted run's bit for bit
(``policy.pt``; ``model.zip``'s weights and optimiser; ``policy.json`` but for ``wall_s``).
This holds for ``--vec subproc`` too: each worker's env is restored in that worker. The file
is removed once the policy files are written.

A resume with other options is refused naming the option that differs; a new run over an
interrupted one is refused too (``--resume`` continues it, ``--restart`` discards it).
"""

from __future__ import annotations

import io
import pickle
import random
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from vsg_sim.data.fileio import atomic_write_bytes
from vsg_sim.runtime.journal import (
    JournalError,
    JournalState,
    check_same_run,
    fingerprint,
    open_progress_file,
    read_progress_file,
)

#: The progress file inside ``--out``, and its format tag.
PROGRESS_FILE = "train.progress.pkl"
PROGRESS_KIND = "vsg_sim.rl.train_progress/1"
#: Attributes of sb3's ``VecMonitor`` that count the running episodes.
_MONITOR_FIELDS = ("episode_returns", "episode_lengths", "episode_count")

__all__ = ["PROGRESS_FILE", "PROGRESS_KIND", "PPOProgress", "Resumed"]


@dataclass(frozen=True)
class Resumed:
    """What a resumed run continues with besides the model: the finished episodes' distances
    and the seconds trained before."""

    distances: list[float]
    wall_s: float


@dataclass
class PPOProgress:
    """The progress file of one PPO run and how the run treats an existing one.

    Args:
        out: the run's output folder.
        options: every option that changes the policy.
        every: env steps between checkpoints (at the next rollout boundary); ``None``: never.
        resume: continue the run saved in ``out`` (its options must be the same); ``"auto"``:
            continue it if its options are the same, else discard it (a journalled task that
            is run again, ``rl seeds``: the journal has already checked the options).
        restart: discard an interrupted run in ``out`` instead of refusing to start.
    """

    out: Path
    options: Mapping[str, Any]
    every: int | None = None
    resume: bool | Literal["auto"] = False
    restart: bool = False

    def __post_init__(self) -> None:
        if self.resume and self.restart:
            raise JournalError("--resume and --restart exclude each other")
        if self.every is not None and self.every < 1:
            raise ValueError(f"--checkpoint-every must be >= 1 env steps, got {self.every}")
        self.path = Path(self.out) / PROGRESS_FILE
        self.config_hash, self.options = fingerprint(dict(self.options))
        self.saved_at = 0

    def start(self) -> dict[str, Any] | None:
        """The saved state to continue from (``resume``), or ``None`` for a new run.

        Raises:
            JournalError: nothing to resume, other options, a damaged file, or an interrupted
                run without ``resume`` / ``restart``.
        """
        if self.resume == "auto":
            for stray in self.path.parent.glob(f".{self.path.name}.*.tmp"):  # cut by a kill
                stray.unlink(missing_ok=True)
            exists = self.path.exists()
            if exists:
                try:
                    state = self._read()
                    check_same_run(
                        JournalState(self.path, state["header"]), self.config_hash, self.options
                    )
                except JournalError:
                    self.path.unlink(missing_ok=True)
                    return None
                self.saved_at = int(state["timesteps"])
                return state
            return None
        saved = open_progress_file(
            self.path, bool(self.resume), self.restart, self._read, self.config_hash,
            self.options, lambda s: f"{s['timesteps']} steps trained",
        )  # fmt: skip
        if saved is not None:
            self.saved_at = int(saved["timesteps"])
        return saved

    def _read(self) -> dict[str, Any]:
        return read_progress_file(
            self.path, lambda p: pickle.loads(p.read_bytes()), PROGRESS_KIND,
            "PPO training progress",
        )  # fmt: skip

    def due(self, timesteps: int) -> bool:
        """Whether a rollout starting at ``timesteps`` should be checkpointed first."""
        return self.every is not None and timesteps - self.saved_at >= self.every

    def save(self, model: Any, venv: Any, distances: list[float], wall_s: float) -> None:
        """Write the run's state at a rollout boundary (see the module docstring)."""
        import torch

        buf = io.BytesIO()
        model.save(buf)
        state = {
            "kind": PROGRESS_KIND,
            "header": {"config_hash": self.config_hash, "config": self.options},
            "timesteps": int(model.num_timesteps),
            "model_zip": buf.getvalue(),
            "envs": venv.env_method("snapshot"),
            "monitor": {k: getattr(venv, k) for k in _MONITOR_FIELDS},
            "rng": {
                "torch": torch.get_rng_state(),
                "numpy": np.random.get_state(),  # noqa: NPY002 (sb3 draws from the legacy one)
                "random": random.getstate(),
            },
            "distances": list(distances),
            "wall_s": float(wall_s),
        }
        atomic_write_bytes(self.path, pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL))
        self.saved_at = int(model.num_timesteps)

    def restore(self, saved: Mapping[str, Any], algorithm: Any, venv: Any) -> tuple[Any, Resumed]:
        """The model of ``saved`` on ``venv`` with every env and RNG state put back."""
        import torch

        for i, blob in enumerate(saved["envs"]):
            venv.env_method("restore", blob, indices=[i])
        for k, v in saved["monitor"].items():
            setattr(venv, k, v)
        model = algorithm.load(
            io.BytesIO(saved["model_zip"]), env=venv, device="cpu", force_reset=False
        )
        rng = saved["rng"]  # after load: it reseeds sb3's generators
        torch.set_rng_state(rng["torch"])
        np.random.set_state(rng["numpy"])  # noqa: NPY002
        random.setstate(rng["random"])
        return model, Resumed([float(d) for d in saved["distances"]], float(saved["wall_s"]))

    def finish(self) -> None:
        """The policy files are written: nothing is left to resume."""
        self.path.unlink(missing_ok=True)
