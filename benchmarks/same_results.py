"""Do two benchmark runs give the same figures? (timings, paths and where it ran aside)

    python benchmarks/same_results.py BEFORE AFTER

BEFORE and AFTER are output folders of ``python -m vsg_sim.benchmark`` (or their
``results.json``). Exit 0 when every episode and every summary figure is equal, 1 with the
first differences listed otherwise. The refactor of issue 19 was checked with it against the
default run committed before it::

    python -m vsg_sim.benchmark --workers 2 --out runs/after
    python benchmarks/same_results.py benchmarks/results/before_issue19 runs/after
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

#: Facts of the run, not of its results: where and how fast it went.
RUN_FACTS = ("wall_s", "peak_rss_mb", "run", "mean_episode_wall_ms")
CONFIG_PATHS = ("out", "data", "workers")


def load(path: Path) -> dict[str, Any]:
    """The results document of a run folder or file, without its timings and paths."""
    file = path / "results.json" if path.is_dir() else path
    try:
        doc = json.loads(file.read_text())
    except (OSError, ValueError) as exc:
        raise SystemExit(f"error: {file}: not a benchmark results file ({exc})") from None
    if not isinstance(doc, dict) or not {"config", "summary", "episodes"} <= set(doc):
        raise SystemExit(f"error: {file}: not a benchmark results file (no config / summary)")
    for e in doc["episodes"]:
        e.pop("wall_s", None)
    for key in RUN_FACTS:
        doc["summary"].pop(key, None)
    for key in CONFIG_PATHS:
        doc["config"].pop(key, None)
    return doc


def differences(a: dict[str, Any], b: dict[str, Any], limit: int = 10) -> list[str]:
    """Human-readable differences of two loaded documents (at most ``limit``). An option that
    only one of the two runs knows (added since) is not a difference: :func:`new_options`."""
    out: list[str] = []
    common = set(a["config"]) & set(b["config"])
    keys = sorted(k for k in common if a["config"][k] != b["config"][k])
    if keys:
        out.append(f"config differs in {keys}")
    if len(a["episodes"]) != len(b["episodes"]):
        out.append(f"{len(a['episodes'])} episodes against {len(b['episodes'])}")
    for x, y in zip(a["episodes"], b["episodes"], strict=False):
        if x != y and len(out) < limit:
            keys = sorted(k for k in x if x.get(k) != y.get(k))
            out.append(f"episode pair {x['pair']} n {x['n']} {x['planner']}: differs in {keys}")
    for key in sorted(set(a["summary"]) | set(b["summary"])):
        if a["summary"].get(key) != b["summary"].get(key) and len(out) < limit:
            out.append(f"summary[{key!r}] differs")
    return out


def new_options(a: dict[str, Any], b: dict[str, Any]) -> list[str]:
    """Options of the config that only one of the two runs has."""
    return sorted(set(a["config"]) ^ set(b["config"]))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("before", type=Path, help="run folder or results.json")
    parser.add_argument("after", type=Path, help="run folder or results.json")
    args = parser.parse_args(argv)
    before, after = load(args.before), load(args.after)
    diff = differences(before, after)
    if diff:
        print("DIFFERENT:\n  " + "\n  ".join(diff))
        return 1
    added = new_options(before, after)
    note = f" (options only one of them has: {', '.join(added)})" if added else ""
    print(f"identical: {args.before} and {args.after} give the same figures{note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
