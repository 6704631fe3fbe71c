"""What the planners learn from the training split before a run: the sight-detection fit."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vsg_sim.benchmark.config import BenchmarkConfig
from vsg_sim.benchmark.episodes import env_options, load_inputs
from vsg_sim.benchmark.priors import training_sight_detection
from vsg_sim.planners.sighted import SIGHT_BINS


def test_training_sight_detection_counts_the_training_pairs(synthetic_root: Path) -> None:
    config = BenchmarkConfig(data=synthetic_root, planners=("coverage",))
    loaded = load_inputs(str(synthetic_root), config)
    fit = training_sight_detection(loaded.dataset, config.protocol, env_options(config, loaded))
    assert fit["bins"] == list(SIGHT_BINS) and fit["pairs"] >= 1
    changes, reported = np.array(fit["changes"]), np.array(fit["reported"])
    assert changes.sum() > 0 and ((reported >= 0) & (reported <= changes)).all()
    np.testing.assert_allclose(fit["rate"], (reported + 1) / (changes + 2), atol=1e-6)
    again = training_sight_detection(loaded.dataset, config.protocol, env_options(config, loaded))
    assert again == fit  # no randomness: the same set, the same forecast
