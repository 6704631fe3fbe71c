"""Packing the set policy's batches: only the objects it must see, in groups of similar size.

:class:`~vsg_sim.rl.set_policy.SetPointerNetwork` attends from every row to the objects
still open (valid, unvisited) and to itself, and pools over the open ones; so the logits of
the open objects and the value depend on the open rows only, and a row's logit on the open
rows and itself. A training batch padded to its largest scene (``M`` up to 70 in the
default set, median 21 open) spends most of its work on rows whose logits are masked
anyway. :func:`pack` keeps the rows a caller needs (the allowed actions and the open
objects, in their order), moves them to the front, and splits the batch into groups of
similar counts (:func:`split_by_count`), each padded only to its own largest count; running the
network on each group gives the same logits for the kept rows and the same value as on the
full rows (``tests/rl/test_set_batching.py``).

Shapes: ``K`` batch rows, ``M`` object rows of the env, ``F`` columns per object,
``C`` a group's padded count.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vsg_sim.rl.policy import VISITED

#: The logit of a masked action (probability exactly 0 after the softmax in float32).
MASKED = -1e9


@dataclass(frozen=True)
class Group:
    """Rows of a batch with their kept objects at the front.

    Attributes:
        rows: (K_g,) the batch rows of this group.
        obs: (K_g, C * F + 1) float32 flat observations of the kept objects (zero rows: pad).
        dist: (K_g, C, C) float32 distances between the kept objects' viewpoints (0: pad).
        index: (K_g, C) int64 each kept object's row in the env's observation (0 at a pad).
        kept: (K_g, C) bool, False at a pad.
        allowed: (K_g, C) bool, the allowed actions among the kept objects.
    """

    rows: NDArray[np.int64]
    obs: NDArray[np.float32]
    dist: NDArray[np.float32]
    index: NDArray[np.int64]
    kept: NDArray[np.bool_]
    allowed: NDArray[np.bool_]

    def positions(self, actions: NDArray[np.int64]) -> NDArray[np.int64]:
        """(K_g,) each row's action (an env object row, allowed) as a column of this group."""
        hit = self.kept & (self.index == actions[self.rows][:, None])
        return np.argmax(hit, axis=1)


def kept_objects(obs: NDArray[np.float32], mask: NDArray[np.bool_], f: int) -> NDArray[np.bool_]:
    """(K, M) the rows the network must see: the allowed actions and the open objects."""
    m = mask.shape[1]
    x = obs[:, : m * f].reshape(len(obs), m, f)
    return mask | ((x[..., 0] > 0.5) & (x[..., VISITED] < 0.5))


def split_by_count(counts: NDArray[np.int64], overhead: float) -> list[NDArray[np.int64]]:
    """Rows grouped by kept count, each group padded to its largest count: the contiguous
    ranges of the sorted counts that minimise ``sum(overhead + rows * padded_count)``
    (a forward pass costs about ``overhead`` object rows of work on top of its rows; exact
    dynamic programming over the distinct counts). (K,) -> lists of row indices."""
    order = np.argsort(counts, kind="stable")
    values, sizes = np.unique(counts[order], return_counts=True)
    cum = np.concatenate([[0], np.cumsum(sizes)])
    best = np.full(len(values) + 1, np.inf)
    best[0] = 0.0
    cut = np.zeros(len(values) + 1, np.int64)
    for j in range(1, len(values) + 1):  # groups ending at the j-th distinct count
        cost = best[:j] + overhead + (cum[j] - cum[:j]) * max(int(values[j - 1]), 1)
        cut[j] = int(np.argmin(cost))
        best[j] = cost[cut[j]]
    bounds, j = [], len(values)
    while j > 0:
        bounds.append((cum[cut[j]], cum[j]))
        j = int(cut[j])
    return [order[a:b] for a, b in reversed(bounds)]


def pack(
    obs: NDArray[np.float32],
    mask: NDArray[np.bool_],
    matrices: NDArray[np.float32],
    which: NDArray[np.int64],
    f: int,
    overhead: float = 512.0,
) -> list[Group]:
    """Split a batch into groups of similar kept counts (:func:`split_by_count`).

    Args:
        obs: (K, M * F + 1) flat observations.
        mask: (K, M) allowed actions.
        matrices: (E, M, M) distance matrices between viewpoints.
        which: (K,) each row's matrix in ``matrices``.
        f: ``F``.
        overhead: a forward pass's fixed cost in object rows (speed only).
    """
    k, m = mask.shape
    keep = kept_objects(obs, mask, f)
    counts = keep.sum(1)
    # each row's kept objects first, in their order (a stable sort of "not kept")
    front = np.argsort(~keep, axis=1, kind="stable")
    x = obs[:, : m * f].reshape(k, m, f)
    groups = []
    for rows in split_by_count(counts, overhead):
        c = max(1, int(counts[rows].max()))
        kept = np.arange(c)[None, :] < counts[rows, None]
        index = np.where(kept, front[rows, :c], 0)
        xs = np.take_along_axis(x[rows], index[..., None], axis=1)
        xs[~kept] = 0.0
        flat = np.concatenate([xs.reshape(len(rows), c * f), obs[rows, -1:]], axis=1)
        mat = which[rows][:, None, None]
        dist = matrices[mat, index[:, :, None], index[:, None, :]]
        dist[~(kept[:, :, None] & kept[:, None, :])] = 0.0
        allowed = np.take_along_axis(mask[rows], index, axis=1) & kept
        groups.append(Group(rows, flat.astype(np.float32), dist, index, kept, allowed))
    return groups


def group_logits(net: Any, group: Group) -> tuple[Any, Any]:
    """The network on one group: logits (K_g, C) with :data:`MASKED` at the actions not
    allowed (pads included), value (K_g,)."""
    import torch as th

    logits, value = net(th.from_numpy(group.obs), th.from_numpy(group.dist))
    return logits.masked_fill(~th.from_numpy(group.allowed), MASKED), value


__all__ = ["MASKED", "Group", "group_logits", "kept_objects", "pack", "split_by_count"]
