"""Learning benchmark: training time, test AUROC vs class prior / MLP / Bayes oracle, latency.

Usage::

    .venv/bin/python benchmarks/bench_learning.py [--data DIR] [--seeds 0 1 2]
        [--models deltavsg mlp class_prior] [--epochs N] [--json OUT] [--quick]

Defaults: the embedded synthetic data set (seed 0), seeds 0 1 2, DeltaVSG, MLP and the class
prior with the library defaults, 2 torch threads. For each model and seed it trains on the
training split (validation for early stopping), then reports on the TEST split: AUROC per
variability on all ordered pairs, and on reference -> rescan pairs beside the Bayes oracle.
It also reports the training wall time, the checkpoint size, the prediction latency of
:class:`vsg_sim.learning.prediction.Predictor` on a ~32-object scan (median of 200 calls) and peak RSS.
``--quick`` is a smoke run: seed 0 only, one epoch, 5 timed prediction calls.
"""

from __future__ import annotations

import argparse
import io
import json
import statistics
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from vsg_sim.data.reader import load_dataset
from vsg_sim.data.taxonomy import default_taxonomy
from vsg_sim.learning.checkpoint import checkpoint_dict, load_checkpoint, save_checkpoint
from vsg_sim.learning.dataset import scene_graphs
from vsg_sim.learning.embedding import VARIABILITIES
from vsg_sim.learning.evaluation import load_truth
from vsg_sim.learning.inference import predict_graphs
from vsg_sim.learning.metrics import report
from vsg_sim.learning.models import get_model
from vsg_sim.learning.prediction import Predictor
from vsg_sim.learning.training import TrainConfig, train
from vsg_sim.runtime import peak_rss_mb
from vsg_sim.synth import resolve_data_root

LATENCY_CALLS = 200
WARMUP_CALLS = 20


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--data", type=Path, default=None, help="(the default synthetic set)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--models", nargs="+", default=["deltavsg", "mlp", "class_prior"])
    p.add_argument("--epochs", type=int, default=TrainConfig.epochs)
    p.add_argument("--json", type=Path, default=None)
    p.add_argument(
        "--quick", action="store_true", help="smoke run: seed 0, 1 epoch, 5 timed predictions"
    )
    args = p.parse_args(argv)
    calls, warmup = LATENCY_CALLS, WARMUP_CALLS
    if args.quick:
        args.seeds, args.epochs, calls, warmup = [0], 1, 5, 1
    torch.set_num_threads(2)
    tax = default_taxonomy()
    root = resolve_data_root(args.data)
    t0 = time.perf_counter()
    ds = load_dataset(root, tax)
    truth = load_truth(root)
    print(f"data {root}: {len(ds)} scenes, loaded in {time.perf_counter() - t0:.1f} s", flush=True)
    test_scenes = ds.split("test")
    rows: list[dict[str, Any]] = []
    oracle_rep = None
    latency_ck = None
    tmp = tempfile.TemporaryDirectory(prefix="bench_learning.")
    for model in args.models:
        for seed in args.seeds:
            cfg = TrainConfig(model=model, seed=seed, epochs=args.epochs)
            res = train(ds, tax, cfg)
            graphs, _ = scene_graphs(test_scenes, res.spec, cfg.labels)
            all_rep = report(predict_graphs(res.model, graphs), res.thresholds)
            row: dict[str, Any] = {
                "model": model,
                "seed": seed,
                "train_seconds": round(res.seconds, 1),
                "epochs_run": len(res.history),
                "best_epoch": res.best_epoch,
                "train_pairs": res.num_train_pairs,
                "test_pairs": len(graphs),
                "auroc_all": {v: all_rep[v]["auroc"] for v in VARIABILITIES},
                "f1_thr_all": {v: all_rep[v]["f1@thr"] for v in VARIABILITIES},
                "overall_all": all_rep["overall"],
            }
            if truth is not None:
                ref, _ = scene_graphs(
                    test_scenes, res.spec, cfg.labels, truth, reference_source_only=True
                )
                rep = report(predict_graphs(res.model, ref), res.thresholds)
                row["auroc_ref"] = {v: rep[v]["auroc"] for v in VARIABILITIES}
                if oracle_rep is None:
                    oracle_rep = report(predict_graphs(get_model("bayes_oracle"), ref))
            buf = io.BytesIO()
            torch.save(checkpoint_dict(res), buf)
            row["checkpoint_bytes"] = buf.tell()
            row["parameters"] = res.model.num_parameters()
            rows.append(row)
            print(json.dumps(row), flush=True)
            if model == "deltavsg" and latency_ck is None:
                latency_ck = save_checkpoint(Path(tmp.name) / "deltavsg.pt", res)
    out: dict[str, Any] = {"data": str(root), "rows": rows}
    if oracle_rep is not None:
        out["oracle_auroc_ref"] = {v: oracle_rep[v]["auroc"] for v in VARIABILITIES}
    # summary: mean +- std over seeds
    summary: dict[str, Any] = {}
    for model in args.models:
        mine = [r for r in rows if r["model"] == model]
        s: dict[str, Any] = {"train_seconds": statistics.mean(r["train_seconds"] for r in mine)}
        for key in ("auroc_all", "auroc_ref"):
            if key in mine[0]:
                s[key] = {
                    v: (
                        float(np.mean([r[key][v] for r in mine])),
                        float(np.std([r[key][v] for r in mine])),
                    )
                    for v in VARIABILITIES
                }
        summary[model] = s
    out["summary"] = summary
    if latency_ck is not None:
        pred = Predictor(load_checkpoint(latency_ck))
        scans = [s for sc in test_scenes for s in sc.scans]
        scan = min(scans, key=lambda s: abs(len(s.objects) - 32))
        for _ in range(warmup):
            pred.predict(scan)
        times = []
        for _ in range(calls):
            t = time.perf_counter()
            pred.predict(scan)
            times.append(time.perf_counter() - t)
        out["latency_ms"] = {
            "objects": len(scan.objects),
            "median": 1000 * statistics.median(times),
            "p95": 1000 * float(np.percentile(times, 95)),
            "threads": torch.get_num_threads(),
        }
    tmp.cleanup()
    out["peak_rss_mb"] = peak_rss_mb()
    print(json.dumps({k: v for k, v in out.items() if k != "rows"}, indent=2))
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
