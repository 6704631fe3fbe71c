"""SampledOutcomes: further outcomes of the same rescans from the same change process."""

from __future__ import annotations

import numpy as np
import pytest

from vsg_sim.synth import GeneratorTruth, SynthConfig, SynthError, generate, sample_outcomes

CONFIG = SynthConfig(num_scenes=24, seed=7)


@pytest.fixture(scope="module")
def truth() -> GeneratorTruth:
    return generate(CONFIG)[1]


def test_futures_follow_the_true_probabilities(truth: GeneratorTruth) -> None:
    fut = sample_outcomes(CONFIG, 300, seed=1)
    assert len(fut) == len(truth)
    z = []
    for t in truth:
        pf = fut.pair(t.reference_id, t.rescan_id)
        np.testing.assert_array_equal(pf.instance_ids, t.instance_ids)
        np.testing.assert_array_equal(pf.has_state, t.has_state)
        y, mask = pf.labels()
        assert not (y & ~mask).any() and mask[:, :, 2].all()
        # removed objects have no state or position label; impossible events never happen
        assert not (mask[:, :, 1] & pf.outcomes[:, :, 2]).any()
        assert not (pf.outcomes & (t.probabilities == 0)[None]).any()
        n = mask.sum(0)
        rate = y.sum(0) / np.maximum(n, 1)
        ok = n > 100
        se = np.sqrt(np.maximum(t.probabilities * (1 - t.probabilities), 1e-3) / np.maximum(n, 1))
        z.append(((rate - t.probabilities) / se)[ok])
    zz = np.concatenate(z)
    assert abs(zz.mean()) < 0.1 and zz.std() < 1.3 and len(zz) > 1000


def test_futures_are_seeded_and_prefix_stable() -> None:
    a = sample_outcomes(CONFIG, 3, seed=0)
    b = sample_outcomes(CONFIG, 5, seed=0)
    c = sample_outcomes(CONFIG, 3, seed=1)
    some = list(a.pairs)[:5]
    for key in some:
        np.testing.assert_array_equal(a.pairs[key].outcomes, b.pairs[key].outcomes[:3])
    assert any(not np.array_equal(a.pairs[k].outcomes, c.pairs[k].outcomes) for k in some)
    only = sample_outcomes(CONFIG, 2, seed=0, scenes=[some[0][0]])
    assert {k[0] for k in only.pairs} == {some[0][0]}
    np.testing.assert_array_equal(only.pairs[some[0]].outcomes, a.pairs[some[0]].outcomes[:2])


def test_bad_requests_raise() -> None:
    with pytest.raises(SynthError, match="count"):
        sample_outcomes(CONFIG, -1)
    with pytest.raises(SynthError, match="not in this generator config"):
        sample_outcomes(CONFIG, 1, scenes=["nope"])
    with pytest.raises(KeyError, match="no futures"):
        sample_outcomes(CONFIG, 0, scenes=[]).pair("a", "b")
