"""The shipped model's training setting, selected on VALIDATION: the candidates and the choice.

    python -m vsg_sim.experiments --table futures --out benchmarks/results/experiments
    for P in reference all; do for E in both sender; do
      python -m vsg_sim.experiments --table expected --models deltavsg --futures 64 \\
        --pairs $P --edge-relations $E --out benchmarks/results/selection/${P}_${E}
    done; done
    python benchmarks/select_setting.py          # writes benchmarks/results/selection/selection.md

Both studies score on the validation reference -> rescan pairs (their default split) with
seeds 0, 1, 2. The criterion, fixed before the runs: the highest mean over the variabilities
(state, position, instance) of DeltaVSG's expected AUROC, mean over the seeds (the training
runs' own early-stopping criterion is the validation mean AUROC). K comes from the futures
study (pairs = reference, edge relations = both); pairs and edge relations from the 2 x 2 grid
at K = 64. The test split is not read.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from vsg_sim.data.fileio import atomic_write_json, atomic_write_text

VARS = ("state", "position", "instance")
RESULTS = Path(__file__).resolve().parent / "results"


def _mean_auroc(row: dict[str, Any], key: str) -> float:
    return sum(float(row[v][key]["mean"]) for v in VARS) / len(VARS)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--futures", type=Path, default=RESULTS / "experiments" / "futures.json")
    ap.add_argument("--grid", type=Path, default=RESULTS / "selection")
    args = ap.parse_args(argv)
    try:
        futures = json.loads(args.futures.read_text())
        grid = {
            d.name: json.loads((d / "expected.json").read_text())
            for d in sorted(args.grid.iterdir())
            if (d / "expected.json").is_file()
        }
    except (OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    splits = {futures.get("split"), *(g.get("split") for g in grid.values())}
    if splits != {"validation"}:
        print(f"error: the candidates must be scored on validation, got {splits}", file=sys.stderr)
        return 2
    ks = [
        (r["futures"], _mean_auroc(r, "auroc")) for r in futures["rows"] if r["model"] == "deltavsg"
    ]
    cells = [(name, _mean_auroc(g["rows"]["deltavsg"], "auroc")) for name, g in grid.items()]
    best_k = max(ks, key=lambda t: t[1])
    best_cell = max(cells, key=lambda t: t[1])
    lines = [
        "# The shipped model's training setting, selected on validation",
        "",
        "Criterion: DeltaVSG's expected AUROC on the validation reference -> rescan pairs, mean",
        "over state / position / instance and over seeds 0, 1, 2 (`python benchmarks/"
        "select_setting.py`; the commands are in its docstring).",
        "",
        "| futures K (pairs reference, edge relations both) | mean E[AUROC] |",
        "|---|---|",
        *(f"| {k} | {v:.4f}{' (best)' if (k, v) == best_k else ''} |" for k, v in ks),
        "",
        "| pairs, edge relations (K = 64) | mean E[AUROC] |",
        "|---|---|",
        *(
            f"| {n.replace('_', ', ')} | {v:.4f}{' (best)' if (n, v) == best_cell else ''} |"
            for n, v in cells
        ),
        "",
        f"Selected: K = {best_k[0]}, {best_cell[0].replace('_', ' pairs, edge relations ')}.",
    ]
    doc = {
        "selected_on": "validation",
        "criterion": "mean over variabilities of DeltaVSG's expected AUROC, mean over seeds",
        "futures": [{"futures": k, "mean_expected_auroc": v} for k, v in ks],
        "grid": [{"cell": n, "mean_expected_auroc": v} for n, v in cells],
        "selected": {"futures": best_k[0], "cell": best_cell[0]},
    }
    atomic_write_text(args.grid / "selection.md", "\n".join(lines) + "\n")
    atomic_write_json(args.grid / "selection.json", doc)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
