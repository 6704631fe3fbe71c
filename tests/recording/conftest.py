"""Says plainly at the end of a run whether the browser test of the web viewer ran."""

from __future__ import annotations

from typing import Any

BROWSER_TEST = "tests/recording/test_web_browser.py"


def pytest_terminal_summary(terminalreporter: Any) -> None:
    for outcome in ("passed", "failed", "skipped"):
        for report in terminalreporter.stats.get(outcome, []):
            if BROWSER_TEST not in getattr(report, "nodeid", "") or report.when == "teardown":
                continue
            if outcome == "skipped":
                reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else ""
                message = f"browser test SKIPPED: {reason.removeprefix('Skipped: ')}"
            elif report.when != "call":
                continue
            else:
                info = dict(report.user_properties)
                message = f"browser test {outcome.upper()}" + (
                    f": the viewer held the recording after {info['load_s']:.0f} s, "
                    f"the test took {info['total_s']:.0f} s (target <= 90 s)"
                    if info
                    else ""
                )
            terminalreporter.write_line(message, bold=True)
