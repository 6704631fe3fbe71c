"""The written report of a run: Markdown tables, ``episodes.csv``, ``results.json`` and the plot.

:func:`format_benchmark_summary` renders the figures of :func:`~vsg_sim.benchmark.summary.summarise`;
:func:`write_outputs` writes every output atomically; :func:`write_benchmark_recording`
picks the episodes and per-object variability the Rerun recording shows and writes it without
risking a hang: the Rerun file sink waits for ever when the disk is full (also at interpreter
exit), so the write runs in a child process watched by
:func:`vsg_sim.runtime.guarded.write_in_child`, after a check that the file system has room for
it (:func:`estimated_recording_bytes`). Either way a full disk is an
:class:`~vsg_sim.data.fileio.OutputError` naming ``benchmark.rrd``.
"""

from __future__ import annotations

import csv
import io
from collections import defaultdict
from collections.abc import Sequence
from typing import Any

import numpy as np

from vsg_sim.benchmark.config import (
    OWN_PLANNER,
    BenchmarkConfig,
    EpisodeResult,
    PairJob,
    protocol_preset,
)
from vsg_sim.data.fileio import atomic_write_bytes, atomic_write_json, atomic_write_text
from vsg_sim.data.labels import pair_labels
from vsg_sim.data.scene import Dataset
from vsg_sim.runtime.guarded import check_free_space, write_in_child

#: The files a run writes into its folder (with the runtime's journal and manifest).
OUTPUT_FILES = ("results.json", "episodes.csv", "summary.md", "distance_to_n.png", "benchmark.rrd")


def _reads_truth(p: str) -> bool:
    from vsg_sim.planners import planner_class

    return planner_class(p).reads_ground_truth


def _label(p: str) -> str:
    """The planner's registry name, marked ``*`` when it reads ground truth (tables)."""
    return f"{p}*" if _reads_truth(p) else p


def _pct(x: float) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{100 * x:.1f}%"


def _noise_line(noise: dict[str, float] | None) -> list[str]:
    """The run's noise rates in words (nothing for a noise-free run)."""
    if not noise:
        return []
    words = ", ".join(f"{k.replace('_', ' ')} {v:g}" for k, v in noise.items())
    return [f"Noise (issue 24; odometry per metre driven): {words}.", ""]


def format_benchmark_summary(summary: dict[str, Any], config: BenchmarkConfig) -> str:
    """The Markdown tables of the benchmark: distances per n, against Coverage, comparisons."""
    paid = "driven" if config.protocol.metric == "driven" else "charged"
    lines = [
        f"Protocol `{protocol_preset(config.protocol)}`: {config.protocol.describe()}.",
        "",
        *_noise_line(summary.get("noise")),
        f"Trials: {summary['trials']} (pair, n) on {summary['pairs']} pairs{_of_scenes(summary)} "
        f"of the {config.split} split, "
        f"{summary['episodes']} episodes, seed {config.seed}. `*` reads ground truth.",
        "",
        *_intervals_line(summary),
        *_detectability_line(summary.get("detectability")),
        f"Mean +- std distance (m) {paid} until the n-th change was found (successful episodes):",
        "",
        *_distance_table(summary, list(config.planners)),
        *_coverage_table(summary.get("vs_coverage")),
        *_ceiling_table(summary.get("vs_ceiling")),
        *_own_planner_lines(summary),
    ]
    if config.protocol.sensing == "viewpoint":
        lines += [
            "",
            "With viewpoint sensing the oracle (the shortest path over n changed objects) is no "
            "lower bound: a planner sees changes on the way; shares of the possible saving are "
            "left out where the oracle is not the shortest.",
        ]
    lines.append("")
    lines.append(
        f"Wall time {summary.get('wall_s', 0):.0f} s, peak RSS {summary.get('peak_rss_mb', 0):.0f} MB."
    )
    return "\n".join(lines)


def _distance_table(summary: dict[str, Any], planners: list[str]) -> list[str]:
    """Mean +- std distance per planner and n, with the trial counts and success rates."""
    ns = sorted({int(n) for p in summary["distance_to_n"].values() for n in p})
    first = summary["distance_to_n"][planners[0]]
    lines = [
        "| planner | " + " | ".join(f"n={n}" for n in ns) + " | success |",
        "|---|" + "---|" * len(ns) + "---|",
        "| trials | " + " | ".join(str(first[str(n)]["trials"]) for n in ns) + " | |",
    ]
    for p in planners:
        cells = []
        for n in ns:
            e = summary["distance_to_n"][p].get(str(n))
            cells.append(
                "-" if not e or e["mean"] is None else f"{e['mean']:.1f} +- {e['std']:.1f}"
            )
        lines.append(
            f"| {_label(p)} | "
            + " | ".join(cells)
            + f" | {100 * summary['success_rate'][p]:.0f}% |"
        )
    return lines


