"""Source graphs with their stacked labels: what the grouped training loop steps over.

Pairs with the same source scan share one input graph, so the loop of
:func:`vsg_sim.learning.training.fit_graphs` runs the model once per :class:`Group` and scores
every pair's labels (one row block per member) against its output.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torch import Tensor
from torch_geometric.data import Data

from vsg_sim.learning.dataset import TrainingError


@dataclass(frozen=True)
class Group:
    """The pairs that share one source graph: the graph once, their labels stacked.

    ``rows`` (T * N,) maps every stacked label row to its node of ``graph``; ``pairs`` is the
    number of scan pairs the members stand for (a graph's ``pair_weight``, default 1: the
    futures of one pair share it).
    """

    graph: Data
    members: tuple[int, ...]
    y: Tensor
    mask: Tensor
    rows: Tensor
    positives: float
    pairs: float


def group_graphs(graphs: Sequence[Data], groups: Sequence[int] | None) -> list[Group]:
    """One :class:`Group` per group id of ``groups`` (default: one per graph), in the order
    of first appearance; a group's graphs must have the same number of nodes."""
    if groups is None:
        groups = list(range(len(graphs)))
    if len(groups) != len(graphs):
        raise TrainingError(f"{len(groups)} group ids for {len(graphs)} graphs")
    members: dict[int, list[int]] = {}
    for i, gid in enumerate(groups):
        members.setdefault(int(gid), []).append(i)
    out = []
    for idx in members.values():
        first = graphs[idx[0]]
        n = int(first.num_nodes)
        for i in idx[1:]:
            if int(graphs[i].num_nodes) != n:
                raise TrainingError("graphs of one group must share their source graph")
        y = torch.cat([graphs[i].y for i in idx])
        mask = torch.cat([graphs[i].mask for i in idx])
        out.append(
            Group(
                graph=first,
                members=tuple(idx),
                y=y,
                mask=mask,
                rows=torch.arange(n).repeat(len(idx)),
                positives=float((y * mask).sum()),
                pairs=float(sum(float(graphs[i].get("pair_weight", 1.0)) for i in idx)),
            )
        )
    return out
