"""SIGINT / SIGTERM become RunInterrupted; critical sections are not cut in two."""

from __future__ import annotations

import os
import signal

import pytest

from vsg_sim.runtime import RunInterrupted, SignalGuard


def test_sigterm_raises_run_interrupted_with_exit_code() -> None:
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(RunInterrupted) as info, SignalGuard():
        os.kill(os.getpid(), signal.SIGTERM)
        signal.sigtimedwait([], 0)  # let the handler run
        for _ in range(10**7):  # the handler runs between bytecodes at the latest
            pass
    assert info.value.exit_code == 143 and info.value.signal_name == "SIGTERM"
    assert signal.getsignal(signal.SIGTERM) is before


def test_signal_in_a_critical_section_is_raised_at_its_end() -> None:
    done = []
    with pytest.raises(RunInterrupted) as info, SignalGuard() as guard:
        with guard.critical():
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(10**6):
                pass
            done.append("section finished")
        done.append("after the section")  # not reached
    assert done == ["section finished"]
    assert info.value.exit_code == 130
    info.value.detail = "3 of 8 pairs kept"
    assert str(info.value) == "interrupted by SIGINT: 3 of 8 pairs kept"