def _of_scenes(summary: dict[str, Any]) -> str:
    return f" from {summary['scenes']} scenes" if "scenes" in summary else ""


def _intervals_line(summary: dict[str, Any]) -> list[str]:
    """The one line naming the intervals' method, unit and cluster count."""
    iv = summary.get("intervals")
    if not iv:
        return []
    return [
        f"95% intervals: {iv['method']}; unit {iv['unit']}, {iv['clusters']} scenes, "
        f"{iv['trials']} trials, {iv['replicates']} replicates, seed {iv['seed']}; paired: "
        "every figure on the same resampled scenes.",
        "",
    ]


def _detectability_line(d: dict[str, Any] | None) -> list[str]:
    """What no planner could find: the changes that count but no viewpoint shows."""
    if not d or not d["counted"]:
        return []
    missed = d["counted"] - d["detectable"]
    return [
        f"Changes that count: {d['counted']} on the {d['pairs']} pairs; {missed} "
        f"({100 * d['undetectable_share']:.1f}%, in {d['scenes_with_undetectable']} scenes) "
        "cannot be seen from any viewpoint. Every planner and the oracle are credited with the "
        "detectable ones only, and a pair plays n up to its detectable changes.",
        "",
    ]


def _bound(x: float | None, k: float, digits: int) -> str:
    return "?" if x is None or not np.isfinite(x) else f"{k * x:.{digits}f}"


def _estimate(
    e: dict[str, Any], pct: bool = False, digits: int = 1, suffix: str | None = None
) -> str:
    """``value [low, high]`` of a bootstrap estimate (``-`` where undefined; ``?`` for a bound
    no interval gives, with fewer than two scenes); ``pct``: in percent (suffix ``%``)."""
    if e["trials"] == 0 or e["value"] is None or not np.isfinite(e["value"]):
        return "-"
    k = 100.0 if pct else 1.0
    suffix = ("%" if pct else "") if suffix is None else suffix
    low, high = (_bound(x, k, digits) for x in e["ci95"])
    return f"{k * e['value']:.{digits}f}{suffix} [{low}, {high}]"


def _coverage_table(vs: dict[str, Any] | None) -> list[str]:
    """Each planner against Coverage over the trials where both found n."""
    if not vs:
        return []
    lines = [
        "",
        "Against Coverage, over trials where both found n (95% scene-clustered bootstrap CI):",
        "",
        "| planner | shorter than Coverage | ties | D_cov / D_p (mean) | 1 - D_p / D_cov (mean) | 1 - sum D_p / sum D_cov | share of possible saving |",
        "|---|---|---|---|---|---|---|",
    ]
    for p, e in vs.items():
        saving = _estimate(e["saving_fraction"], pct=True) if "saving_fraction" in e else "-"
        lines.append(
            f"| {_label(p)} | {_estimate(e['shorter_than_coverage'], pct=True)} | {_pct(e['ties_with_coverage'])} | {_estimate(e['speedup_ratio_mean'])} | "
            f"{_estimate(e['speedup_percent_mean'], pct=True)} | {_estimate(e['speedup_percent_of_sums'], pct=True)} | {saving} |"
        )
    return lines


def _ceiling_table(vs: dict[str, Any] | None) -> list[str]:
    """Each planner's share of the achievable saving (the Bayes-optimal ceiling's) beside its
    share of the clairvoyant one, on the trials where the ceiling's DP was exact."""
    if not vs:
        return []
    lines = [
        "",
        f"Against the Bayes-optimal ceiling `{vs['ceiling']}`*, over the {vs['exact_trials']} "
        f"trials ({vs['exact_scenes']} scenes) where its DP was exact: share of the achievable "
        "saving, sum(D_cov - D_p) / sum(D_cov - D_ceiling), and of the clairvoyant one (the "
        "oracle's) on the same trials (95% scene-clustered bootstrap CI):",
        "",
    ]
    if vs["exact_trials"] == 0:
        return [*lines, "(no trial small enough for the exact DP)"]
    joint = "mean_expected_optimum" in vs
    head = "| planner | share of achievable saving |"
    head += " share of the joint law's expected saving |" if joint else ""
    lines += [head + " share of clairvoyant saving |", "|---|---|" + "---|" * (1 + joint)]
    for p, e in vs["planners"].items():
        cells = [_estimate(e["achievable_saving_fraction"], pct=True)]
        if joint:
            cells.append(_estimate(e["joint_achievable_saving_fraction"], pct=True))
        clair = e.get("clairvoyant_saving_fraction")
        cells.append(_estimate(clair, pct=True) if clair else "-")
        lines.append(f"| {_label(p)} | " + " | ".join(cells) + " |")
    if joint:
        m = vs["mean_expected_optimum"]
        lines += [
            "",
            f"Expected optimum per trial, mean over {m['trials']} trials (the DPs' values): "
            f"independent marginals {m['independent']:.3f} m, the generator's joint law "
            f"(sampled futures) {m['joint']:.3f} m; Coverage drove {m['coverage_driven']:.3f} m.",
        ]
    return lines


