"""Figures, tables, plot and recording of a long-term run (:mod:`vsg_sim.benchmark.long_term`).

Distances: per visit and agent the mean distance to ``n`` over the places where the visit had
a detectable change, and paired differences, with percentile intervals of a bootstrap over
places (:class:`vsg_sim.stats.ClusterBootstrap`; one sequence per place). Predictions: per
visit and belief the expected pooled and within-class AUROC (:func:`vsg_sim.learning.expected.
expected_report`, against the generator's true probabilities, each belief as the robot of its
VSG-Planner agent held it before the visit), and the paired differences online - static and
online - history with BCa intervals over scenes (:func:`vsg_sim.stats.difference_interval`).
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from vsg_sim.learning.expected import (
    ExpectedConfig,
    TruthRows,
    bootstrap_replicates,
    expected_report,
    interval_record,
    jackknife_values,
)
from vsg_sim.stats import ClusterBootstrap, difference_interval, mean_difference, mean_of

#: The agents of a long-term run, in table order (:mod:`vsg_sim.benchmark.long_term`), and
#: those that plan on a belief (each named after its belief).
AGENTS = ("coverage", "static", "online", "history", "oracle")
BELIEF_AGENTS = ("static", "online", "history")
#: One colour per agent, the same in both panels of the plot (a belief is its agent's colour).
COLOURS = {"coverage": "#7f7f7f", "static": "#1f77b4", "online": "#2ca02c",
           "history": "#d62728", "oracle": "#9467bd"}  # fmt: skip
#: Distance differences reported per visit (a - b).
DISTANCE_DIFFERENCES = (
    ("online", "static"),
    ("online", "history"),
    ("online", "coverage"),
    ("static", "coverage"),
)
#: Prediction differences reported per visit (a - b).
BELIEF_DIFFERENCES = (("online", "static"), ("online", "history"))
#: Variabilities whose predictions are scored (instance: a removed object leaves the map, so
#: its history never informs a later visit; its figures stay in the JSON).
SCORED = ("position", "state")


def _interval(iv: Any) -> dict[str, float]:
    return {"mean": iv.value, "low": iv.low, "high": iv.high, "places": iv.clusters}


def distance_tables(
    results: Sequence[dict[str, Any]], scene_ids: Sequence[str], seed: int, replicates: int
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Per visit: agent -> mean distance with interval, and the differences."""
    boot = ClusterBootstrap(
        list(scene_ids), np.random.default_rng(seed), replicates, unit="scene",
        observation="place",
    )  # fmt: skip
    visits = sorted({int(e["visit"]) for r in results for e in r["episodes"]})
    per_visit: dict[str, Any] = {}
    for t in visits:
        values = {}
        for agent in AGENTS:
            d = np.full(len(results), np.nan)
            for k, r in enumerate(results):
                for e in r["episodes"]:
                    if e["visit"] == t and e["agent"] == agent and e["distance"] is not None:
                        d[k] = e["distance"] if e["success"] else np.nan
            values[agent] = d
        row: dict[str, Any] = {a: _interval(mean_of(values[a], boot)) for a in AGENTS}
        row["differences"] = {
            f"{a} - {b}": _interval(mean_difference(values[a], values[b], boot))
            for a, b in DISTANCE_DIFFERENCES
        }
        per_visit[str(t)] = row
    return per_visit, boot.describe()


def _rows(results: Sequence[dict[str, Any]], t: int) -> tuple[TruthRows, dict[str, np.ndarray]]:
    """Truth rows of visit ``t`` over the places and each belief's (M, 3) scores."""
    visits = [next(v for v in r["visits"] if v["visit"] == t) for r in results]
    scenes = np.concatenate([np.full(len(v["ids"]), k) for k, v in enumerate(visits)])
    rows = TruthRows(
        p_true=np.concatenate([np.asarray(v["p_true"], dtype=np.float64) for v in visits]),
        y=np.concatenate([np.asarray(v["y"], dtype=bool) for v in visits]),
        mask=np.concatenate([np.asarray(v["mask"], dtype=bool) for v in visits]),
        classes=np.concatenate([np.asarray(v["classes"], dtype=np.int64) for v in visits]),
        scenes=scenes.astype(np.int64),
        scene_ids=tuple(str(k) for k in range(len(visits))),
    )
    names = visits[0]["beliefs"].keys()
    scores = {b: np.concatenate([np.asarray(v["beliefs"][b]) for v in visits]) for b in names}
    return rows, scores


