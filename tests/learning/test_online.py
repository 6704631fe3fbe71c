"""Tests of the online VSG and the long-term visit inputs (vsg_sim.learning.online, .long_term)."""

from __future__ import annotations

import numpy as np
import pytest

from vsg_sim.data.scene import Dataset
from vsg_sim.data.visits import visit_sequences
from vsg_sim.learning.long_term import (
    fit_strengths,
    pooled_rate,
    replay_beliefs,
    visit_inputs,
)
from vsg_sim.learning.online import (
    DEFAULT_STRENGTHS,
    ObjectRecord,
    Strengths,
    fit_strength,
    posterior_mean,
)
from vsg_sim.synth import GeneratorTruth, SynthConfig, generate


def test_posterior_mean_is_the_beta_bernoulli_update() -> None:
    prior = np.array([[0.2, 0.5, 0.1]])
    n = np.array([[4.0, 0.0, 2.0]])
    s = np.array([[3.0, 0.0, 0.0]])
    out = posterior_mean(prior, n, s, (2.0, 1.0, 8.0))
    np.testing.assert_allclose(out, [[(0.4 + 3) / 6, 0.5, 0.8 / 10]])


def test_record_counts_only_defined_labels_and_keeps_unseen_objects() -> None:
    record = ObjectRecord()
    ids = np.array([3, 7])
    y = np.array([[True, True, False], [False, True, False]])
    mask = np.array([[False, True, True], [True, True, True]])
    record.record(ids, y, mask, day=2.0)
    record.record(ids[:1], y[:1], mask[:1], day=5.0)
    n, s = record.counts(np.array([3, 7, 9]))
    np.testing.assert_array_equal(n, [[0, 2, 2], [1, 1, 1], [0, 0, 0]])
    np.testing.assert_array_equal(s, [[0, 2, 0], [0, 1, 0], [0, 0, 0]])
    np.testing.assert_array_equal(record.since_observed(np.array([3, 7, 9]), 6.0), [1, 4, np.inf])


def test_fit_strength_finds_the_weight_that_generated_the_data() -> None:
    """Outcomes drawn from p_i ~ Beta(k m, k (1 - m)): the likelihood of the next outcome
    given earlier ones peaks near the true prior strength k."""
    rng = np.random.default_rng(0)
    rows, k_true, m = 20000, 4.0, 0.2
    p = rng.beta(k_true * m, k_true * (1 - m), rows)
    history = rng.binomial(3, p).astype(float)
    nxt = rng.random(rows) < p
    prior = np.full((rows, 3), m)
    n = np.tile(np.array([[3.0, 3.0, 3.0]]), (rows, 1))
    s = np.repeat(history[:, None], 3, axis=1)
    y = np.repeat(nxt[:, None], 3, axis=1)
    fitted = fit_strength(prior, n, s, y, np.ones_like(y))
    assert all(2.0 <= k <= 8.0 for k in fitted), fitted


@pytest.fixture(scope="module")
def sequences() -> tuple[Dataset, GeneratorTruth]:
    return generate(SynthConfig(num_scenes=24, seed=7, visits=4, splits=(12, 6, 6)))


def _class_rate_predict(ds: Dataset):  # type: ignore[no-untyped-def]
    """A model without context: every object gets 0.1 (a stand-in for DeltaVSG that keeps
    the test fast; the belief's arithmetic does not depend on where the prior comes from)."""

    def predict(scan_id: str) -> tuple[np.ndarray, np.ndarray]:
        scan = ds.scene_of_scan(scan_id).scan(scan_id)
        ids = scan.objects.instance_ids
        return ids, np.full((len(ids), 3), 0.1)

    return predict


def test_online_belief_learns_from_observations(sequences) -> None:  # type: ignore[no-untyped-def]
    """With full observation the online belief predicts later visits better than its prior
    (log-likelihood of the realised position labels), and visit 1 equals the prior."""
    ds, truth = sequences
    seqs = [s for s in visit_sequences(ds) if s.split == "test"]
    inputs = visit_inputs(ds, seqs, _class_rate_predict(ds), truth)
    strengths = Strengths(
        online=(4.0, 2.0, 64.0), history=(4.0, 2.0, 64.0), base_rate=(0.2, 0.1, 0.02)
    )
    beliefs = replay_beliefs(inputs, strengths)
    for seq_inputs, seq_beliefs in zip(inputs, beliefs, strict=True):
        np.testing.assert_allclose(seq_beliefs[0]["online"], seq_inputs[0].latest)

    def loglik(name: str, t: int) -> float:
        total = 0.0
        for seq_inputs, seq_beliefs in zip(inputs, beliefs, strict=True):
            v, b = seq_inputs[t], seq_beliefs[t][name]
            m = v.mask[:, 1]
            q = np.clip(b[m, 1], 1e-6, 1 - 1e-6)
            y = v.y[m, 1]
            total += float(np.sum(y * np.log(q) + (~y) * np.log1p(-q)))
        return total

    assert loglik("online", 3) > loglik("static", 3)


def test_strengths_are_fitted_on_validation_and_the_rate_on_training(sequences) -> None:  # type: ignore[no-untyped-def]
    ds, truth = sequences
    by = {sp: [s for s in visit_sequences(ds) if s.split == sp] for sp in ("train", "validation")}
    rate = pooled_rate(ds, by["train"])
    assert 0 < rate[1] < 0.3 and 0 < rate[0] < 0.5
    val = visit_inputs(ds, by["validation"], _class_rate_predict(ds), truth)
    fitted = fit_strengths(val, rate)
    assert fitted.base_rate == rate
    assert all(k > 0 for k in (*fitted.online, *fitted.history))
    assert fitted.to_json()["selected_on"] == "validation"


def test_default_strengths_are_a_fit_of_the_default_set() -> None:
    """DEFAULT_STRENGTHS are what the validation fit of the default multi-visit set gives
    with the shipped checkpoint (the long-term benchmark prints the same figures)."""
    from vsg_sim.learning.prediction import Predictor

    ds, truth = generate(SynthConfig(visits=5))
    predictor = Predictor.from_checkpoint()

    def predict(scan_id: str) -> tuple[np.ndarray, np.ndarray]:
        vsg = predictor.predict(ds.scene_of_scan(scan_id).scan(scan_id))
        return vsg.instance_ids, vsg.probabilities

    seqs = visit_sequences(ds)
    rate = pooled_rate(ds, [s for s in seqs if s.split == "train"])
    val = visit_inputs(ds, [s for s in seqs if s.split == "validation"], predict, truth)
    fitted = fit_strengths(val, rate)
    np.testing.assert_allclose(fitted.online, DEFAULT_STRENGTHS.online, rtol=1e-3)
    np.testing.assert_allclose(fitted.history, DEFAULT_STRENGTHS.history, rtol=1e-3)
    np.testing.assert_allclose(fitted.base_rate, DEFAULT_STRENGTHS.base_rate, atol=1e-4)
