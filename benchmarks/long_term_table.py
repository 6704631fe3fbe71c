"""Prediction quality by visit: static DeltaVSG, the online VSG and the history-only model.

Usage::

    .venv/bin/python benchmarks/long_term_table.py [--data-seeds 0,1,2] [--habit-spreads 0,1]
        [--scenes 478] [--visits 5] [--out benchmarks/results/long_term] [--quick]

For every habit spread and data seed a multi-visit set is generated (``--scenes`` places,
``--visits`` visits, the default tidy factor), the beliefs' prior strengths are fitted on its
validation split and the test places are replayed with the robot observing EVERY object at
every visit (full observation isolates the belief from the planner; the long-term benchmark,
``python -m vsg_sim.benchmark --visits 5``, feeds what its planner sensed instead). Per visit:
expected within-class and pooled position AUROC of each belief (against the generator's true
probabilities), the mean and spread over data seeds, and per seed the paired difference
online - static and online - history with its 95% BCa interval over test scenes. The
checkpoint is the shipped one (trained on the single-visit set of data seed 0). Writes
``prediction_by_visit.json`` and ``.md``; ``--quick``: 60 places, one seed, 200 draws. With
``--out`` every (habit spread, data seed) setting is journalled as it finishes
(``OUT/.long-term-table-run/``): ``--resume`` continues a killed run to the same tables,
``--restart`` discards it, and the two files appear as one set.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vsg_sim.benchmark.long_term_report import prediction_tables
from vsg_sim.data.fileio import atomic_write_json, atomic_write_text
from vsg_sim.data.visits import visit_sequences
from vsg_sim.learning.expected import ExpectedConfig
from vsg_sim.learning.long_term import fit_strengths, pooled_rate, replay_beliefs, visit_inputs
from vsg_sim.learning.prediction import Predictor
from vsg_sim.runtime import peak_rss_mb
from vsg_sim.synth import SynthConfig, generate

BELIEFS = ("static", "online", "history")


def one_setting(
    habit: float,
    seed: int,
    scenes: int,
    visits: int,
    predictor: Predictor,
    expected: ExpectedConfig,
) -> dict[str, Any]:
    """The per-visit prediction table of one (habit spread, data seed)."""
    ds, truth = generate(
        SynthConfig(num_scenes=scenes, seed=seed, visits=visits, habit_spread=habit)
    )
    cache: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def predict(scan_id: str) -> tuple[np.ndarray, np.ndarray]:
        if scan_id not in cache:
            vsg = predictor.predict(ds.scene_of_scan(scan_id).scan(scan_id))
            cache[scan_id] = (vsg.instance_ids, vsg.probabilities)
        return cache[scan_id]

    seqs = visit_sequences(ds)
    split = {sp: [s for s in seqs if s.split == sp] for sp in ("train", "validation", "test")}
    strengths = fit_strengths(
        visit_inputs(ds, split["validation"], predict, truth), pooled_rate(ds, split["train"])
    )
    test = visit_inputs(ds, split["test"], predict, truth)
    beliefs = replay_beliefs(test, strengths)
    results = [
        {
            "visits": [
                {
                    "visit": v.visit,
                    "ids": v.ids.tolist(),
                    "classes": v.classes.tolist(),
                    "y": v.y.tolist(),
                    "mask": v.mask.tolist(),
                    "p_true": v.p_true.tolist() if v.p_true is not None else None,
                    "beliefs": {b: bel[b].tolist() for b in BELIEFS},
                }
                for v, bel in zip(seq, seq_beliefs, strict=True)
            ]
        }
        for seq, seq_beliefs in zip(test, beliefs, strict=True)
    ]
    return {
        "strengths": strengths.to_json(),
        "test_places": len(test),
        "by_visit": prediction_tables(results, expected),
    }


def _markdown(doc: dict[str, Any]) -> str:
    lines = [
        "### Prediction of each visit's changes by visit (full observation)",
        "",
        "Expected within-class position AUROC (pooled in brackets) on the test places, mean "
        "± std over data seeds "
        f"{doc['data_seeds']}; online - static and online - history: the mean difference and "
        "how many seeds' 95% BCa intervals (over scenes) exclude zero on the positive side.",
        "",
        "| habit spread | visit | static | online | history | online - static | online - history "
        "| online - history (pooled) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for habit, row in doc["settings"].items():
        for t, cells in row["by_visit"].items():
            c = [f"{cells[b]['within']} ({cells[b]['pooled']})" for b in BELIEFS]
            c += [cells["online - static"], cells["online - history"],
                  cells["online - history (pooled)"]]  # fmt: skip
            lines.append(f"| {habit} | {t} | " + " | ".join(c) + " |")
    return "\n".join(lines) + "\n"


def _aggregate(per_seed: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for t in per_seed[0]["by_visit"]:
        cells: dict[str, Any] = {}
        for b in BELIEFS:
            w = [s["by_visit"][t][b]["position"]["auroc_within_class"] for s in per_seed]
            p = [s["by_visit"][t][b]["position"]["auroc"] for s in per_seed]
            cells[b] = {"within": f"{np.mean(w):.3f} ± {np.std(w):.3f}",
                        "pooled": f"{np.mean(p):.3f}"}  # fmt: skip
        for a, b, metric in (("online", "static", "auroc_within_class"),
                             ("online", "history", "auroc_within_class"),
                             ("online", "history", "auroc")):  # fmt: skip
            key = f"{a} - {b}: position {metric}"
            name = f"{a} - {b}" + (" (pooled)" if metric == "auroc" else "")
            diffs = [s["by_visit"][t]["differences"].get(key) for s in per_seed]
            diffs = [d for d in diffs if d is not None]
            if not diffs:
                cells[name] = "-"
                continue
            positive = sum(d["low"] > 0 for d in diffs)
            cells[name] = (
                f"{np.mean([d['diff'] for d in diffs]):+.3f} ({positive}/{len(diffs)} seeds *)"
            )
        out[t] = cells
    return out


#: The job's name in its output folder (``OUT/.long-term-table-run/``) and its outputs.
JOB = "long-term-table"
OUTPUTS = ("prediction_by_visit.json", "prediction_by_visit.md")


def _setup(spec: tuple[int, int, int, int]) -> tuple[Predictor, ExpectedConfig, int, int]:
    """A worker's context: the shipped model and the scoring budget."""
    scenes, visits, draws, boot = spec
    return Predictor.from_checkpoint(), ExpectedConfig(draws=draws, bootstrap=boot), scenes, visits