def prediction_tables(results: Sequence[dict[str, Any]], config: ExpectedConfig) -> dict[str, Any]:
    """Per visit: belief -> expected AUROCs, and the BCa intervals of the differences."""
    visits = sorted({int(v["visit"]) for r in results for v in r["visits"]})
    out: dict[str, Any] = {}
    for t in visits:
        rows, scores = _rows(results, t)
        report = {b: expected_report(s, rows, config) for b, s in scores.items()}
        boot = {b: bootstrap_replicates(s, rows, config) for b, s in scores.items()}
        jack = {b: jackknife_values(s, rows, config) for b, s in scores.items()}
        row: dict[str, Any] = {
            b: {
                var: {k: report[b][var][k] for k in ("auroc", "auroc_within_class", "count")}
                for var in report[b]
            }
            for b in scores
        }
        diffs: dict[str, Any] = {}
        for a, b in BELIEF_DIFFERENCES:
            for var in SCORED:
                for metric, key in (("auroc", "expected_auroc"),
                                    ("auroc_within_class", "expected_auroc_within_class")):  # fmt: skip
                    point = report[a][var][metric] - report[b][var][metric]
                    if not math.isfinite(point):
                        continue
                    iv = difference_interval(
                        boot[a][var][key],
                        boot[b][var][key],
                        point,
                        jackknife=(jack[a][var][key], jack[b][var][key]),
                    )
                    diffs[f"{a} - {b}: {var} {metric}"] = {
                        "diff": point,
                        "low": iv["low"],
                        "high": iv["high"],
                        "excludes_zero": bool(iv["low"] > 0 or iv["high"] < 0),
                    }
        row["differences"] = diffs
        out[str(t)] = row
    return out


def summarise_long_term(
    results: Sequence[dict[str, Any]], scene_ids: Sequence[str], config: Any
) -> dict[str, Any]:
    """The results document of a long-term run (without its config and timings)."""
    distances, distance_interval = distance_tables(
        results, scene_ids, config.seed, config.bootstrap
    )
    expected = ExpectedConfig(draws=config.draws, seed=config.seed, bootstrap=config.bootstrap)
    has_truth = all(v["p_true"] is not None for r in results for v in r["visits"])
    predictions = prediction_tables(results, expected) if has_truth else {}
    doc: dict[str, Any] = {
        "visits": config.visits,
        "n": config.n,
        "planner": config.planner,
        "split": config.split,
        "distance": distances,
        "distance_interval": distance_interval,
        "prediction": predictions,
        "prediction_interval": interval_record(expected, len(results)) if has_truth else None,
        "sensed_per_visit": _sensed(results),
    }
    doc["markdown"] = long_term_markdown(doc)
    return doc


