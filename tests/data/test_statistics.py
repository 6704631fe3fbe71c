"""The one per-class change-rate estimate: ``class_change_counts`` + ``smoothed_class_rates``."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from vsg_sim.data.statistics import class_change_counts, smoothed_class_rates


def _entries() -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    cls = np.array([0, 0, 1, 2])
    y = np.array([[1, 0, 0], [0, 0, 1], [1, 1, 0], [0, 0, 0]], dtype=bool)
    mask = np.array([[1, 1, 1], [0, 1, 1], [1, 1, 1], [1, 1, 0]], dtype=bool)
    return [(cls, y, mask), (cls[:2], y[:2], mask[:2])]


def test_counts_add_changes_among_labelled_objects_per_class() -> None:
    k, n = class_change_counts(_entries(), num_classes=4)
    assert k.shape == n.shape == (4, 3) and k.dtype == np.float64
    np.testing.assert_array_equal(k[0], [2, 0, 2])  # the masked-out state change of row 1 drops
    np.testing.assert_array_equal(n[0], [2, 4, 4])
    np.testing.assert_array_equal(k[1], [1, 1, 0])
    np.testing.assert_array_equal(n[2], [1, 1, 0])
    np.testing.assert_array_equal(n[3], [0, 0, 0])


def test_rates_follow_the_formula() -> None:
    k, n = class_change_counts(_entries(), num_classes=4)
    alpha = 2.0
    rates = smoothed_class_rates(k, n, alpha)
    overall = k.sum(0) / np.maximum(n.sum(0), 1)
    np.testing.assert_allclose(rates, (k + alpha * overall) / (n + alpha))
    np.testing.assert_allclose(rates[3], overall)  # a class never seen gets the overall rate
    assert rates[0, 0] == pytest.approx((2 + alpha * 3 / 4) / (2 + alpha))  # 3 of 4 overall


def test_weighted_masks_and_nothing_labelled() -> None:
    cls = np.array([0, 1])
    y = np.ones((2, 3))
    k, n = class_change_counts([(cls, y, np.full((2, 3), 0.25))], num_classes=2)
    np.testing.assert_allclose(k, 0.25)
    np.testing.assert_allclose(n, 0.25)
    assert not smoothed_class_rates(np.zeros((3, 3)), np.zeros((3, 3))).any()


def test_torch_and_numpy_give_the_same_rates() -> None:
    """The class_prior model computes on float32 tensors, the planner's prior on float64 arrays."""
    k, n = class_change_counts(_entries(), num_classes=4, dtype=np.float32)
    t = smoothed_class_rates(torch.from_numpy(k), torch.from_numpy(n), 0.5)
    assert isinstance(t, torch.Tensor) and t.dtype == torch.float32
    np.testing.assert_allclose(
        t.numpy(), smoothed_class_rates(k.astype(np.float64), n, 0.5), rtol=1e-6
    )
