"""Issues 15 and 25: every bad input refused by the command line with one error line,
exit status 2, no traceback, within 60 s and 3 GB.

Usage::

    .venv/bin/python benchmarks/bench_bad_inputs.py [--only SUBSTRING] [--json]

``--only`` runs the cases whose name holds the text (``--only "JSON nested 100k"``: one
case, a smoke run; ``--only symlinks``: the symlink cases of the issue-25 table).

Every case is built from a copy of the hand-built ``tests/resources/tiny3rscan`` folder (the
data cases are the tables of ``tests/data/test_reader_refusals.py`` and, issue 25's "one
loader, one answer", ``tests/data/bad_datasets.py``: malformed data sets in 12 categories and
valid edge cases, which must load) or from a tampered copy of the shipped checkpoint, then the
real command runs in a fresh process: ``python -m vsg_sim.data validate`` (and ``stats`` for
the representative subset) for data, ``vsg_sim.predict`` / ``evaluate`` / ``benchmark`` for
checkpoints and for a non-rigid transform in the split the simulator uses. Each row gives the
exit status, the wall time and the peak RSS of that process (``wait4``), and the last line of
its stderr; a case of the issue-25 table must also print the error its table names (a valid
one: exit status 0). The script exits 1 if any case misses the target.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # the case table lives in the tests package

from tests.data.bad_datasets import CASES as LOADER_CASES  # noqa: E402
from tests.data.bad_datasets import CATEGORIES, MALFORMED  # noqa: E402
from tests.data.bad_datasets import build as build_case  # noqa: E402
from tests.data.test_reader_refusals import CASES, copy_tiny, edit_json  # noqa: E402
from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT  # noqa: E402

TINY = REPO / "tests" / "resources" / "tiny3rscan"
#: Run by a fresh, small interpreter: forks the command and reports the command's own peak RSS.
#: (A child forked straight from this process would inherit this process's peak RSS, torch
#: included, as its ``ru_maxrss``.)
LAUNCHER = """
import os, sys
out, argv = sys.argv[1], sys.argv[2:]
pid = os.fork()
if pid == 0:
    os.execv(argv[0], argv)
_, status, usage = os.wait4(pid, 0)
with open(out, "w") as f:
    f.write(str(usage.ru_maxrss))