def _sensed(results: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Agent -> mean objects sensed per visit with an episode."""
    out = {}
    for agent in AGENTS:
        xs = [e["sensed"] for r in results for e in r["episodes"]
              if e["agent"] == agent and e["distance"] is not None]  # fmt: skip
        out[agent] = float(np.mean(xs)) if xs else math.nan
    return out


def _fmt(iv: dict[str, float], signed: bool = False) -> str:
    if not math.isfinite(iv["mean"]):
        return "-"
    f = "{:+.2f}" if signed else "{:.2f}"
    star = " *" if signed and (iv["low"] > 0 or iv["high"] < 0) else ""
    return f"{f.format(iv['mean'])} [{f.format(iv['low'])}, {f.format(iv['high'])}]{star}"


def long_term_markdown(doc: dict[str, Any]) -> str:
    """The two tables: distance to n by visit, prediction quality by visit."""
    lines = [
        f"### Long-term operation: {doc['visits']} visits per place, n = {doc['n']} "
        f"({doc['split']} split)",
        "",
        f"Mean distance to n (m) per visit; static, online and history: planner "
        f"`{doc['planner']}` on that belief [95% percentile interval, bootstrap over places]; "
        "differences paired on the same places, * the interval excludes zero.",
        "",
        "| visit | " + " | ".join(AGENTS) + " | online - static | online - coverage |",
        "|---|" + "---|" * (len(AGENTS) + 2),
    ]
    for t, row in doc["distance"].items():
        cells = [_fmt(row[a]) for a in AGENTS]
        d = row["differences"]
        cells += [
            _fmt(d["online - static"], True),
            _fmt(d["online - coverage"], True),
        ]
        lines.append(f"| {t} | " + " | ".join(cells) + " |")
    if doc["prediction"]:
        lines += [
            "",
            "Prediction of each visit: expected within-class / pooled position AUROC of each "
            "belief before the visit (against the generator's true probabilities); the "
            "differences' 95% BCa intervals over scenes, * excludes zero.",
            "",
            "| visit | static | online | history | online - static (within) | "
            "online - history (within) |",
            "|---|---|---|---|---|---|",
        ]
        for t, row in doc["prediction"].items():
            cells = [
                f"{row[b]['position']['auroc_within_class']:.3f} / "
                f"{row[b]['position']['auroc']:.3f}"
                for b in ("static", "online", "history")
            ]
            for a, b in BELIEF_DIFFERENCES:
                d = row["differences"].get(f"{a} - {b}: position auroc_within_class")
                cells.append(
                    "-"
                    if d is None
                    else f"{d['diff']:+.3f} [{d['low']:+.3f}, {d['high']:+.3f}]"
                    + (" *" if d["excludes_zero"] else "")
                )
            lines.append(f"| {t} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_long_term(doc: dict[str, Any]) -> bytes:
    """PNG bytes: distance to n per agent and within-class position AUROC per belief, against
    the visit index, with their intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    visits = [int(t) for t in doc["distance"]]
    for agent in AGENTS:
        m = np.array([doc["distance"][str(t)][agent]["mean"] for t in visits])
        lo = np.array([doc["distance"][str(t)][agent]["low"] for t in visits])
        hi = np.array([doc["distance"][str(t)][agent]["high"] for t in visits])
        axes[0].plot(visits, m, marker="o", label=agent, color=COLOURS[agent])
        axes[0].fill_between(visits, lo, hi, alpha=0.12, color=COLOURS[agent])
    axes[0].set(xlabel="visit", ylabel=f"distance to n = {doc['n']} (m)", title="Search cost")
    axes[0].legend(fontsize=8)
    if doc["prediction"]:
        pv = [int(t) for t in doc["prediction"]]
        for b in ("static", "online", "history"):
            y = [doc["prediction"][str(t)][b]["position"]["auroc_within_class"] for t in pv]
            axes[1].plot(pv, y, marker="o", label=b, color=COLOURS[b])
        axes[1].set(
            xlabel="visit",
            ylabel="expected within-class position AUROC",
            title="Prediction of the visit's changes",
        )
        axes[1].legend(fontsize=8)
    for ax in axes:
        ax.set_xticks(visits)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def write_long_term_recording(
    path: Any, results: Sequence[dict[str, Any]], jobs: Sequence[Any], dataset: Any, text: str
) -> None:
    """The recorded places: one recording episode per visit (episode ``100 k + t`` of place
    ``k``; the timeline steps through the visits), boxes coloured by the online belief, the
    visit's true changes, every agent's path and distances to each change."""
    from vsg_sim.data.taxonomy import default_taxonomy
    from vsg_sim.planners import combine_change_probabilities
    from vsg_sim.recording.writer import EpisodeRecord, write_recording

    structural = np.array([c.structural for c in default_taxonomy().classes], dtype=bool)
    records = []
    for job, result in zip(jobs, results, strict=True):
        if not job.record:
            continue
        scene = dataset.scene(job.scene_id)
        for v in result["visits"]:
            t = int(v["visit"])
            prior = scene.scan(job.scan_ids[t - 1]).objects
            eps = {e["agent"]: e for e in result["episodes"] if e["visit"] == t}
            belief = np.asarray(v["beliefs"]["online"], dtype=np.float64)
            records.append(
                EpisodeRecord(
                    episode=job.index * 100 + t,
                    scene_id=job.scene_id,
                    prior_id=job.scan_ids[t - 1],
                    realised_id=job.scan_ids[t],
                    centroids=prior.centroids,
                    extents=prior.extents,
                    rotations=prior.rotations,
                    labels=prior.labels,
                    structural=structural[prior.class_ids],
                    variability=combine_change_probabilities(belief, prior.has_state()),
                    changed=np.asarray(v["y"], dtype=bool) & np.asarray(v["mask"], dtype=bool),
                    trajectories={
                        a: np.asarray(e.get("trajectory", []), dtype=np.float64).reshape(-1, 3)
                        for a, e in eps.items()
                        if a in AGENTS
                    },
                    distances={
                        a: np.asarray(e.get("distance_to_change", []), dtype=np.float64)
                        for a, e in eps.items()
                    },
                )
            )
    write_recording(path, records, list(AGENTS), text, recording_id="vsg_sim-long-term")
