"""``python -m vsg_sim.data``: generate, validate, summarise and label 3RScan-format data sets.

Sub-commands::

    generate --out DIR [--scenes N] [--seed S] [--context-strength S] [--class-rate-scale X]
             [--activity-spread SIGMA]
             [--visits [T]] [--habit-spread H] [--tidy-factor F] [--visit-interval DAYS]
             [--overwrite]                                     write a synthetic 3RScan folder
    validate [DIR]                                             read everything, check it
    stats [DIR] [--json] [--epsilon E] [--position-rule R]     counts and change rates
    labels [DIR] --from SCAN --to SCAN [--json]                per-object labels and masks

``DIR`` defaults to the embedded synthetic data set (generated into the cache on first use).
Expected errors (bad files, unknown scans, unwritable folders) print one line naming the file,
scan or object and exit with status 2, without a traceback (set ``VSG_SIM_DEBUG=1`` to see one).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from vsg_sim.cli.common import run_command
from vsg_sim.data.labels import POSITION_RULES, VARIABILITIES, LabelConfig, pair_labels
from vsg_sim.data.reader import load_dataset
from vsg_sim.data.statistics import dataset_statistics, format_statistics
from vsg_sim.synth import SynthConfig, resolve_data_root
from vsg_sim.synth.config import DEFAULT_VISITS, MAX_VISITS

_SYNTH = SynthConfig()
_LABELS = LabelConfig()
_CALIBRATED = "calibrated to 3RScan (vsg_sim.synth.config); set it through SynthConfig in Python"
#: Fields of :class:`SynthConfig` that ``generate`` has no flag for, and why
#: (``tests/cli/test_flags_match_configs.py`` checks that every other field has one; every
#: :class:`LabelConfig` field has a flag in ``stats`` and ``labels``).
FIELDS_WITHOUT_FLAGS: dict[str, str] = {
    "splits": "scaled from 3RScan's (385, 47, 46) to --scenes; set it through SynthConfig",
    "rescan_histogram": _CALIBRATED,
    "min_objects": _CALIBRATED,
    "added_per_rescan": _CALIBRATED,
    "min_move": _CALIBRATED,
    "scan_noise": _CALIBRATED,
    "state_change_rate": _CALIBRATED,
}


def label_config_from_args(args: argparse.Namespace) -> LabelConfig:
    """The :class:`LabelConfig` of ``--epsilon`` / ``--position-rule`` (``stats``, ``labels``)."""
    return LabelConfig(epsilon=args.epsilon, position_rule=args.position_rule)


def synth_config_from_args(args: argparse.Namespace) -> SynthConfig:
    """The :class:`SynthConfig` of ``generate``'s flags (the other fields at their defaults)."""
    return SynthConfig(
        num_scenes=args.scenes,
        seed=args.seed,
        context_strength=args.context_strength,
        class_rate_scale=args.class_rate_scale,
        activity_sigma=args.activity_spread,
        objects_per_scan=args.objects_per_scan,
        max_objects=args.max_objects,
        visits=args.visits,
        habit_spread=args.habit_spread,
        tidy_factor=args.tidy_factor,
        visit_interval_days=args.visit_interval,
    )


#: SynthConfig field -> its flag, so that a refused value names what the user typed.
_FLAG_OF_FIELD = {
    "num_scenes": "--scenes",
    "context_strength": "--context-strength",
    "class_rate_scale": "--class-rate-scale",
    "activity_sigma": "--activity-spread",
    "visits": "--visits",
    "habit_spread": "--habit-spread",
    "tidy_factor": "--tidy-factor",
    "visit_interval_days": "--visit-interval",
}


def cmd_generate(args: argparse.Namespace) -> int:
    from vsg_sim.synth import write_synthetic

    try:
        config = synth_config_from_args(args)
    except ValueError as exc:  # name the flags, not the dataclass fields
        text = str(exc)
        for name, flag in _FLAG_OF_FIELD.items():
            if f"SynthConfig.{name} " in text:
                raise ValueError(f"{text} (flag {flag})") from None
        raise ValueError(
            f"{text} (flags --objects-per-scan {args.objects_per_scan:g}, --max-objects "
            f"{args.max_objects}; a scan holds at least 8 objects)"
        ) from None
    out = write_synthetic(args.out, config, overwrite=args.overwrite)
    visits = f", {config.visits} visits each" if config.visits else ""
    print(f"wrote {config.num_scenes} scenes{visits} to {out}")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    root = resolve_data_root(args.root)
    dataset = load_dataset(root, progress=True)
    print(f"OK {root}: {len(dataset)} scenes, {dataset.num_scans} scans, all valid")
    return 0


def cmd_stats(args: argparse.Namespace) -> int:
    config = label_config_from_args(args)  # bad flags fail before the data set is read
    dataset = load_dataset(resolve_data_root(args.root), progress=not args.json)
    stats = dataset_statistics(dataset, config)
    print(json.dumps(stats, indent=1) if args.json else format_statistics(stats))
    return 0


