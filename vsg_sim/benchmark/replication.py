"""The benchmark replicated over synthetic data sets (``benchmark --data-seeds 0,1,2``).

Each data seed is the default synthetic set generated with that seed
(:func:`vsg_sim.synth.default_dataset_root`). The planners that read DeltaVSG need a model
trained on THAT data set, one per (data seed, training seed), found by name in one folder::

    CHECKPOINTS_DIR/deltavsg-data{S}-seed{T}.pt

trained by ``python -m vsg_sim.train --data-seed S --seed T --out CHECKPOINTS_DIR/...``
(:func:`checkpoint_path`, :func:`train_command`; with the shipped model's setting). A missing
checkpoint, or one whose recorded data set is another, stops the run before anything runs,
naming the command that makes it.

Every (data seed, training seed) is one ordinary benchmark run in ``out/data{S}-seed{T}/``
(:func:`~vsg_sim.benchmark.runner.run_benchmark`: its own journal; ``resume`` continues each
run that has one and starts the others), with the same ``--seed`` (start poses, bootstrap)
and options. Then ``out/replication.json`` and ``out/replication.md``: per headline figure
(each planner against Coverage: shorter than Coverage, share of the possible saving,
1 - sum D_p / sum D_cov; our planner against VSG-Planner and expected distance) the mean over
data sets, the std BETWEEN data sets, the mean training-seed std and the mean width of the
runs' 95% intervals, kept apart, with ``sign_holds``: the sign of the figure against its
reference (0, or 0.5 for a share of trials) is the same on every data set
(:func:`vsg_sim.learning.experiments.replication.spread`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from vsg_sim.benchmark.config import OWN_PLANNER, BenchmarkConfig, BenchmarkError
from vsg_sim.benchmark.runner import run_benchmark
from vsg_sim.data.fileio import atomic_write_json, atomic_write_text, check_writable_dir
from vsg_sim.planners import Need
from vsg_sim.runtime import Executor, ExecutorConfig

#: The setting of the shipped model, which the per-data-set checkpoints are trained with.
TRAIN_FLAGS = "--futures 64 --pairs reference --edge-relations both"
#: (summary section, figure, reference of its sign) per planner against Coverage.
VS_COVERAGE: tuple[tuple[str, float], ...] = (
    ("shorter_than_coverage", 0.5),
    ("saving_fraction", 0.0),
    ("speedup_percent_of_sums", 0.0),
)
#: (summary section, figure, reference) of our planner against the others.
OWN: tuple[tuple[str, str, float], ...] = (
    ("own_vs_vsg", "metres_saved_per_trial", 0.0),
    ("own_vs_vsg", "saving_fraction_difference", 0.0),
    ("own_vs_expected_distance", "metres_saved_per_trial", 0.0),
)
OUTPUTS = ("replication.json", "replication.md")


def checkpoint_path(folder: Path, data_seed: int, training_seed: int) -> Path:
    """Where the DeltaVSG of ``data_seed``'s set, trained with ``training_seed``, is looked for."""
    return Path(folder) / f"deltavsg-data{data_seed}-seed{training_seed}.pt"


def train_command(folder: Path, data_seed: int, training_seed: int) -> str:
    """The command that trains :func:`checkpoint_path`'s checkpoint."""
    return (
        f"python -m vsg_sim.train --data-seed {data_seed} --seed {training_seed} {TRAIN_FLAGS} "
        f"--out {checkpoint_path(folder, data_seed, training_seed)}"
    )


def run_name(data_seed: int, training_seed: int) -> str:
    """The sub-folder of one run."""
    return f"data{data_seed}-seed{training_seed}"


def no_folder_error(data_seeds: Sequence[int], training_seeds: Sequence[int]) -> BenchmarkError:
    """The error of a replicated run with a model-reading planner but no checkpoint folder."""
    return BenchmarkError(
        "--data-seeds with planners that read DeltaVSG needs --checkpoints-dir DIR with one "
        "checkpoint per data seed and training seed: "
        + "; ".join(train_command(Path("DIR"), s, t) for s in data_seeds for t in training_seeds)
    )


