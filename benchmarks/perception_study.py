"""How DeltaVSG and the class prior fare on perceived scene graphs instead of annotated ones.

    python benchmarks/perception_study.py [--levels none,realistic,poor] [--seeds 0] [--quick]
        [--split test] [--data DIR] [--checkpoint C] [--compare NAME=PATH ...] [--out FILE.json]

For each perception level of :mod:`vsg_sim.data.perception`, every reference scan of the split
(default: test) of the default synthetic set is perceived (objects missed by size, similar
classes confused, boxes noised, relations missed and invented; rescans stay true), and the
shipped DeltaVSG (``Predictor.from_checkpoint()``, trained on TRUE graphs) and the class prior
(the per-class training rates of :func:`vsg_sim.benchmark.priors.class_change_rates`, read at
the PERCEIVED class) predict on the perceived references. Both are scored on the detected
objects against the TRUE reference -> rescan labels (and the generator's true probabilities)
with the project's metrics (:func:`vsg_sim.learning.expected_section.expected_section`):
pooled and within-class AUROC (within the TRUE class) of position and instance, realised and
expected, and the paired scene-bootstrap BCa interval of DeltaVSG minus the class prior. A
missed object is simply not scored: the "missed changes" column is the share of the true
changes that fall on missed objects, which no map of that level can show.

``--compare NAME=PATH`` (repeatable) scores further checkpoints on the same perceived graphs
(e.g. DeltaVSG trained on perceived graphs, ``python -m vsg_sim.train --perception realistic``)
with the paired differences NAME - deltavsg and NAME - class_prior; compare them with
``--split validation`` and read the chosen one on test once.

Prints a markdown table; ``--out`` writes everything as JSON. ``--quick``: 200 outcome draws
and 100 bootstrap replicates (the default: 2,000 and 1,000). The levels' figures are
order-of-magnitude choices (the :class:`~vsg_sim.data.perception.PerceptionConfig` docstring
says where they come from), so the table shows how the ranking and the gap behave under
perception error of that size, not what a particular pipeline would give.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from vsg_sim.benchmark.priors import class_change_rates
from vsg_sim.data.fileio import atomic_write_text
from vsg_sim.data.labels import INSTANCE, POSITION, LabelConfig, pair_labels
from vsg_sim.data.perception import (
    PERCEPTION_LEVELS,
    PerceptionConfig,
    perceive_dataset,
    perception_config,
)
from vsg_sim.data.reader import load_dataset
from vsg_sim.data.scene import Dataset, Scene
from vsg_sim.data.taxonomy import Taxonomy, default_taxonomy
from vsg_sim.learning.dataset import TruthMapping, align_truth
from vsg_sim.learning.evaluation import clean_json, load_truth
from vsg_sim.learning.expected import ExpectedConfig, TruthRows
from vsg_sim.learning.expected_section import expected_section, headline
from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT, Predictor
from vsg_sim.synth import resolve_data_root

MODEL, PRIOR, ON_TRUE = "deltavsg", "class_prior", "deltavsg_true_graph"
#: The paired differences with intervals: the gap over the class prior on the perceived graph,
#: and what perception costs DeltaVSG on the same objects.
DIFFERENCES = ((MODEL, PRIOR), (MODEL, ON_TRUE))
#: The variabilities the table shows (state is in the JSON).
SHOWN = ("position", "instance")


def true_pairs(
    scenes: Sequence[Scene], truth: TruthMapping, labels: LabelConfig
) -> dict[str, list[tuple[Any, np.ndarray]]]:
    """Scene id -> per rescan: the TRUE labels of every reference object and its true
    probabilities (reference order)."""
    out: dict[str, list[tuple[Any, np.ndarray]]] = {}
    for scene in scenes:
        ref = scene.scene_id
        out[ref] = []
        for rescan in scene.rescans:
            lab = pair_labels(scene, ref, rescan.scan_id, labels)
            ids, probs = truth[(ref, rescan.scan_id)]
            out[ref].append((lab, align_truth(lab.instance_ids, np.asarray(ids), probs, ref)))
    return out


def perceived_rows(
    true_scenes: Sequence[Scene],
    perceived: Dataset,
    pairs: dict[str, list[tuple[Any, np.ndarray]]],
    context: dict[str, Any],
) -> tuple[TruthRows, dict[str, np.ndarray], dict[str, Any]]:
    """The rows (detected object, pair) with their true labels, the scores (DeltaVSG and the
    class prior on the perceived graph, DeltaVSG on the true graph of the same objects), and
    what the perception did (detected and relabelled shares, missed changes)."""
    predictor: Predictor = context["predictor"]
    rates: np.ndarray = context["rates"]
    on_true: dict[str, np.ndarray] = context["on_true"]
    compared: dict[str, Predictor] = context.get("compared", {})
    models = (MODEL, PRIOR, ON_TRUE, *compared)
    names = ("p", "y", "m", "c", "s", *models)
    cols: dict[str, list[np.ndarray]] = {k: [] for k in names}
    n = {"objects": 0, "detected": 0, "relabelled": 0, "relations": 0, "perceived_relations": 0}
    missed = np.zeros(2)
    changes = np.zeros(2)
    errors: list[np.ndarray] = []
    scene_ids = tuple(s.scene_id for s in true_scenes)
    for k, (true, seen) in enumerate(zip(true_scenes, perceived, strict=True)):
        t, p = true.reference.objects, seen.reference.objects
        rows = np.searchsorted(t.instance_ids, p.instance_ids)
        prob = predictor.predict(seen.reference, to_reference=np.eye(4)).probabilities
        other = {
            name: m.predict(seen.reference, to_reference=np.eye(4)).probabilities
            for name, m in compared.items()
        }
        n["objects"] += len(t)
        n["detected"] += len(p)
        n["relabelled"] += int((t.class_ids[rows] != p.class_ids).sum())
        n["relations"] += len(true.reference.relationships)
        n["perceived_relations"] += len(seen.reference.relationships)
        errors.append(np.linalg.norm(p.centroids - t.centroids[rows], axis=1))
        gone = np.ones(len(t), dtype=bool)
        gone[rows] = False
        for lab, p_true in pairs[true.scene_id]:
            for j, v in enumerate((POSITION, INSTANCE)):
                hit = lab.y[:, v] & lab.mask[:, v]
                changes[j] += hit.sum()
                missed[j] += (hit & gone).sum()
            cols["p"].append(p_true[rows])
            cols["y"].append(lab.y[rows])
            cols["m"].append(lab.mask[rows])
            cols["c"].append(t.class_ids[rows])
            cols["s"].append(np.full(len(rows), k, dtype=np.int64))
            cols[MODEL].append(prob)
            cols[PRIOR].append(rates[p.class_ids])
            cols[ON_TRUE].append(on_true[true.scene_id][rows])
            for name, q in other.items():
                cols[name].append(q)
    cat = {k: np.concatenate(v) for k, v in cols.items()}
    rows_out = TruthRows(cat["p"], cat["y"], cat["m"], cat["c"], cat["s"], scene_ids)
    err = np.concatenate(errors)
    stats = {
        **n,
        "detected_share": n["detected"] / max(n["objects"], 1),
        "relabelled_share": n["relabelled"] / max(n["detected"], 1),
        "relations_share": n["perceived_relations"] / max(n["relations"], 1),
        "centroid_error_median_m": float(np.median(err)) if len(err) else 0.0,
        "missed_changes": {
            v: float(missed[j] / changes[j]) if changes[j] else 0.0 for j, v in enumerate(SHOWN)
        },
    }
    return rows_out, {k: cat[k] for k in models}, stats


def study_level(
    config: PerceptionConfig,
    scenes: Sequence[Scene],
    context: dict[str, Any],
    expected: ExpectedConfig,
    seed: int,
) -> dict[str, Any]:
    """One level: perceive, predict, score (the JSON record of the level)."""
    tax: Taxonomy = context["taxonomy"]
    perceived = perceive_dataset(Dataset(tuple(scenes), ""), config, seed, tax)
    rows, scores, stats = perceived_rows(scenes, perceived, context["pairs"], context)
    section = expected_section(scores, rows, expected, differences(context))
    return {"config": asdict(config), "perception": stats, "expected": section}


def differences(context: dict[str, Any]) -> tuple[tuple[str, str], ...]:
    """The paired differences of a run: :data:`DIFFERENCES`, and every compared checkpoint
    minus the main one and minus the class prior."""
    extra = [(k, b) for k in context.get("compared", {}) for b in (MODEL, PRIOR)]
    return (*DIFFERENCES, *extra)


def _row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def table(levels: dict[str, dict[str, Any]]) -> str:
    """Two markdown tables: what perception did and the realised AUROCs (pooled, within the
    true class); then the paired differences with their 95% intervals."""
    first = next(iter(levels.values()))["expected"]["reports"]
    compared = [k for k in first if k not in (MODEL, PRIOR, ON_TRUE)]
    head = ["level", "detected", "relabelled", "missed changes (pos / inst)"]
    for v in SHOWN:
        head += [f"{v}: DeltaVSG", "within", "prior", "DeltaVSG on true graph"]
        head += [f"{k}{w}" for k in compared for w in ("", " within")]
    lines = [_row(head), "|---" * len(head) + "|"]
    for name, rec in levels.items():
        st, rep = rec["perception"], rec["expected"]["reports"]
        mc = st["missed_changes"]
        cells = [name, f"{st['detected_share']:.3f}", f"{st['relabelled_share']:.3f}"]
        cells.append(f"{mc['position']:.3f} / {mc['instance']:.3f}")
        for v in SHOWN:
            cells += [
                f"{headline(rep[MODEL], v, 'auroc'):.3f}",
                f"{headline(rep[MODEL], v, 'auroc_within_class'):.3f}",
                f"{headline(rep[PRIOR], v, 'auroc'):.3f}",
                f"{headline(rep[ON_TRUE], v, 'auroc'):.3f}",
            ]
            for k in compared:
                cells += [
                    f"{headline(rep[k], v, 'auroc'):.3f}",
                    f"{headline(rep[k], v, 'auroc_within_class'):.3f}",
                ]
        lines.append(_row(cells))
    head = ["level", "difference"] + [f"{v} {m}" for v in SHOWN for m in ("AUROC", "within")]
    lines += ["", _row(head), "|---" * len(head) + "|"]
    for name, rec in levels.items():
        for key, diff in rec["expected"]["differences"].items():
            cells = [name, key]
            for v in SHOWN:
                for m in ("auroc", "auroc_within_class"):
                    c = diff[v][m]
                    cells.append(f"{c['diff']:+.3f} [{c['low']:+.3f}, {c['high']:+.3f}]")
            lines.append(_row(cells))
    return "\n".join(lines)


def parse(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--levels", default=",".join(PERCEPTION_LEVELS))
    parser.add_argument(
        "--seeds", default="0", help="comma-separated perception seeds (a table row each)"
    )
    parser.add_argument("--split", default="test", choices=("validation", "test"))
    parser.add_argument("--quick", action="store_true", help="200 draws, 100 replicates")
    parser.add_argument("--data", type=Path, default=None, help="(the default synthetic set)")
    parser.add_argument("--checkpoint", type=Path, default=DEFAULT_CHECKPOINT)
    parser.add_argument(
        "--compare",
        action="append",
        default=[],
        metavar="NAME=PATH",
        help="another checkpoint scored on the same perceived graphs, with its differences "
        "to --checkpoint and to the class prior (repeatable)",
    )
    parser.add_argument("--note", default=None, help="free text recorded in the JSON (the choice)")
    parser.add_argument("--out", type=Path, default=None, help="write the results as JSON")
    return parser.parse_args(argv)


def selection(split: str, compare: dict[str, Path]) -> dict[str, str]:
    """``selected_on`` / ``selection`` of a run: nothing is chosen without ``--compare``; with
    it, the checkpoints are compared on validation to choose one, and a test run is the final
    row of that choice (read once)."""
    if not compare:
        return {
            "selected_on": "none",
            "selection": "nothing is chosen: the given checkpoint and fixed perception levels",
        }
    if split == "validation":
        what = "the compared checkpoints side by side on validation, to choose one"
    else:
        what = "the final row of a choice made on the validation split (read once)"
    return {"selected_on": "validation", "selection": what}


def compared_paths(items: Sequence[str]) -> dict[str, Path]:
    """``NAME=PATH`` items of ``--compare`` as name -> path (ValueError naming the flag)."""
    out: dict[str, Path] = {}
    for item in items:
        name, sep, path = item.partition("=")
        name = name.strip()
        if not sep or not name or not path.strip():
            raise ValueError(f"argument --compare: expected NAME=PATH, got {item!r}")
        if name in (MODEL, PRIOR, ON_TRUE) or name in out:
            raise ValueError(f"argument --compare: the name {name!r} is taken")
        out[name] = Path(path.strip())
    return out


def main(argv: Sequence[str] | None = None) -> int:
    args = parse(argv)
    try:
        configs = [perception_config(x.strip(), "--levels") for x in args.levels.split(",")]
        seeds = [int(x) for x in args.seeds.split(",")]
        compare = compared_paths(args.compare)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    tax = default_taxonomy()
    root = resolve_data_root(args.data)
    dataset = load_dataset(root, tax)
    truth = load_truth(root)
    if truth is None:
        print(f"{root}: no ground truth (not a synthetic data set?)", file=sys.stderr)
        return 2
    predictor = Predictor.from_checkpoint(args.checkpoint, tax)
    labels = predictor.checkpoint.config.labels
    scenes = dataset.split(args.split)
    context: dict[str, Any] = {
        "taxonomy": tax,
        "predictor": predictor,
        "rates": class_change_rates(dataset, tax.num_classes, labels),
        "pairs": true_pairs(scenes, truth, labels),
        "on_true": {
            s.scene_id: predictor.predict(s.reference, to_reference=np.eye(4)).probabilities
            for s in scenes
        },
        "compared": {k: Predictor.from_checkpoint(p, tax) for k, p in compare.items()},
    }
    expected = ExpectedConfig(draws=200, bootstrap=100, bootstrap_draws=2) if args.quick else (
        ExpectedConfig()
    )  # fmt: skip
    levels: dict[str, dict[str, Any]] = {}
    for seed in seeds:
        for c in configs:
            if c.is_identity and seed != seeds[0]:
                continue  # the identity draws nothing: one row is enough
            key = c.name if len(seeds) == 1 or c.is_identity else f"{c.name} (seed {seed})"
            levels[key] = {"seed": seed, **study_level(c, scenes, context, expected, seed)}
    pairs = sum(len(s.rescans) for s in scenes)
    print(
        f"{len(scenes)} {args.split} scenes, {pairs} reference -> rescan pairs of {root}; "
        f"perception seeds {args.seeds}; realised AUROC against the true labels of the detected "
        f"objects (within: within the true class); {expected.bootstrap} paired scene-bootstrap "
        "replicates, BCa"
    )
    print(table(levels))
    wall = time.perf_counter() - start
    print(f"wall {wall:.1f} s")
    if args.out is not None:
        doc = {
            "command": "python benchmarks/perception_study.py " + " ".join(argv or sys.argv[1:]),
            **selection(args.split, compare),
            "note": args.note,
            "data": str(root),
            "split": args.split,
            "scenes": len(scenes),
            "pairs": pairs,
            "seeds": seeds,
            "checkpoint": str(args.checkpoint),
            "compared": {k: str(p) for k, p in compare.items()},
            "quick": args.quick,
            "class_prior": "vsg_sim.benchmark.priors.class_change_rates (training split), "
            "read at the perceived class",
            "levels": levels,
            "wall_s": wall,
        }
        args.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out, json.dumps(clean_json(doc), indent=1, default=_plain) + "\n")
    return 0


def _plain(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON: {type(obj)}")


if __name__ == "__main__":
    sys.exit(main())