def cmd_labels(args: argparse.Namespace) -> int:
    config = label_config_from_args(args)
    dataset = load_dataset(resolve_data_root(args.root))
    scene = dataset.scene_of_scan(args.source)
    lab = pair_labels(scene, args.source, args.target, config)
    labels = scene.scan(args.source).objects.labels
    if args.json:
        doc = {
            "scene": scene.scene_id,
            "from": args.source,
            "to": args.target,
            "variabilities": list(VARIABILITIES),
            "objects": [
                {
                    "id": int(i),
                    "label": labels[k],
                    "labels": {v: bool(lab.y[k, j]) for j, v in enumerate(VARIABILITIES)},
                    "mask": {v: bool(lab.mask[k, j]) for j, v in enumerate(VARIABILITIES)},
                }
                for k, i in enumerate(lab.instance_ids)
            ],
            "added": [int(i) for i in lab.added_ids],
        }
        print(json.dumps(doc, indent=1))
        return 0
    print(
        f"scene {scene.scene_id}: {args.source} -> {args.target}  (1 changed, 0 unchanged, - undefined)"
    )
    print(f"{'id':>5}  {'label':<22}" + "".join(f"{v:>10}" for v in VARIABILITIES))
    for k, i in enumerate(lab.instance_ids):
        cells = "".join(
            f"{('1' if lab.y[k, j] else '0') if lab.mask[k, j] else '-':>10}" for j in range(3)
        )
        print(f"{int(i):>5}  {labels[k]:<22}{cells}")
    print(f"added in {args.target}: {lab.added_ids.tolist()}")
    return 0


def _add_generate(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """The ``generate`` subcommand: SynthConfig's flags."""
    g = sub.add_parser("generate", help="write a synthetic 3RScan-format data set")
    g.add_argument("--out", type=Path, required=True, help="output folder (must not exist)")
    g.add_argument(
        "--scenes",
        type=int,
        default=_SYNTH.num_scenes,
        help=f"number of reference scenes ({_SYNTH.num_scenes})",
    )
    g.add_argument("--seed", type=int, default=_SYNTH.seed, help=f"random seed ({_SYNTH.seed})")
    g.add_argument(
        "--context-strength",
        type=float,
        default=_SYNTH.context_strength,
        help="power of every context factor: 0 class rates only, 1 the calibrated default, "
        f">1 stronger; class marginals stay matched ({_SYNTH.context_strength:g})",
    )
    g.add_argument(
        "--class-rate-scale",
        type=float,
        default=_SYNTH.class_rate_scale,
        help=f"every class's change rates times this, capped at 0.9 ({_SYNTH.class_rate_scale:g})",
    )
    g.add_argument(
        "--activity-spread",
        type=float,
        default=_SYNTH.activity_sigma,
        help=f"log-normal sigma of the per-scene activity ({_SYNTH.activity_sigma:g})",
    )
    g.add_argument(
        "--objects-per-scan",
        type=float,
        default=_SYNTH.objects_per_scan,
        help="mean objects of a reference scan, the room shell included "
        f"({_SYNTH.objects_per_scan:g}, real 3RScan's); small scenes, e.g. 14 with "
        "--max-objects 20, are where the Bayes-optimal DP is exact",
    )
    g.add_argument(
        "--max-objects",
        type=int,
        default=_SYNTH.max_objects,
        help=f"most objects of a scan ({_SYNTH.max_objects}, real 3RScan's)",
    )
    g.add_argument(
        "--visits",
        type=int,
        nargs="?",
        const=DEFAULT_VISITS,
        default=_SYNTH.visits,
        metavar="T",
        help="write visit sequences: every reference gets T chained rescans, in order, with "
        f"their times in visits.json (flag alone: {DEFAULT_VISITS}; at most {MAX_VISITS}; "
        "default: the single-visit form, rescans drawn independently from the reference)",
    )
    g.add_argument(
        "--habit-spread",
        type=float,
        default=_SYNTH.habit_spread,
        metavar="H",
        help="log-normal sigma of the per-object habit of a visit sequence, invisible in the "
        f"scene graph (0: none; {_SYNTH.habit_spread:g}, matched to real 3RScan's persistence)",
    )
    g.add_argument(
        "--tidy-factor",
        type=float,
        default=_SYNTH.tidy_factor,
        metavar="F",
        help="a sequence's displaced object is F times as likely to move (and is often put "
        f"back home) ({_SYNTH.tidy_factor:g}; 1: no tidying)",
    )
    g.add_argument(
        "--visit-interval",
        type=float,
        default=_SYNTH.visit_interval_days,
        metavar="DAYS",
        help=f"mean days between visits ({_SYNTH.visit_interval_days:g})",
    )
    g.add_argument("--overwrite", action="store_true", help="replace an existing output folder")
    g.set_defaults(func=cmd_generate)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m vsg_sim.data", description=__doc__.split("\n")[0]
    )
    sub = parser.add_subparsers(dest="command", required=True)

    _add_generate(sub)

    def add_root(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "root",
            nargs="?",
            type=Path,
            default=None,
            metavar="DIR",
            help="data set root (default: the embedded synthetic data set)",
        )

    def add_label_flags(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--epsilon",
            type=float,
            default=_LABELS.epsilon,
            help=f"position change threshold in metres ({_LABELS.epsilon:g})",
        )
        p.add_argument(
            "--position-rule",
            choices=POSITION_RULES,
            default=_LABELS.position_rule,
            help=f"how a move is decided ({_LABELS.position_rule})",
        )

    v = sub.add_parser("validate", help="read a data set and check every file")
    add_root(v)
    v.set_defaults(func=cmd_validate)

    s = sub.add_parser("stats", help="counts and change rates, overall, per class and per split")
    add_root(s)
    s.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_label_flags(s)
    s.set_defaults(func=cmd_stats)

    lab = sub.add_parser("labels", help="per-object labels and masks of one ordered scan pair")
    add_root(lab)
    lab.add_argument("--from", dest="source", required=True, metavar="SCAN", help="source scan id")
    lab.add_argument("--to", dest="target", required=True, metavar="SCAN", help="target scan id")
    lab.add_argument("--json", action="store_true", help="print JSON instead of a table")
    add_label_flags(lab)
    lab.set_defaults(func=cmd_labels)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    # generate writes a data set folder whole at the end: held beside it (.NAME.lock)
    return run_command(args.func, args, out="out" if hasattr(args, "out") else None, kind="tree")


if __name__ == "__main__":
    sys.exit(main())