sys.exit(os.waitstatus_to_exitcode(status))
"""
LIMIT_S = 60.0
LIMIT_MB = 3 * 1024.0


@dataclass
class Case:
    name: str
    argv: list[str]  # after `python -m`
    prefix: tuple[str, ...] = ()  # e.g. setpriv
    close_stdout: bool = False  # the reader of stdout goes away at once (`| head`)
    expect: int = 2
    message: str | None = None  # a regular expression the last stderr line must match


@dataclass
class Outcome:
    case: Case
    status: int
    seconds: float
    peak_mb: float
    last_line: str
    traceback: bool

    @property
    def ok(self) -> bool:
        message_ok = (
            self.case.close_stdout or self.case.expect == 0 or self.last_line.startswith("error: ")
        ) and (
            self.case.message is None or re.search(self.case.message, self.last_line) is not None
        )
        return (
            self.status == self.case.expect
            and message_ok
            and not self.traceback
            and self.seconds < LIMIT_S
            and self.peak_mb < LIMIT_MB
        )


def run(case: Case, work: Path) -> Outcome:
    rss_file = work / "maxrss.txt"
    program = shutil.which(case.prefix[0]) if case.prefix else None
    cmd = [*([program] if program else []), *case.prefix[1:], sys.executable, "-m", *case.argv]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    t0 = time.perf_counter()
    stdout = subprocess.PIPE if case.close_stdout else subprocess.DEVNULL
    proc = subprocess.Popen(
        [sys.executable, "-c", LAUNCHER, str(rss_file), *cmd],
        stdout=stdout,
        stderr=subprocess.PIPE,
        cwd=REPO,
        env=env,
    )
    if case.close_stdout and proc.stdout is not None:
        proc.stdout.close()
    assert proc.stderr is not None
    err = proc.stderr.read().decode(errors="replace")
    status = proc.wait()
    seconds = time.perf_counter() - t0
    lines = [ln for ln in err.replace("\r", "\n").splitlines() if ln.strip()]
    return Outcome(
        case,
        status,
        seconds,
        int(rss_file.read_text()) / 1024.0,  # Linux: KiB
        lines[-1] if lines else "",
        "Traceback" in err,
    )


def data_cases(work: Path) -> list[Case]:
    out = []
    for k, (name, file, edit, _) in enumerate(CASES):
        root = copy_tiny(TINY, work / f"case{k}")
        edit_json(root / file, edit)
        out.append(Case(name, ["vsg_sim.data", "validate", str(root)]))

    def variant(name: str, change: Callable[[Path], None]) -> Case:
        root = copy_tiny(TINY, work / name.replace(" ", "_"))
        change(root)
        return Case(name, ["vsg_sim.data", "validate", str(root)])

    def deep(root: Path) -> None:
        (root / "3RScan.json").write_text("[" * 100_000 + "]" * 100_000)

    def huge(root: Path) -> None:
        with open(root / "3DSSG" / "objects.json", "r+b") as f:
            f.truncate(4 * 2**30)  # sparse: 4 GiB on paper

    def fifo(root: Path) -> None:
        (root / "scan-a1" / "semseg.v2.json").unlink()
        os.mkfifo(root / "scan-a1" / "semseg.v2.json")

    def folder(root: Path) -> None:
        (root / "3DSSG" / "relationships.json").unlink()
        (root / "3DSSG" / "relationships.json").mkdir()

    out += [
        variant("JSON nested 100k deep", deep),
        variant("4 GiB objects.json", huge),
        variant("FIFO for semseg.v2.json", fifo),
        variant("folder for relationships.json", folder),
    ]
    locked = copy_tiny(TINY, work / "locked")
    (locked / "scan-a2").chmod(0)
    prefix: tuple[str, ...] = ()
    if os.geteuid() == 0 and shutil.which("setpriv"):  # root ignores file modes otherwise
        prefix = ("setpriv", "--bounding-set", "-dac_override,-dac_read_search")
    out.append(Case("unreadable scan folder", ["vsg_sim.data", "validate", str(locked)], prefix))
    out.append(
        Case(
            "stats | head (closed pipe)",
            ["vsg_sim.data", "stats", str(TINY)],
            close_stdout=True,
            expect=141,
        )
    )
    return out


def loader_cases(work: Path) -> list[Case]:
    """Issue 25's table: every case through ``validate``, the representative ones through
    ``stats`` as well; a valid data set must load (exit status 0)."""
    out = []
    for k, c in enumerate(LOADER_CASES):
        root = build_case(c, TINY, work / f"loader{k}")
        commands = ("validate", "stats") if c.everywhere else ("validate",)
        for command in commands:
            out.append(
                Case(
                    f"{c.category}: {c.name}: {command}",
                    ["vsg_sim.data", command, str(root)],
                    expect=0 if c.message is None else 2,
                    message=c.message,
                )
            )
    return out


def simulator_cases(work: Path) -> list[Case]:
    """A scaled transform in the test split: what once made env.reset allocate over 20 GB."""
    root = copy_tiny(TINY, work / "scaled_test")

    def scaled(doc: Any) -> None:
        rescan = doc[1]["scans"][0]  # ref-t -> scan-t1, the test split
        rescan["transform"] = [2.0, 0, 0, 0, 0, 2.0, 0, 0, 0, 0, 2.0, 0, 0, 0, 0, 1.0]
        rescan["rigid"] = []

    edit_json(root / "3RScan.json", scaled)
    out_dir = work / "bench_out"
    return [
        Case("scaled test transform: validate", ["vsg_sim.data", "validate", str(root)]),
        Case(
            "scaled test transform: benchmark",
            [
                "vsg_sim.benchmark",
                "--quick",
                "--data",
                str(root),
                "--planners",
                "coverage",
                "--out",
                str(out_dir),
            ],
        ),
    ]


def checkpoint_cases(work: Path) -> list[Case]:
    def tampered(name: str, change: Callable[[dict[str, Any]], None]) -> Path:
        raw = torch.load(DEFAULT_CHECKPOINT, map_location="cpu", weights_only=True)
        change(raw)
        path = work / f"{name}.pt"
        torch.save(raw, path)
        return path

    def nan(raw: dict[str, Any]) -> None:
        for key, value in raw["state_dict"].items():
            if value.is_floating_point() and key != "calibration":
                value.fill_(float("nan"))

    nan_pt = tampered("nan_weights", nan)
    negative = tampered(
        "negative_slope", lambda raw: raw["state_dict"]["calibration"].__setitem__((0, 0), -1.0)
    )
    foreign = tampered("foreign_taxonomy", lambda raw: raw.__setitem__("taxonomy_digest", "0" * 64))
    tiny = str(TINY)
    return [
        Case("NaN weights: predict", ["vsg_sim.predict", tiny, "--scan", "ref-a", "--checkpoint", str(nan_pt)]),
        Case("NaN weights: evaluate", ["vsg_sim.evaluate", "--checkpoint", str(nan_pt), "--data", tiny]),
        Case("negative calibration slope: evaluate", ["vsg_sim.evaluate", "--checkpoint", str(negative), "--data", tiny]),
        Case(
            "foreign taxonomy: benchmark",
            ["vsg_sim.benchmark", "--quick", "--data", tiny, "--checkpoint", str(foreign), "--out", str(work / "b2")],
        ),
    ]  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", default="", help="run only the cases whose name holds this text")
    ap.add_argument("--json", action="store_true", help="print JSON rows instead of a table")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        cases = (
            data_cases(work) + loader_cases(work) + simulator_cases(work) + checkpoint_cases(work)
        )
        cases = [c for c in cases if args.only in c.name]
        if not cases:
            print(f"error: no case name holds {args.only!r}", file=sys.stderr)
            return 2
        outcomes = []
        try:
            for case in cases:
                outcomes.append(run(case, work))
                o = outcomes[-1]
                if not args.json:
                    mark = "ok  " if o.ok else "MISS"
                    line = o.last_line.replace(str(work), "<tmp>")[:140]
                    print(
                        f"{mark} {o.status:>3} {o.seconds:5.1f} s {o.peak_mb:6.0f} MB  {case.name}: {line}"
                    )
        finally:
            (work / "locked" / "d" / "scan-a2").chmod(0o755)  # let the folder be removed
    met = sum(o.ok for o in outcomes)
    if args.json:
        rows = [
            {"case": o.case.name, "status": o.status, "seconds": round(o.seconds, 2),
             "peak_mb": round(o.peak_mb), "traceback": o.traceback, "ok": o.ok}
            for o in outcomes
        ]  # fmt: skip
        print(json.dumps(rows, indent=1))
    worst_s = max((o.seconds for o in outcomes), default=0.0)
    worst_mb = max((o.peak_mb for o in outcomes), default=0.0)
    print(
        f"issue 25 table: {len(LOADER_CASES)} data sets ({len(MALFORMED)} malformed in "
        f"{len(CATEGORIES)} categories, {len(LOADER_CASES) - len(MALFORMED)} valid)",
        file=sys.stderr if args.json else sys.stdout,
    )
    print(
        f"{met}/{len(outcomes)} cases answered as targeted (exit 2 with one error line, or 0 "
        "for a valid data set; no traceback, "
        f"< {LIMIT_S:g} s, < {LIMIT_MB / 1024:g} GB); slowest {worst_s:.1f} s, largest {worst_mb:.0f} MB",
        file=sys.stderr if args.json else sys.stdout,
    )
    return 0 if met == len(outcomes) else 1


if __name__ == "__main__":
    sys.exit(main())