def check_checkpoints(
    folder: Path | None,
    roots: Mapping[int, Path],
    training_seeds: Sequence[int],
) -> dict[tuple[int, int], Path]:
    """The checkpoint of every (data seed, training seed), checked: it exists and, where it
    records the digest of its data set's ``3RScan.json``, that digest is its data set's.

    Raises:
        BenchmarkError: no folder, or checkpoints missing or trained on another data set;
            the message lists each with the command that trains it.
    """
    from vsg_sim.learning.checkpoint import load_checkpoint
    from vsg_sim.runtime.journal import file_digest

    if folder is None:
        raise no_folder_error(list(roots), training_seeds)
    out: dict[tuple[int, int], Path] = {}
    problems: list[str] = []
    for seed, root in roots.items():
        digest = file_digest(Path(root) / "3RScan.json")
        for t in training_seeds:
            path = checkpoint_path(folder, seed, t)
            if not path.is_file():
                problems.append(f"{path} is missing: {train_command(folder, seed, t)}")
                continue
            recorded = load_checkpoint(path).metadata.get("data_index_sha256")
            if recorded is None:
                problems.append(
                    f"{path} does not record its data set; retrain it: "
                    f"{train_command(folder, seed, t)}"
                )
            elif recorded != digest:
                problems.append(
                    f"{path} was trained on another data set than data seed {seed}'s ({root}); "
                    f"retrain it: {train_command(folder, seed, t)}"
                )
            out[(seed, t)] = path
    if problems:
        raise BenchmarkError("checkpoints for --data-seeds: " + " | ".join(problems))
    return out


def _has_journal(out: Path) -> bool:
    """A run folder with a journal to resume (an interrupted or a finished run)."""
    from vsg_sim.runtime.run_folder import journal_name, read_manifest, run_dir_name

    live = out / run_dir_name("benchmark") / journal_name("benchmark")
    return live.exists() or (read_manifest(out) is not None and (out / journal_name()).exists())


def run_replicated_benchmark(
    config: BenchmarkConfig,
    roots: Mapping[int, Path],
    training_seeds: Sequence[int] = (0,),
    checkpoints_dir: Path | None = None,
    progress: bool = True,
    executor: Executor | ExecutorConfig | None = None,
    resume: bool = False,
    restart: bool = False,
    log: Callable[[str], None] | None = None,
    reuse: bool = True,
) -> dict[str, Any]:
    """One benchmark run per (data seed, training seed) in ``config.out``, then the summary.

    Args:
        config: the options of every run (``data``, ``checkpoint`` and ``out`` are set per
            run; ``config.out`` is the replication's folder).
        roots: data seed -> the root of its synthetic set.
        training_seeds: the training seeds of the checkpoints (runs without a model-reading
            planner use the first only: the others would repeat it exactly).
        checkpoints_dir: the folder of :func:`checkpoint_path`'s checkpoints.
        reuse: the runs after a data set's first take the episodes of the planners that
            read no model from it (``BenchmarkConfig.reuse_episodes``: the same episodes, not
            played again); off: every run plays every planner.

    Returns:
        the ``replication.json`` content.
    """
    from vsg_sim.learning.experiments.tables import strict_json

    say = log or (lambda _msg: None)
    if config.data is not None or config.checkpoint is not None:
        raise BenchmarkError("--data-seeds sets the data and the checkpoint of every run itself")
    if not roots:
        raise BenchmarkError("give at least one data seed")
    out = check_writable_dir(config.out)
    seeds = tuple(training_seeds) if config.needs(Need.MODEL_PROBABILITIES) else (0,)
    checkpoints = (
        check_checkpoints(checkpoints_dir, roots, seeds)
        if config.needs(Need.MODEL_PROBABILITIES)
        else {}
    )
    docs: dict[int, dict[int, dict[str, Any]]] = {}
    for seed, root in roots.items():
        for t in seeds:
            sub = out / run_name(seed, t)
            sub.mkdir(exist_ok=True)
            first = out / run_name(seed, seeds[0])
            run_config = replace(
                config,
                data=Path(root),
                checkpoint=checkpoints.get((seed, t)),
                out=sub,
                # the model-free planners' episodes of this data set: played in its first run
                reuse_episodes=first if t != seeds[0] and reuse else None,
            )
            again = resume and _has_journal(sub)
            say(
                f"data seed {seed}, training seed {t}: {'resuming' if again else 'running'} in {sub}"
            )
            docs.setdefault(seed, {})[t] = run_benchmark(
                run_config, progress=progress, executor=executor, resume=again, restart=restart
            )
    doc = _replication_doc(config, roots, seeds, checkpoints, docs)
    markdown = replication_markdown(doc)
    doc["markdown"] = markdown
    atomic_write_json(out / "replication.json", strict_json(doc))
    atomic_write_text(out / "replication.md", markdown)
    return doc


