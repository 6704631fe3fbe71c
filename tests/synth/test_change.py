"""The context-strength knob of the change process (vsg_sim.synth.change)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vsg_sim.data.labels import pair_labels
from vsg_sim.data.scene import Dataset
from vsg_sim.synth import (
    GeneratorTruth,
    SynthConfig,
    SynthError,
    cached_dataset_root,
    generate,
    read_config,
    write_synthetic,
)
from vsg_sim.synth.config import CONFIG_FILE, REAL_CLASS_RATES

N = 40


@pytest.fixture(scope="module")
def sweep() -> dict[float, tuple[Dataset, GeneratorTruth]]:
    return {s: generate(SynthConfig(num_scenes=N, seed=5, context_strength=s)) for s in (0, 1, 2)}


def _by_class(ds: Dataset, truth: GeneratorTruth) -> dict[str, list[np.ndarray]]:
    out: dict[str, list[np.ndarray]] = {}
    for p in truth:
        labels = ds.scene(p.reference_id).reference.objects.labels
        for k, lab in enumerate(labels):
            out.setdefault(lab, []).append(np.r_[p.probabilities[k], p.has_state[k]])
    return out


def test_zero_strength_leaves_only_class_rates(sweep: dict) -> None:
    ds, truth = sweep[0]
    for lab, rows in _by_class(ds, truth).items():
        a = np.array(rows)
        for k in range(3):
            vals = a[a[:, 3] > 0, k] if k == 0 else a[:, k]
            if len(vals):
                assert np.ptp(vals) < 1e-12, (lab, k)
    # the outcomes still follow them and stay consistent with the labels
    for t in truth:
        scene = ds.scene(t.reference_id)
        lab = pair_labels(scene, t.reference_id, t.rescan_id)
        np.testing.assert_array_equal(lab.y[:, 2], t.outcome[:, 2])
        np.testing.assert_array_equal(lab.y[:, 1] & lab.mask[:, 1], t.outcome[:, 1])


def test_class_marginals_match_at_every_strength(sweep: dict) -> None:
    """Chairs stand on the floor (no support to follow): their rescan-weighted mean removal
    probability is solved to the real rate at every s; the spread inside the class grows."""
    spreads = []
    for s in (0, 1, 2):
        ds, truth = sweep[s]
        rows = np.array(_by_class(ds, truth)["chair"])
        assert rows[:, 2].mean() == pytest.approx(REAL_CLASS_RATES["chair"][2], abs=1e-6)
        spreads.append(np.std(np.log(rows[:, 2])))
    assert spreads[0] < 1e-9 < spreads[1] < spreads[2]


def test_strength_one_is_the_default_and_round_trips(tmp_path: Path) -> None:
    assert SynthConfig(context_strength=1.0) == SynthConfig()
    assert "context_strength" not in SynthConfig().to_json()  # default files unchanged
    cfg = SynthConfig(num_scenes=3, seed=2, context_strength=0.5, activity_sigma=0.1)
    assert SynthConfig.from_json(cfg.to_json()) == cfg
    root = write_synthetic(tmp_path / "d", cfg)
    assert read_config(root) == cfg
    cached = cached_dataset_root(cfg, cache_dir=tmp_path / "cache")
    assert cached.name.startswith("synthetic-v1-seed2-") and read_config(cached) == cfg
    assert cached_dataset_root(cfg, cache_dir=tmp_path / "cache") == cached
    with pytest.raises(ValueError, match="context_strength"):
        SynthConfig(context_strength=-1.0)
    with pytest.raises(ValueError, match="unknown SynthConfig fields"):
        SynthConfig.from_json({"context": 1})
    (root / CONFIG_FILE).write_text(json.dumps({"generator_version": 99, "config": {}}))
    with pytest.raises(SynthError, match="version 99"):
        read_config(root)
    with pytest.raises(SynthError, match="not found"):
        read_config(tmp_path)
