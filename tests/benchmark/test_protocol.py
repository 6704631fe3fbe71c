"""Protocol switches: validation, presets, what counts, the paper's charge geometry, the CLI."""

from __future__ import annotations

import numpy as np
import pytest

from vsg_sim.benchmark import BenchmarkError
from vsg_sim.benchmark.config import protocol_preset
from vsg_sim.benchmark.protocol import (
    PROTOCOLS,
    Protocol,
    counted_changes,
    counted_probabilities,
    target_centroid_matrix,
)
from vsg_sim.cli.benchmark import build_parser, config_from_args


def test_validation_names_what_exists() -> None:
    with pytest.raises(ValueError, match="unknown kinds"):
        Protocol(changes=("state", "moved"))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="at least one"):
        Protocol(changes=())
    with pytest.raises(ValueError, match="metric"):
        Protocol(metric="manhattan")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="centroid2d"):
        Protocol(charge="target_centroids")  # driven metres cannot be charged on centroids
    # one order everywhere, whatever order was given
    assert Protocol(changes=("position", "state")).changes == ("state", "position")


def test_counted_changes_and_probabilities() -> None:
    y = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0]], dtype=bool)
    mask = np.ones_like(y)
    paper = PROTOCOLS["paper"]
    assert counted_changes(y, mask, paper).tolist() == [True, True, False, True]
    only_pos = Protocol(changes=("position",))
    assert counted_changes(y, mask, only_pos).tolist() == [False, True, False, True]
    assert counted_changes(y, np.zeros_like(y), Protocol()).tolist() == [False] * 4
    p = np.array([[0.2, 0.5, 0.5]])
    # without instance: state and position weighted by survival, instance zeroed
    assert counted_probabilities(p, paper) == pytest.approx(np.array([[0.1, 0.25, 0.0]]))
    assert counted_probabilities(p, Protocol(changes=("instance",))) == pytest.approx(
        np.array([[0.0, 0.0, 0.5]])
    )
    assert counted_probabilities(p, Protocol()) == pytest.approx(p)


def test_paper_charge_is_3d_between_objects_and_flat_from_the_start() -> None:
    centroids = np.array([[3.0, 4.0, 2.0], [3.0, 4.0, 0.0]])
    m = target_centroid_matrix(np.array([0.0, 0.0]), centroids)
    assert m[0, 1] == pytest.approx(5.0) and m[0, 2] == pytest.approx(5.0)
    assert m[1, 2] == pytest.approx(2.0) and m[2, 1] == pytest.approx(2.0)
    assert np.allclose(np.diag(m), 0.0)


def test_cli_presets_and_overrides() -> None:
    parser = build_parser()
    cfg = config_from_args(parser.parse_args(["--protocol", "paper", "--changes", "position"]))
    assert cfg.protocol.changes == ("position",)
    assert cfg.protocol.metric == "centroid2d" and cfg.protocol.charge == "target_centroids"
    assert protocol_preset(cfg.protocol) == "custom"
    cfg = config_from_args(parser.parse_args(["--protocol", "paper"]))
    assert protocol_preset(cfg.protocol) == "paper"
    assert protocol_preset(config_from_args(parser.parse_args([])).protocol) == "default"
    with pytest.raises(BenchmarkError, match="--changes"):
        config_from_args(parser.parse_args(["--changes", "moved"]))
    with pytest.raises(BenchmarkError, match="charge"):
        config_from_args(parser.parse_args(["--charge", "target_centroids"]))
