"""Training on futures: labels, weights, the grouped loop and the CLI flag."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vsg_sim.cli import train as train_cli
from vsg_sim.data import load_dataset
from vsg_sim.data.labels import pair_labels
from vsg_sim.data.taxonomy import default_taxonomy
from vsg_sim.learning.dataset import TrainingError, scene_graphs
from vsg_sim.learning.embedding import EmbeddingConfig, fit_embedding
from vsg_sim.learning.sampled_outcomes import attach_sampled_outcomes, load_sampled_outcomes
from vsg_sim.learning.training import TrainConfig, _group, source_groups, train
from vsg_sim.synth import load_ground_truth

EMB = EmbeddingConfig(tau_m=1.0, tau_percentile=None)


def test_written_outcomes_are_the_pair_labels(synthetic_root: Path) -> None:
    """Future 0 (the written rescan) read back through the labels is the generator's outcome:
    futures and realised labels mean the same thing."""
    ds = load_dataset(synthetic_root)
    for t in load_ground_truth(synthetic_root):
        lab = pair_labels(ds.scene(t.reference_id), t.reference_id, t.rescan_id)
        alive = ~t.outcome[:, 2]
        mask = np.stack([alive & t.has_state, alive, np.ones_like(alive)], axis=1)
        np.testing.assert_array_equal(lab.mask, mask)
        np.testing.assert_array_equal(lab.y & lab.mask, t.outcome & mask)


def test_attach_futures_weights_and_groups(synthetic_root: Path) -> None:
    tax = default_taxonomy()
    ds = load_dataset(synthetic_root, tax)
    scenes = ds.split("train")
    spec = fit_embedding([s for sc in scenes for s in sc.scans], tax, EMB)
    graphs, keys = scene_graphs(scenes, spec)
    fut = load_sampled_outcomes(synthetic_root, 3, seed=0)
    same, same_keys = attach_sampled_outcomes(graphs, keys, fut, 1)
    assert same == list(graphs) and same_keys == list(keys)
    g4, k4 = attach_sampled_outcomes(graphs, keys, fut, 4, "pair")
    refs = sum(k.source_id == k.scene_id for k in keys)
    assert len(g4) == len(graphs) + 3 * refs and len(k4) == len(g4)
    groups = _group(g4, source_groups(k4))
    assert sum(g.pairs for g in groups) == pytest.approx(len(graphs))  # K futures = one pair
    first = next(i for i, k in enumerate(k4) if k.source_id == k.scene_id)
    pf = fut.pair(k4[first].scene_id, k4[first].target_id)
    y, mask = pf.labels()
    np.testing.assert_allclose(g4[first + 1].mask.numpy(), mask[0] * 0.25)
    np.testing.assert_array_equal(g4[first + 2].y.numpy() > 0.5, y[1])
    gf, _ = attach_sampled_outcomes(graphs, keys, fut, 4, "future")
    assert sum(g.pairs for g in _group(gf, source_groups(keys=k4))) == len(graphs) + 3 * refs
    with pytest.raises(TrainingError, match="available"):
        attach_sampled_outcomes(graphs, keys, fut, 5)


def test_train_with_futures(synthetic_root: Path, tmp_path: Path) -> None:
    tax = default_taxonomy()
    ds = load_dataset(synthetic_root, tax)
    cfg = TrainConfig(model="mlp", embedding=EMB, epochs=1, futures=3, pairs="reference", seed=1)
    with pytest.raises(TrainingError, match="needs the generator's futures"):
        train(ds, tax, cfg)
    res = train(ds, tax, cfg, futures=load_sampled_outcomes(synthetic_root, 2, seed=1))
    assert res.num_train_pairs == sum(len(s.rescans) for s in ds.split("train"))
    out = tmp_path / "m.pt"
    args = ["--data", str(synthetic_root), "--out", str(out), "--model", "mlp", "--epochs", "1"]
    flags = ["--futures", "2", "--future-weight", "future", "--no-progress", "--quiet"]
    assert train_cli.main([*args, *flags]) == 0
    summary = json.loads(out.with_name(out.name + ".json").read_text())
    assert summary["config"]["futures"] == 2 and summary["config"]["future_weight"] == "future"
    with pytest.raises(TrainingError, match="futures"):
        TrainConfig(futures=0)
