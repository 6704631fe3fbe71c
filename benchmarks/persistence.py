"""Cross-visit persistence: real 3RScan against the multi-visit generator (issue 22).

Usage::

    .venv/bin/python benchmarks/persistence.py --real-root DIR [--scenes 478] [--visits 5]
        [--seeds 0,1,2] [--settings default,none] [--out FILE]

``DIR`` holds the public ``3RScan.json`` and ``3DSSG_subset_relationships_validation.json``
(where a user downloads them: docs/real_data.md). The statistic (vsg_sim.data.persistence):
over every non-structural reference object and every ordered pair (A, B) of two rescans of
its reference, P(moved in B | moved in A) and P(moved in B | not moved in A), "moved" meaning
listed in the rescan's ``rigid`` list, with percentile intervals from a bootstrap over
references. Each generated set (``--scenes`` references, ``--visits`` chained visits, each data
seed) is measured the same way; ``default`` is the shipped habit spread and tidy factor,
``none`` turns both off (habit 0, tidy 1: chained visits without memory of a home).
Prints one JSON object (``--out`` also writes it); a smoke run: ``--scenes 8 --seeds 0``.
With ``--out FILE`` every (setting, data seed) is journalled beside it as it finishes
(``.persistence-run/`` in FILE's folder): ``--resume`` continues a killed run to the same
figures, ``--restart`` discards it.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vsg_sim.data.formats import DatasetWarning
from vsg_sim.data.persistence import dataset_triples, metadata_triples, persistence
from vsg_sim.data.reader import read_scenes_index
from vsg_sim.data.subset import read_3dssg_subset
from vsg_sim.data.taxonomy import default_taxonomy
from vsg_sim.learning.experiments.real_data import merge_subset
from vsg_sim.synth import SynthConfig, generate
from vsg_sim.synth.config import DEFAULT_HABIT_SPREAD, DEFAULT_TIDY_FACTOR

SETTINGS = {
    "default": (DEFAULT_HABIT_SPREAD, DEFAULT_TIDY_FACTOR),
    "none": (0.0, 1.0),
    "habit_only": (DEFAULT_HABIT_SPREAD, 1.0),
}
SUBSET_FILE = "3DSSG_subset_relationships_validation.json"


def real_statistic(root: Path, resamples: int) -> dict[str, object]:
    """The statistic on the public metadata under ``root``."""
    taxonomy = default_taxonomy()
    with warnings.catch_warnings():  # real 3RScan's known quirks (rigid objects listed twice)
        warnings.simplefilter("ignore", DatasetWarning)
        index = read_scenes_index(root / "3RScan.json")
    graphs = merge_subset(read_3dssg_subset(root / SUBSET_FILE, taxonomy), root / SUBSET_FILE)
    objects = {
        scan: {int(i): taxonomy.classes[int(c)].label for i, c in zip(ids, cls, strict=True)}
        for scan, (ids, cls, _) in graphs.items()
    }
    triples = metadata_triples(index, objects)
    return persistence(triples, np.random.default_rng(0), resamples).to_json()


#: The job's name in the folder of ``--out`` (``.persistence-run/`` while a run is live).
JOB = "persistence"


def _setup(spec: tuple[int, int, int]) -> tuple[int, int, int]:
    return spec


def _measure(spec: tuple[int, int, int], task: list[Any]) -> dict[str, Any]:
    """One (setting, data seed): generate the set, measure the statistic; JSON-ready."""
    scenes, visits, resamples = spec
    name, seed = str(task[0]), int(task[1])
    habit, tidy = SETTINGS[name]
    config = SynthConfig(
        num_scenes=scenes, seed=seed, visits=visits, habit_spread=habit, tidy_factor=tidy
    )
    t0 = time.perf_counter()
    dataset, _ = generate(config)
    seconds = time.perf_counter() - t0
    stat = persistence(dataset_triples(dataset), np.random.default_rng(0), resamples)
    row = json.loads(json.dumps({**stat.to_json(), "generate_s": round(seconds, 1)}))
    print(f"{name} seed {seed}: {row}", file=sys.stderr)
    return row


def _journalled(
    args: argparse.Namespace, tasks: list[list[Any]], spec: tuple[int, int, int],
    document: Callable[[dict[str, Any]], dict[str, Any]],
) -> dict[str, Any]:  # fmt: skip
    """Every (setting, seed) journalled beside ``--out`` as it finishes (``--resume``
    continues it, ``--restart`` discards it), then ``document(rows)`` committed as the set."""
    from vsg_sim.data.fileio import atomic_write_json
    from vsg_sim.runtime import (
        RunFolder,
        SignalGuard,
        TaskCodec,
        Work,
        fingerprint,
        make_executor,
        run_journalled,
    )

    options = {"tasks": tasks, "scenes": spec[0], "visits": spec[1], "resamples": spec[2],
               "real_root": None if args.real_root is None else str(args.real_root)}  # fmt: skip
    config_hash, options = fingerprint(options)
    codec: TaskCodec[list[Any], Any] = TaskCodec(
        key=lambda t: f"{t[0]}-{int(t[1])}", task_to_json=list, task_from_json=list,
        result_to_json=lambda _t, r: r, result_from_json=lambda r: r,
    )  # fmt: skip
    folder_path = args.out.parent
    folder_path.mkdir(parents=True, exist_ok=True)
    with SignalGuard() as guard, RunFolder(folder_path, JOB, (args.out.name,)) as folder:
        run = run_journalled(
            folder, work=Work(spec, _setup, _measure), plan=lambda: tasks, codec=codec,
            config_hash=config_hash, options=options, executor=make_executor(None, 1),
            guard=guard, resume=args.resume, restart=args.restart, progress=False,
            unit="setting",
        )  # fmt: skip
        doc = document({codec.key(t): run.results[codec.key(t)] for t in run.tasks})
        atomic_write_json(folder.new_staging() / args.out.name, doc)
        with guard.critical():
            folder.commit(run.run_id, config_hash)
    return doc


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--real-root", type=Path, default=None, help="public 3RScan metadata folder")
    ap.add_argument("--scenes", type=int, default=SynthConfig.num_scenes)
    ap.add_argument("--visits", type=int, default=5)
    ap.add_argument("--seeds", default="0,1,2", help="data seeds (comma-separated)")
    ap.add_argument("--settings", default="default,none", help=f"of {sorted(SETTINGS)}")
    ap.add_argument("--resamples", type=int, default=2000)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--resume", action="store_true", help="continue the run journalled by --out")
    ap.add_argument("--restart", action="store_true", help="discard an interrupted run there")
    args = ap.parse_args(argv)
    settings = [s for s in args.settings.split(",") if s]
    unknown = sorted(set(settings) - set(SETTINGS))
    if unknown:
        ap.error(f"--settings: unknown {unknown}; expected some of {sorted(SETTINGS)}")
    seeds = [int(s) for s in args.seeds.split(",") if s]
    out: dict[str, object] = {
        "command": "python benchmarks/persistence.py " + " ".join(argv or sys.argv[1:]),
        "selected_on": "none",
        "selection": "nothing is chosen by the run (the generator's habit spread and tidy factor "
        "were set by comparing this statistic with the real one: docs/long_term.md)",
        "statistic": "P(moved in B | moved in A), P(moved in B | not moved in A); "
        "non-structural reference objects, ordered rescan pairs, moved = listed in 'rigid'",
    }
    if args.real_root is not None:
        out["real"] = real_statistic(args.real_root, args.resamples)

    def document(rows: dict[str, Any]) -> dict[str, Any]:
        generated = {
            name: {"habit_spread": SETTINGS[name][0], "tidy_factor": SETTINGS[name][1],
                   "seeds": {str(seed): rows[f"{name}-{seed}"] for seed in seeds}}
            for name in settings
        }  # fmt: skip
        return {**out, "generated": {"scenes": args.scenes, "visits": args.visits,
                                     "settings": generated}}  # fmt: skip

    tasks = [[name, seed] for name in settings for seed in seeds]
    spec = (args.scenes, args.visits, args.resamples)
    if args.out is None:
        doc = document({f"{n}-{s}": _measure(spec, [n, s]) for n, s in tasks})
    else:
        from vsg_sim.data.fileio import OutputError
        from vsg_sim.runtime import JournalError

        try:
            doc = _journalled(args, tasks, spec, document)
        except (JournalError, OutputError) as exc:  # other options, a full disk: one line
            print(f"error: {exc}", file=sys.stderr)
            return 2
    sys.stdout.write(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