def _run_setting(context: tuple[Predictor, ExpectedConfig, int, int], task: list[Any]) -> Any:
    predictor, expected, scenes, visits = context
    habit, seed = float(task[0]), int(task[1])
    t0 = time.perf_counter()
    result = one_setting(habit, seed, scenes, visits, predictor, expected)
    print(f"habit {habit:g} seed {seed}: done ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return json.loads(json.dumps(result))  # as the journal holds it


def _journalled(
    args: argparse.Namespace,
    tasks: list[list[Any]],
    spec: tuple[int, int, int, int],
    document: Callable[[dict[str, Any]], dict[str, Any]],
) -> dict[str, Any]:
    """Every setting's table, each journalled in ``--out`` as it finishes (``--resume``
    continues it, ``--restart`` discards it), then ``document(results)`` written as one set."""
    from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT
    from vsg_sim.runtime import (
        RunFolder,
        SignalGuard,
        TaskCodec,
        Work,
        fingerprint,
        make_executor,
        run_journalled,
    )
    from vsg_sim.runtime.journal import file_digest

    options = {"settings": tasks, "scenes": spec[0], "visits": spec[1], "draws": spec[2],
               "bootstrap": spec[3], "checkpoint_sha256": file_digest(DEFAULT_CHECKPOINT)}  # fmt: skip
    config_hash, options = fingerprint(options)
    codec: TaskCodec[list[Any], Any] = TaskCodec(
        key=lambda t: f"{float(t[0]):g}-{int(t[1])}",
        task_to_json=list, task_from_json=list,
        result_to_json=lambda _t, r: r, result_from_json=lambda r: r,
    )  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    with SignalGuard() as guard, RunFolder(args.out, JOB, OUTPUTS) as folder:
        run = run_journalled(
            folder, work=Work(spec, _setup, _run_setting), plan=lambda: tasks, codec=codec,
            config_hash=config_hash, options=options, executor=make_executor(None, 1),
            guard=guard, resume=args.resume, restart=args.restart, progress=False,
            unit="setting",
        )  # fmt: skip
        doc = document({codec.key(t): run.results[codec.key(t)] for t in run.tasks})
        staging = folder.new_staging()
        atomic_write_json(staging / "prediction_by_visit.json", doc)
        atomic_write_text(staging / "prediction_by_visit.md", doc["markdown"])
        with guard.critical():
            folder.commit(run.run_id, config_hash)
    return doc


def _document(
    argv: Sequence[str] | None, args: argparse.Namespace, habits: list[float],
    seeds: list[int], scenes: int, results: dict[str, Any], t0: float,
) -> dict[str, Any]:  # fmt: skip
    """The results document of every setting's table."""
    settings: dict[str, Any] = {}
    for habit in habits:
        per_seed = [results[f"{habit:g}-{seed}"] for seed in seeds]
        settings[f"{habit:g}"] = {"per_seed": per_seed, "by_visit": _aggregate(per_seed)}
    doc = {
        "command": "python benchmarks/long_term_table.py " + " ".join(argv or sys.argv[1:]),
        "data_seeds": seeds,
        "scenes": scenes,
        "visits": args.visits,
        "observation": "full: every object at every visit",
        "selected_on": "validation",
        "settings": settings,
        "seconds": round(time.perf_counter() - t0, 1),
        "peak_rss_mb": round(peak_rss_mb(), 1),
    }
    doc["markdown"] = _markdown(doc)
    return doc


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data-seeds", default="0,1,2")
    ap.add_argument("--habit-spreads", default="0,1")
    ap.add_argument("--scenes", type=int, default=SynthConfig.num_scenes)
    ap.add_argument("--visits", type=int, default=5)
    ap.add_argument("--draws", type=int, default=1000)
    ap.add_argument("--bootstrap", type=int, default=1000)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--resume", action="store_true", help="continue the run journalled in --out")
    ap.add_argument("--restart", action="store_true", help="discard an interrupted run in --out")
    args = ap.parse_args(argv)
    seeds = [int(s) for s in args.data_seeds.split(",") if s]
    habits = [float(h) for h in args.habit_spreads.split(",") if h]
    scenes, draws, boot = args.scenes, args.draws, args.bootstrap
    if args.quick:
        seeds, scenes, draws, boot = seeds[:1], min(scenes, 60), 200, 200
    t0 = time.perf_counter()
    tasks = [[habit, seed] for habit in habits for seed in seeds]
    spec = (scenes, args.visits, draws, boot)
    document = lambda results: _document(argv, args, habits, seeds, scenes, results, t0)  # noqa: E731
    if args.out is None:
        context = _setup(spec)
        doc = document({f"{h:g}-{s}": _run_setting(context, [h, s]) for h, s in tasks})
    else:
        from vsg_sim.data.fileio import OutputError
        from vsg_sim.runtime import JournalError

        try:
            doc = _journalled(args, tasks, spec, document)
        except (JournalError, OutputError) as exc:  # other options, a full disk: one line
            print(f"error: {exc}", file=sys.stderr)
            return 2
    sys.stdout.write(doc["markdown"] if args.out is None else json.dumps(
        {k: doc[k] for k in ("seconds", "peak_rss_mb")}) + "\n" + doc["markdown"])  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
