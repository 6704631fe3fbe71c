"""How dense the changes are in the benchmark's pairs: the share of inspectable objects that changed.

    python benchmarks/change_density.py [--split test] [--data DIR]

Prints, over the reference -> rescan pairs of the split of the default synthetic set, the mean
and median share of inspectable prior objects (what the env offers as actions) that truly
changed, and the mean number of inspectable objects. The README quotes it to explain why
Coverage is hard to beat there. ``--data`` reads another 3RScan-format folder instead.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from vsg_sim.envs.change_detection import VSGChangeDetectionEnv
from vsg_sim.synth import resolve_data_root


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--split", default="test")
    parser.add_argument("--data", type=Path, default=None, help="(the default synthetic set)")
    args = parser.parse_args(argv)
    env = VSGChangeDetectionEnv(str(resolve_data_root(args.data)), split=args.split)
    shares, counts = [], []
    for scene in env.dataset.split(args.split):
        for rescan in scene.rescans:
            _, changed = env.true_changes(scene, scene.scene_id, rescan.scan_id)
            shares.append(float(changed.mean()))
            counts.append(len(changed))
    print(f"{len(shares)} reference -> rescan pairs of the {args.split} split")
    print(
        f"changed share of inspectable objects: mean {np.mean(shares):.3f}, median {np.median(shares):.3f}"
    )
    print(f"inspectable objects per pair: mean {np.mean(counts):.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