def _own_planner_lines(summary: dict[str, Any]) -> list[str]:
    """The project's planner against VSG-Planner and against expected_distance, and every other
    planner of the run that reads no ground truth against it, each figure with its interval."""
    lines: list[str] = []
    own = summary.get("own_vs_vsg")
    if own:
        lines += [
            "",
            f"{OWN_PLANNER} vs vsg: saves "
            f"{_estimate(own['metres_saved_per_trial'], digits=2)} m per trial",
        ]
        if "shorter_than_vsg" in own:
            lines.append(
                f"{OWN_PLANNER} shorter than vsg in "
                f"{_estimate(own['shorter_than_vsg'], pct=True)} of trials"
            )
        d = own.get("saving_fraction_difference")
        if d is not None and d["value"] is not None and np.isfinite(d["value"]):
            lines.append(
                f"difference in share of possible saving: {_estimate(d, pct=True, suffix='')} pp"
            )
    vs_ed = summary.get("own_vs_expected_distance")
    if vs_ed:
        lines.append(
            f"{OWN_PLANNER} vs expected_distance: saves "
            f"{_estimate(vs_ed['metres_saved_per_trial'], digits=3)} m per trial"
        )
    for planner, e in summary.get("vs_own", {}).items():
        lines.append(
            f"{planner} vs {OWN_PLANNER}: saves "
            f"{_estimate(e['metres_saved_per_trial'], digits=3)} m per trial, shorter in "
            f"{_estimate(e['shorter'], pct=True)} of trials ({100 * e['ties']:.1f}% ties)"
        )
    return lines


def write_outputs(
    doc: dict[str, Any],
    results: Sequence[EpisodeResult],
    dataset: Dataset,
    config: BenchmarkConfig,
    jobs: Sequence[PairJob],
    class_rates: np.ndarray,
    predictor: Any = None,
) -> None:
    out = config.out
    summary_md = format_benchmark_summary(doc["summary"], config)
    atomic_write_json(out / "results.json", doc)
    buf = io.StringIO()
    w = csv.writer(buf)
    cols = [
        "pair",
        "scene_id",
        "prior_id",
        "realised_id",
        "n",
        "planner",
        "success",
        "distance",
        "steps",
        "false_detections",
        "sim_steps",
        "wall_s",
    ]
    w.writerow(cols)
    for r in results:
        w.writerow(
            [
                getattr(r, c) if c not in ("distance", "wall_s") else f"{getattr(r, c):.4f}"
                for c in cols
            ]
        )
    atomic_write_text(out / "episodes.csv", buf.getvalue())
    atomic_write_text(out / "summary.md", summary_md + "\n")
    atomic_write_bytes(out / "distance_to_n.png", plot_distance_to_n(doc["summary"], config))
    write_benchmark_recording(results, dataset, config, jobs, class_rates, predictor, summary_md)


