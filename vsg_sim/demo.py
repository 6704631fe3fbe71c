"""``python -m vsg_sim.demo`` (what ``make demo`` runs): the main job on the embedded default.

Until the planner benchmark lands, the main job is the data pipeline end to end: generate the
default synthetic 3RScan data set (cached after the first run), read it back through the
3RScan reader, and print its change statistics beside the real 3RScan figures.
"""

from __future__ import annotations

import sys
import time

from vsg_sim.data import EXPECTED_ERRORS
from vsg_sim.rscan import load_dataset
from vsg_sim.statistics import dataset_statistics, format_statistics


def main() -> int:
    from vsg_sim.synth import default_dataset_root

    try:
        t0 = time.perf_counter()
        root = default_dataset_root()
        t1 = time.perf_counter()
        dataset = load_dataset(root, progress=True)
        t2 = time.perf_counter()
    except EXPECTED_ERRORS as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"data set: {root}  (ready in {t1 - t0:.1f} s, loaded in {t2 - t1:.1f} s)")
    print(format_statistics(dataset_statistics(dataset)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
