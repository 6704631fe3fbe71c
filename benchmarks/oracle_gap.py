"""Where the gap to the Bayes oracle comes from: knowledge no scene graph holds vs the model.

    python benchmarks/oracle_gap.py [--checkpoint assets/models/deltavsg_default.pt] [--split test]
        [--factors] [--data DIR]

On the reference -> rescan pairs of the split of the default synthetic set (seed 0), it scores
AUROC per variability for

* the Bayes oracle: the generator's true probabilities, which include each scene's latent
  activity ``a_s`` (log-normal, sigma 0.4) that the reference scene graph does not show;
* the activity-blind oracle (:func:`vsg_sim.synth.activity_blind_probabilities`): the same
  generator with ``a_s`` replaced by its mean 1, i.e. the best a model can do from the graph
  (to first order; the object count still hints at ``a_s``);
* the ideal class prior: every object gets the exact mean of the activity-blind probabilities
  of its class over all scenes (what a class prior fitted on infinite data would say; no
  context at all);
* the checkpoint (DeltaVSG by default) and the class prior fitted on the training split;
* with ``--factors``: the activity-blind oracle with one more context factor of the generator
  switched off (:data:`vsg_sim.synth.CONTEXT_FACTORS`), i.e. what that factor is worth.

"irreducible" = oracle - blind oracle; "model gap" = blind oracle - checkpoint; "context" =
blind oracle - ideal class prior (all that graph context can add over exact class rates).

``--data`` reads another synthetic set (its generator configuration, from its
``synthetic_config.json``, is replayed for the blind oracle), e.g. a small one for a smoke run.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vsg_sim.data.reader import load_dataset
from vsg_sim.data.scene import Dataset
from vsg_sim.data.taxonomy import default_taxonomy
from vsg_sim.learning.checkpoint import load_checkpoint
from vsg_sim.learning.dataset import make_splits, scene_graphs
from vsg_sim.learning.embedding import VARIABILITIES
from vsg_sim.learning.evaluation import load_truth
from vsg_sim.learning.inference import predict_graphs
from vsg_sim.learning.metrics import report
from vsg_sim.learning.models import build_model, get_model
from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT
from vsg_sim.synth import (
    CONTEXT_FACTORS,
    activity_blind_probabilities,
    read_config,
    resolve_data_root,
)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--checkpoint", type=Path, default=DEFAULT_CHECKPOINT)
    parser.add_argument("--split", default="test", choices=("validation", "test"))
    parser.add_argument("--factors", action="store_true", help="also ablate each context factor")
    parser.add_argument("--data", type=Path, default=None, help="(the default synthetic set)")
    args = parser.parse_args(argv)
    tax = default_taxonomy()
    root = resolve_data_root(args.data)
    dataset = load_dataset(root, tax)
    truth = load_truth(root)
    if truth is None:
        print(f"{root}: no ground truth (not a synthetic data set?)", file=sys.stderr)
        return 2
    synth_config = read_config(root)  # the default set's: SynthConfig(seed=0)
    blind = activity_blind_probabilities(synth_config, tax)
    blind_truth = {}
    for (ref, rescan), (ids, _) in truth.items():
        b_ids, b_probs = blind[ref]
        if not np.array_equal(ids, b_ids):
            print(f"scene {ref}: replayed objects differ from the data set's", file=sys.stderr)
            return 1
        blind_truth[(ref, rescan)] = (ids, b_probs)
    ck = load_checkpoint(args.checkpoint, tax)
    scenes = dataset.split(args.split)
    labels = ck.config.labels
    rows: dict[str, list[float]] = {}

    def score(name: str, model: Any, graphs: list[Any]) -> None:
        rep = report(predict_graphs(model, graphs))
        rows[name] = [float(rep[v]["auroc"]) for v in VARIABILITIES]

    graphs, _ = scene_graphs(scenes, ck.spec, labels, truth, reference_source_only=True)
    blind_graphs, _ = scene_graphs(scenes, ck.spec, labels, blind_truth, reference_source_only=True)
    oracle = get_model("bayes_oracle")
    score("bayes oracle", oracle, graphs)
    score("activity-blind oracle", oracle, blind_graphs)
    score(f"{ck.config.model} ({args.checkpoint.name})", ck.model, graphs)
    prior = build_model("class_prior", ck.layout)
    train_graphs, _ = scene_graphs(make_splits(dataset).train, ck.spec, labels)
    prior.fit_statistics(train_graphs)
    score("class prior", prior, graphs)
    ideal = ideal_class_rates(dataset, blind)
    ideal_truth = {}
    for (ref, rescan), (ids, _) in truth.items():
        objects = dataset.scene(ref).reference.objects
        row_of = objects.index_of()
        classes = [int(objects.class_ids[row_of[int(i)]]) for i in ids]
        ideal_truth[(ref, rescan)] = (ids, np.stack([ideal[c] for c in classes]))
    ideal_graphs, _ = scene_graphs(scenes, ck.spec, labels, ideal_truth, reference_source_only=True)
    score("ideal class prior (exact class rates)", oracle, ideal_graphs)
    if args.factors:
        for factor in CONTEXT_FACTORS:
            probs = activity_blind_probabilities(synth_config, tax, without=[factor])
            t = {key: (ids, probs[key[0]][1]) for key, (ids, _) in truth.items()}
            g, _ = scene_graphs(scenes, ck.spec, labels, t, reference_source_only=True)
            score(f"blind oracle without the {factor} factor", oracle, g)
    print(f"{len(graphs)} reference -> rescan pairs of the {args.split} split; AUROC")
    print(f"| row | {' | '.join(VARIABILITIES)} |")
    print("|---|" + "---|" * len(VARIABILITIES))
    for name, vals in rows.items():
        print(f"| {name} | {' | '.join(f'{v:.3f}' for v in vals)} |")
    names = list(rows)
    o, b, m, i = (rows[k] for k in (names[0], names[1], names[2], names[4]))

    def diff(label: str, x: list[float], y: list[float]) -> None:
        print(f"| {label} | {' | '.join(f'{p - q:+.3f}' for p, q in zip(x, y, strict=True))} |")

    diff("irreducible (oracle - blind)", o, b)
    diff("model gap (blind - model)", b, m)
    diff("context (blind - ideal class prior)", b, i)
    return 0


def ideal_class_rates(
    dataset: Dataset, probs: dict[str, tuple[np.ndarray, np.ndarray]]
) -> dict[int, np.ndarray]:
    """Class id -> (3,) mean probabilities over all reference objects, each weighted by its
    scene's number of rescans (the weighting the generator calibrates with)."""
    sums: dict[int, np.ndarray] = {}
    weights: dict[int, float] = {}
    for scene in dataset.scenes:
        ids, p = probs[scene.scene_id]
        objects = scene.reference.objects
        rows = objects.index_of()
        w = float(len(scene.rescans))
        for k, iid in enumerate(ids):
            c = int(objects.class_ids[rows[int(iid)]])
            sums[c] = sums.get(c, np.zeros(3)) + w * p[k]
            weights[c] = weights.get(c, 0.0) + w
    return {c: sums[c] / max(weights[c], 1e-12) for c in sums}


if __name__ == "__main__":
    sys.exit(main())
