"""Tests of the multi-visit generator (vsg_sim.synth.visits)."""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

from vsg_sim.data.labels import pair_labels
from vsg_sim.data.reader import load_dataset
from vsg_sim.data.scene import Dataset
from vsg_sim.data.visits import read_visit_times, visit_sequences
from vsg_sim.synth import GeneratorTruth, SynthConfig, generate, write_synthetic
from vsg_sim.synth.config import DEFAULT_HABIT_SPREAD, REAL_CLASS_RATES

SEQ = SynthConfig(num_scenes=16, seed=5, visits=4)


@pytest.fixture(scope="module")
def seq() -> tuple[Dataset, GeneratorTruth]:
    return generate(SEQ)


def test_every_reference_has_t_visits_in_order(seq: tuple[Dataset, GeneratorTruth]) -> None:
    ds, truth = seq
    assert all(len(s.rescans) == SEQ.visits for s in ds)
    assert len(truth) == SEQ.num_scenes * SEQ.visits
    for s in visit_sequences(ds):
        for previous, current in s.transitions():
            t = truth.pair(previous, current)  # the truth of each consecutive pair exists
            assert t.rescan_id == current


def test_truth_of_each_visit_matches_the_labels_of_its_pair(
    seq: tuple[Dataset, GeneratorTruth],
) -> None:
    """The realised outcome of visit t (previous -> this visit) is what the written scans say:
    removals, state changes and moves, derived through the reference's annotations."""
    ds, truth = seq
    checked = 0
    for s in visit_sequences(ds):
        scene = ds.scene(s.scene_id)
        for previous, current in s.transitions():
            t = truth.pair(previous, current)
            labels = pair_labels(scene, previous, current)
            np.testing.assert_array_equal(labels.instance_ids, t.instance_ids)
            np.testing.assert_array_equal(labels.y[:, 2], t.outcome[:, 2])
            np.testing.assert_array_equal(labels.y[:, 0] & labels.mask[:, 0], t.outcome[:, 0])
            present = ~t.outcome[:, 2]
            np.testing.assert_array_equal(labels.y[present, 1], t.outcome[present, 1])
            assert not (t.outcome & (t.probabilities == 0)).any()
            checked += len(t.instance_ids)
    assert checked > 1000


def test_later_visits_start_from_the_realised_scene(seq: tuple[Dataset, GeneratorTruth]) -> None:
    """A removed object stays gone; an object added at visit t is a source object of t + 1."""
    ds, truth = seq
    for s in visit_sequences(ds):
        for (a, b), (_, c) in pairwise(s.transitions()):
            first, second = truth.pair(a, b), truth.pair(b, c)
            kept = set(first.instance_ids[~first.outcome[:, 2]].tolist())
            assert set(second.instance_ids.tolist()) == kept | set(first.added_ids.tolist())


def _transition_lift(ds: Dataset, truth: GeneratorTruth) -> float:
    """P(moved at visit t+1 | moved at t) / P(moved at t+1 | not moved at t), same object."""
    counts = np.zeros((2, 2))  # [moved at t][moved at t+1]
    for s in visit_sequences(ds):
        pairs = [truth.pair(a, b) for a, b in s.transitions()]
        for first, second in pairwise(pairs):
            moved = dict(zip(first.instance_ids.tolist(), first.outcome[:, 1], strict=True))
            for iid, m in zip(second.instance_ids.tolist(), second.outcome[:, 1], strict=True):
                if iid in moved:
                    counts[int(moved[iid]), int(m)] += 1
    rate = counts[:, 1] / counts.sum(axis=1)
    return float(rate[1] / rate[0])


def test_habit_makes_history_informative() -> None:
    """With a habit spread, an object moved at one visit is more likely moved at the next one
    than without it (same tidying): the knob carries what the scene graph cannot show."""
    lifts = []
    for spread in (0.0, DEFAULT_HABIT_SPREAD):
        config = SynthConfig(num_scenes=120, seed=2, visits=5, habit_spread=spread, tidy_factor=1.0)
        lifts.append(_transition_lift(*generate(config)))
    assert lifts[1] > 1.25 * lifts[0], lifts


def test_class_marginals_stay_calibrated_per_visit(seq: tuple[Dataset, GeneratorTruth]) -> None:
    """Every visit re-solves the class scales over the realised objects: at every visit the mean
    exact probability of each common class is the real 3RScan rate (as in the single-visit set),
    although habit, tidying and the chain move objects around."""
    ds, truth = seq
    per_visit: dict[tuple[int, str], list[np.ndarray]] = {}
    for k, t in enumerate(truth):
        visit = k // SEQ.num_scenes  # the pairs come visit by visit, scenes in order
        src = ds.scene_of_scan(t.rescan_id).scan(t.reference_id).objects
        rows = src.index_of()
        for i, iid in enumerate(t.instance_ids.tolist()):
            per_visit.setdefault((visit, src.labels[rows[iid]]), []).append(t.probabilities[i])
    checked = 0
    for (visit, label), probs in per_visit.items():
        if label not in ("chair", "pillow", "box") or len(probs) < 12:
            continue
        _, moved, removed, _ = REAL_CLASS_RATES[label]
        mean = np.mean(probs, axis=0)
        assert abs(mean[1] - moved) < 0.03, (visit, label, mean, moved)
        assert abs(mean[2] - removed) < 0.005, (visit, label, mean, removed)
        checked += 1
    assert checked >= 2 * SEQ.visits


def test_written_sequences_read_back_with_times(tmp_path: Path) -> None:
    config = SynthConfig(num_scenes=6, seed=1, visits=3)
    root = write_synthetic(tmp_path / "seq", config)
    times = read_visit_times(root)
    assert times is not None
    seqs = visit_sequences(load_dataset(root), times)
    assert len(seqs) == 6
    for s in seqs:
        assert s.visits == 3 and s.days is not None and len(s.days) == 4
        assert s.days[0] == 0 and all(b >= a for a, b in pairwise(s.days))
    again = write_synthetic(tmp_path / "again", config)
    for name in ("3RScan.json", "visits.json", "synthetic_ground_truth.json"):
        assert (root / name).read_bytes() == (again / name).read_bytes()


def test_single_visit_default_writes_no_sequence_fields(tmp_path: Path) -> None:
    root = write_synthetic(tmp_path / "one", SynthConfig(num_scenes=4, seed=1))
    assert not (root / "visits.json").exists()
    assert "habit_spread" not in (root / "synthetic_config.json").read_text()
    assert read_visit_times(root) is None


@pytest.mark.parametrize(
    "kwargs",
    [
        {"visits": -1},
        {"visits": 21},
        {"habit_spread": -0.1},
        {"tidy_factor": 0.5},
        {"visit_interval_days": 0.0},
    ],
)
def test_sequence_knobs_are_validated(kwargs: dict[str, object]) -> None:
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        SynthConfig(**kwargs)  # type: ignore[arg-type]