def plot_distance_to_n(summary: dict[str, Any], config: BenchmarkConfig) -> bytes:
    """PNG bytes: the median distance to the n-th change per planner with its interquartile
    band (never below zero, unlike mean +- std), one colour per planner
    (:mod:`vsg_sim.planners.palette`), ground-truth rows dashed, trials per n on the axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vsg_sim.planners import planner_class, planner_colour

    fig, ax = plt.subplots(figsize=(10.5, 4.8), dpi=120)
    trials: dict[int, int] = {}
    for p in config.planners:
        rows = sorted(
            (int(n), e) for n, e in summary["distance_to_n"][p].items() if e["median"] is not None
        )
        if not rows:
            continue
        for n_, e in rows:
            trials[n_] = int(e["trials"])
        n = np.array([r[0] for r in rows])
        med = np.array([r[1]["median"] for r in rows])
        lo = np.array([r[1]["q25"] for r in rows])
        hi = np.array([r[1]["q75"] for r in rows])
        colour = planner_colour(p)
        style = "--" if _reads_truth(p) else "-"
        label = f"{p}: {planner_class(p).display_name()}"
        ax.plot(n, med, style, marker="o", linewidth=2, color=colour, label=label)
        ax.fill_between(n, lo, hi, color=colour, alpha=0.12, linewidth=0)
    ticks = sorted(trials)
    ax.set_xticks(ticks, [f"{n}\n({trials[n]})" for n in ticks])
    ax.set_xlabel("number of changes to find, n  (trials)")
    paid = "driven" if config.protocol.metric == "driven" else "charged"
    ax.set_ylabel(f"distance {paid} until n found (m)")
    ax.set_ylim(bottom=0)
    ax.set_title(
        f"median and interquartile range, {summary['trials']} trials, {config.split} split, "
        f"seed {config.seed}\nprotocol {protocol_preset(config.protocol)}  (* reads ground truth)",
        fontsize=10,
    )
    ax.grid(alpha=0.3)
    # beside the axes: the planners' labels are long, the curves must stay visible
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def write_benchmark_recording(
    results: Sequence[EpisodeResult],
    dataset: Dataset,
    config: BenchmarkConfig,
    jobs: Sequence[PairJob],
    class_rates: np.ndarray,
    predictor: Any,
    summary_markdown: str,
) -> None:
    """Boxes coloured by DeltaVSG's combined change probability (by the class prior when the
    run uses no model), true changes, trajectories and curves of the first pairs."""
    from vsg_sim.data.taxonomy import default_taxonomy
    from vsg_sim.planners import combine_change_probabilities
    from vsg_sim.recording.writer import EpisodeRecord, write_recording

    structural_class = np.array([c.structural for c in default_taxonomy().classes], dtype=bool)

    by_key: dict[tuple[int, int], dict[str, EpisodeResult]] = defaultdict(dict)
    for r in results:
        by_key[(r.pair, r.n)][r.planner] = r
    records = []
    for job in list(jobs)[: config.record_pairs]:
        n = max(job.n_values)
        eps = by_key.get((job.index, n), {})
        if not eps:
            continue
        scene = dataset.scene(job.scene_id)
        prior = scene.scan(job.prior_id).objects
        probs = (
            predictor.predict(scene.scan(job.prior_id)).probabilities
            if predictor is not None
            else class_rates[prior.class_ids]
        )
        p = combine_change_probabilities(probs, prior.has_state())
        lab = pair_labels(scene, job.prior_id, job.realised_id)
        records.append(
            EpisodeRecord(
                episode=job.index,
                scene_id=job.scene_id,
                prior_id=job.prior_id,
                realised_id=job.realised_id,
                centroids=prior.centroids,
                extents=prior.extents,
                rotations=prior.rotations,
                labels=prior.labels,
                structural=structural_class[prior.class_ids],
                variability=p,
                changed=lab.y & lab.mask,
                trajectories={
                    k: np.asarray(e.trajectory, dtype=np.float64).reshape(-1, 3)
                    for k, e in eps.items()
                },
                distances={k: np.asarray(e.distance_to_change) for k, e in eps.items()},
                believed={
                    k: np.asarray(e.believed_trajectory, dtype=np.float64).reshape(-1, 3)
                    for k, e in eps.items()
                    if e.believed_trajectory
                },
            )
        )
    path = config.out / "benchmark.rrd"
    # no timings in the recording: the same seed gives the same file
    text = "\n".join(
        line for line in summary_markdown.splitlines() if not line.startswith("Wall time")
    ).rstrip()
    check_free_space(path, estimated_recording_bytes(records, text))
    write_in_child(
        write_recording,
        (path, records, list(config.planners), text, f"vsg_sim-benchmark-seed{config.seed}"),
        path,
        timeout_s=RECORDING_TIMEOUT_S,
    )


#: Seconds the recording may take to write (the default run's takes a few).
RECORDING_TIMEOUT_S = 600.0


def estimated_recording_bytes(records: Sequence[Any], summary_markdown: str) -> int:
    """A generous size estimate of the recording: twice the arrays and labels, plus 64 kB
    (the default run's recording is about the size of its arrays)."""
    total = len(summary_markdown.encode()) + (1 << 15)
    for r in records:
        total += sum(
            np.asarray(a).nbytes for a in (r.centroids, r.extents, r.rotations, r.variability)
        )
        total += sum(len(label) + 16 for label in r.labels)
        total += sum(np.asarray(t).nbytes for t in r.trajectories.values())
        total += sum(np.asarray(d).nbytes for d in r.distances.values())
    return 2 * total