def _replication_doc(
    config: BenchmarkConfig,
    roots: Mapping[int, Path],
    seeds: Sequence[int],
    checkpoints: Mapping[tuple[int, int], Path],
    docs: Mapping[int, Mapping[int, Mapping[str, Any]]],
) -> dict[str, Any]:
    """The ``replication.json`` content (without its markdown) of the runs' documents."""
    return {
        "data_seeds": [int(s) for s in roots],
        "training_seeds": list(seeds),
        "data": {str(s): str(r) for s, r in roots.items()},
        "checkpoints": {f"{s}-{t}": str(p) for (s, t), p in checkpoints.items()},
        "runs": {f"{s}-{t}": run_name(s, t) for s in docs for t in docs[s]},
        "split": config.split,
        "selected_on": "none",
        "selection": "nothing is chosen by the runs; each checkpoint's choices are in its "
        "run's results.json (model_selection)",
        "seed": config.seed,
        "planners": list(config.planners),
        "headline": headline_figures(docs),
    }


def _estimate(summary: Mapping[str, Any], *path: str) -> tuple[float | None, Any]:
    node: Any = summary
    for key in path:
        if not isinstance(node, Mapping) or key not in node:
            return None, None
        node = node[key]
    if not isinstance(node, Mapping) or "value" not in node:
        return None, None
    return node["value"], node.get("ci95")


def headline_figures(docs: Mapping[int, Mapping[int, Mapping[str, Any]]]) -> dict[str, Any]:
    """Every headline figure's :func:`~vsg_sim.learning.experiments.replication.spread` over
    the runs (data seed -> training seed -> results document)."""
    from vsg_sim.learning.experiments.replication import spread

    first = next(iter(next(iter(docs.values())).values()))["summary"]
    paths: list[tuple[str, tuple[str, ...], float]] = []
    for planner in first.get("vs_coverage", {}):
        for figure, ref in VS_COVERAGE:
            paths.append((f"{planner}: {figure}", ("vs_coverage", planner, figure), ref))
    for section, figure, ref in OWN:
        if section in first:
            paths.append(
                (f"{OWN_PLANNER} {section.removeprefix('own_')}: {figure}", (section, figure), ref)
            )
    out: dict[str, Any] = {}
    for label, path, ref in paths:
        values: dict[int, list[float | None]] = {}
        intervals: dict[int, list[Any]] = {}
        for seed, runs in docs.items():
            for doc in runs.values():
                value, ci = _estimate(doc["summary"], *path)
                values.setdefault(seed, []).append(value)
                intervals.setdefault(seed, []).append(ci)
        out[label] = spread(values, intervals, reference=ref)
    return out


def replication_markdown(doc: Mapping[str, Any]) -> str:
    """The headline figures over data sets as a Markdown table."""
    from vsg_sim.learning.experiments.replication import format_spread

    seeds = doc["data_seeds"]
    head = ["figure", "reference", "over data sets", *(f"data {s}" for s in seeds)]
    lines = [
        "# The benchmark over data sets",
        "",
        f"Data seeds {seeds} (the default synthetic set of each), training seeds "
        f"{doc['training_seeds']} of DeltaVSG per data set, the {doc['split']} split, seed "
        f"{doc['seed']}. Over data sets: mean ± std between data sets (of the per-data-set "
        "means over training seeds; ddof=1), then the mean training-seed std and the mean "
        "width of the runs' 95% intervals, kept apart; ✓: the figure is on the same side of "
        "its reference on every data set, ✗: it is not. Per data set: the mean over training "
        "seeds.",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for label, cell in doc["headline"].items():
        per = [cell["per_data_seed"].get(str(s), {}).get("mean") for s in seeds]
        cells = [
            label,
            f"{cell.get('reference', 0):g}",
            format_spread(cell),
            *("-" if m is None else f"{m:.3f}" for m in per),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
