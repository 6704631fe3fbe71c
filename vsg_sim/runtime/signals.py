"""SIGINT / SIGTERM as a clean stop: :class:`RunInterrupted` raised in the main thread.

A long run installs :class:`SignalGuard`; the first SIGINT or SIGTERM raises
:class:`RunInterrupted` where the main thread is (its ``finally`` blocks stop the workers),
except inside :meth:`SignalGuard.critical` sections (a journal line being written), where it is
raised as the section ends. After the first signal the previous handlers are back, so a second
Ctrl-C during the clean-up interrupts as usual. Commands exit with ``128 + signum`` (130 for
SIGINT, 143 for SIGTERM), the shell convention.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType, TracebackType
from typing import Any

STOP_SIGNALS: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM)


class RunInterrupted(Exception):
    """The run was stopped by a signal; what finished is kept (see ``detail``).

    Attributes:
        signum: the signal number.
        detail: what the interrupted run kept and how to continue it (set by the run).
    """

    def __init__(self, signum: int, detail: str = "") -> None:
        self.signum = int(signum)
        self.detail = detail
        super().__init__(self.message)

    @property
    def signal_name(self) -> str:
        return signal.Signals(self.signum).name

    @property
    def exit_code(self) -> int:
        """``128 + signum``: 130 for SIGINT, 143 for SIGTERM."""
        return 128 + self.signum

    @property
    def message(self) -> str:
        return f"interrupted by {self.signal_name}" + (f": {self.detail}" if self.detail else "")

    def __str__(self) -> str:
        return self.message


class SignalGuard:
    """Context manager: SIGINT / SIGTERM raise :class:`RunInterrupted` in the main thread.

    Outside the main thread (where Python cannot install handlers) it does nothing.
    """

    def __init__(self, signals: tuple[signal.Signals, ...] = STOP_SIGNALS) -> None:
        self.signals = signals
        self._previous: dict[int, Any] = {}
        self._depth = 0
        self._pending: int | None = None
        self.received: int | None = None

    def __enter__(self) -> SignalGuard:
        if threading.current_thread() is threading.main_thread():
            for sig in self.signals:
                self._previous[int(sig)] = signal.signal(sig, self._handle)
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._restore()

    def _restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.received = signum
        self._restore()  # a second signal acts as it would without the guard
        if self._depth:
            self._pending = signum
            return
        raise RunInterrupted(signum)

    @contextmanager
    def critical(self) -> Iterator[None]:
        """A block that a signal does not cut in two; the signal is raised when it ends."""
        self._depth += 1
        try:
            yield
        finally:
            self._depth -= 1
        if self._depth == 0 and self._pending is not None:
            signum, self._pending = self._pending, None
            raise RunInterrupted(signum)
