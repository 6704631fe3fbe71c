"""Training on perceived graphs (``--perception``): true labels of the detected objects, a fresh
perceived copy per epoch, deterministic for a seed, recorded in the card; the default run is
the one before the option existed."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from vsg_sim.cli import train as train_cli
from vsg_sim.data import load_dataset
from vsg_sim.data.assets import asset_path
from vsg_sim.data.labels import pair_labels
from vsg_sim.data.taxonomy import default_taxonomy
from vsg_sim.learning.dataset import TrainingError, scene_graphs, split_scans
from vsg_sim.learning.embedding import EmbeddingConfig, fit_embedding
from vsg_sim.learning.graph_groups import group_graphs
from vsg_sim.learning.perceived_training import (
    perceived_group,
    perceived_training_data,
    reference_labels,
)
from vsg_sim.learning.sampled_outcomes import attach_sampled_outcomes, load_sampled_outcomes
from vsg_sim.learning.training import TrainConfig, source_groups

EMB = EmbeddingConfig(tau_m=1.0, tau_percentile=None)
#: The keys a default configuration recorded before the perception fields existed.
RECORDED = {
    "model", "model_kwargs", "embedding", "labels", "epochs", "batch_size", "lr",
    "weight_decay", "gamma", "pos_weight", "sampling", "patience", "validation_fraction",
    "seed", "calibration", "futures", "future_weight", "pairs",
}  # fmt: skip


def test_default_config_is_recorded_as_before() -> None:
    """No perception keys in a default configuration: its card and the fingerprint of its
    progress file are unchanged; the shipped card's configuration reads back to itself."""
    assert set(TrainConfig().to_dict()) == RECORDED
    card = json.loads(asset_path("models", "deltavsg_default.pt.json").read_text())
    assert TrainConfig.from_dict(card["config"]).to_dict() == card["config"]
    cfg = TrainConfig(perception="poor", perception_seed=3)
    assert cfg.to_dict()["perception"] == "poor" and cfg.to_dict()["perception_seed"] == 3
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg


def test_bad_level_names_the_argument(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(TrainingError, match=r"TrainConfig.perception.*realistic"):
        TrainConfig(perception="realistc")
    with pytest.raises(TrainingError, match="perception_seed"):
        TrainConfig(perception="poor", perception_seed=-1)
    with pytest.raises(SystemExit) as exc:
        train_cli.build_parser().parse_args(["--perception", "bogus"])
    assert exc.value.code == 2 and "--perception" in capsys.readouterr().err


def test_identity_perception_gives_the_default_groups(synthetic_root: Path) -> None:
    """With the true scene as the 'perceived' one, a reference group holds exactly the labels,
    weights and futures of the unperceived run's group: only the input graph changes."""
    tax = default_taxonomy()
    scenes = load_dataset(synthetic_root, tax).split("train")[:3]
    spec = fit_embedding(split_scans(scenes), tax, EMB)
    fut = load_sampled_outcomes(synthetic_root, 2, seed=0)
    cfg = TrainConfig(futures=3, pairs="reference", embedding=EMB)
    graphs, keys = scene_graphs(scenes, spec, reference_source_only=True)
    graphs, keys = attach_sampled_outcomes(graphs, keys, fut, 3, "pair")
    expected = group_graphs(graphs, source_groups(keys))
    for scene, want in zip(scenes, expected, strict=True):
        got = perceived_group(
            reference_labels(scene, scene.scan_ids[1:], cfg, fut, "pair"), scene, spec
        )
        torch.testing.assert_close(got.y, want.y)
        torch.testing.assert_close(got.mask, want.mask)
        torch.testing.assert_close(got.rows, want.rows)
        assert got.pairs == pytest.approx(want.pairs) and got.positives == want.positives
        torch.testing.assert_close(got.graph.x, want.graph.x)


def test_epochs_draw_fresh_copies_with_true_labels(synthetic_root: Path) -> None:
    """Epoch e's graphs are a perceived copy (objects missed, never invented), labelled with
    the TRUE labels of the detected objects; each epoch draws anew, the same epoch the same."""
    tax = default_taxonomy()
    ds = load_dataset(synthetic_root, tax)
    train, val = ds.split("train"), ds.split("validation")
    spec = fit_embedding(split_scans(train), tax, EMB)
    cfg = TrainConfig(pairs="all", embedding=EMB, perception="poor", perception_seed=1)
    data = perceived_training_data(train, val, spec, tax, cfg)
    one, again, two = data.epoch_groups(1), data.epoch_groups(1), data.epoch_groups(2)
    assert len(one) == len(two)
    nodes = [int(g.graph.num_nodes) for g in one]
    assert nodes == [int(g.graph.num_nodes) for g in again]
    assert nodes != [int(g.graph.num_nodes) for g in two]  # a fresh draw
    scene, group = train[0], one[0]  # the first scene's reference group
    ids = group.graph.instance_ids.numpy()
    true_ids = scene.reference.objects.instance_ids
    assert set(ids) <= set(true_ids.tolist())
    graphs, keys = scene_graphs(train, spec)
    true = [int(g.graph.num_nodes) for g in group_graphs(graphs, source_groups(keys))]
    assert len(true) == len(nodes) and sum(nodes) < sum(true)  # objects were missed
    lab = pair_labels(scene, scene.scene_id, scene.scan_ids[1], cfg.labels)
    rows = np.searchsorted(true_ids, ids)
    np.testing.assert_array_equal(group.y[: len(ids)].numpy() > 0.5, lab.y[rows])
    assert data.num_train_pairs == sum(len(s.scans) * (len(s.scans) - 1) for s in train)
    assert len(data.val_graphs) == len(data.val_keys) > 0


def _train(root: Path, out: Path, *extra: str) -> dict[str, Any]:
    args = ["--data", str(root), "--out", str(out), "--epochs", "2", "--futures", "2"]
    flags = ["--pairs", "reference", "--no-progress", "--quiet", "--tau", "1.0", *extra]
    assert train_cli.main([*args, *flags]) == 0
    return dict(json.loads(out.with_name(out.name + ".json").read_text()))


def test_cli_trains_on_perceived_graphs_deterministically(
    synthetic_root: Path, tmp_path: Path
) -> None:
    a = _train(synthetic_root, tmp_path / "a.pt", "--perception", "realistic")
    b = _train(synthetic_root, tmp_path / "b.pt", "--perception", "realistic")
    c = _train(
        synthetic_root, tmp_path / "c.pt", "--perception", "realistic", "--perception-seed", "4"
    )
    plain = _train(synthetic_root, tmp_path / "d.pt")
    assert a["perception"]["level"] == "realistic" and a["perception"]["seed"] == 0
    assert a["config"]["perception"] == "realistic" and c["perception"]["seed"] == 4
    assert a["validation"] == b["validation"] and a["thresholds"] == b["thresholds"]
    sa = torch.load(tmp_path / "a.pt", weights_only=False)
    sb = torch.load(tmp_path / "b.pt", weights_only=False)
    for k, v in sa["state_dict"].items():
        torch.testing.assert_close(v, sb["state_dict"][k], rtol=0, atol=0)
    assert a["validation"] != c["validation"]  # another perception seed, other noise
    assert "perception" not in plain and "perception" not in plain["config"]
