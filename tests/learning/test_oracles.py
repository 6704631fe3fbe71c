"""The reference predictors of a synthetic set: ideal class prior and activity-blind oracle."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vsg_sim.data import load_dataset
from vsg_sim.data.taxonomy import default_taxonomy
from vsg_sim.learning.dataset import TrainingError, scene_graphs
from vsg_sim.learning.embedding import EmbeddingConfig, fit_embedding
from vsg_sim.learning.evaluation import truth_mapping
from vsg_sim.learning.oracles import (
    blind_oracle_scenes,
    ideal_class_rates,
    ideal_prior_scenes,
    scores_on_graphs,
)
from vsg_sim.synth import load_ground_truth


def test_ideal_rates_are_class_means_and_blind_oracle_aligns(synthetic_root: Path) -> None:
    tax = default_taxonomy()
    ds = load_dataset(synthetic_root, tax)
    truth = load_ground_truth(synthetic_root)
    rates = ideal_class_rates(ds, truth)
    # instance: the plain mean of P(removed) over every reference -> rescan pair
    chair = tax.class_id("chair")
    vals = [
        p.probabilities[k, 2]
        for p in truth
        for k, c in enumerate(ds.scene(p.reference_id).reference.objects.class_ids)
        if c == chair
    ]
    assert rates[chair][2] == pytest.approx(np.mean(vals))
    ideal = ideal_prior_scenes(ds, truth)
    blind = blind_oracle_scenes(synthetic_root, tax)
    assert set(blind) == set(ideal) == {s.scene_id for s in ds}
    scenes = ds.split("test")
    spec = fit_embedding(
        [s.reference for s in ds.split("train")],
        tax,
        EmbeddingConfig(tau_m=1.0, tau_percentile=None),
    )
    graphs, keys = scene_graphs(
        scenes, spec, None, truth_mapping(truth), reference_source_only=True
    )
    got = scores_on_graphs(graphs, keys, blind)
    assert got.shape == (sum(int(g.num_nodes) for g in graphs), 3)
    assert ((got >= 0) & (got <= 1)).all()
    # the blind oracle differs from the truth only through the latent activity
    p_true = np.concatenate([g.p_true.numpy() for g in graphs])
    assert np.corrcoef(got[:, 1], p_true[:, 1])[0, 1] > 0.8
    all_graphs, all_keys = scene_graphs(scenes, spec)
    with pytest.raises(TrainingError, match="not the reference"):
        scores_on_graphs(all_graphs, all_keys, blind)
