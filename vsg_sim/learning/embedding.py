"""Scene graph -> graph tensors: node embeddings, edges within tau, and pair labels.

A scan's scene graph becomes a :class:`torch_geometric.data.Data` with

* ``x`` (N, d_v) float32 node embeddings. The raw node vector is the class one-hot at a chosen
  taxonomy level (``"full"``, ``"nyu40"``, ``"rio27"``, ``"eigen13"``; see
  :meth:`vsg_sim.data.taxonomy.Taxonomy.group_ids`) followed by the 93-bit attribute multi-hot. It is
  used as is (``encoding="binary"``) or projected onto the leading ``dim`` principal components
  (``encoding="pca"``) fitted on the TRAINING scans only (each training scan counted once).
* ``edge_index`` (2, E) int64 and ``edge_attr`` (E, R + 3) float32. Every ordered pair
  ``(j, i)``, ``j != i``, whose centroid distance is at most tau metres is an edge, and so is every
  pair with a semantic relationship (in both directions). PyG convention: ``j = edge_index[0]``
  sends, ``i = edge_index[1]`` receives. ``edge_attr`` = relationship multi-hot of the triples
  ``j --predicate--> i`` (R = 41 bits; bit 0, ``none``, is set when the pair has no relationship)
  followed by three geometry values of the sender relative to the receiver, ``c_j - c_i``:

  - ``edge_frame="invariant"`` (default): ``(horizontal distance, c_j.z - c_i.z, distance)``;
    unchanged by any rotation about the gravity axis and by translation, so the arbitrary yaw of a
    3RScan rescan's frame does not matter;
  - ``edge_frame="scan"``: the raw offset ``c_j - c_i`` in the scan's own frame (what the
    published code does; frame-dependent);
  - ``edge_frame="reference"``: that offset rotated into the scene's reference frame with the
    rescan's 4x4 alignment (``to_reference`` must be given; 3RScan frames are z-up).

* ``y`` and ``mask`` (N, 3) float32, columns ``state, position, instance``
  (:data:`VARIABILITIES`), from :func:`vsg_sim.data.labels.pair_labels`; zeros for unlabelled graphs.
* ``cls`` (N,) int64 class group ids at the chosen level (the class prior looks rates up by it),
  ``class_id`` (N,) int64 the full-taxonomy class ids (for within-class metrics; no model
  input), ``instance_ids`` (N,) int64, ``geom`` (N, 4) float32 rotation-invariant layout values
  (height of the centroid above the lowest object bottom, vertical size, larger and smaller
  horizontal size of the world-axis box, metres), and optionally ``p_true`` (N, 3), the
  generator's true change probabilities on synthetic reference->rescan pairs.

tau is given in metres or as a percentile of the training pair-distance distribution (all ordered
object pairs of every training scan); either way the fitted :class:`EmbeddingSpec` stores it in
metres. Nodes are in one order everywhere: sorted instance ids (the order of
:class:`vsg_sim.data.scene.ObjectSet`).

The config, layout and spec dataclasses live in :mod:`vsg_sim.learning.embedding_spec`; this
module re-exports them, so ``vsg_sim.learning.embedding`` is the one import path.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch_geometric.data import Data

from vsg_sim.data.scene import Scan
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.learning.embedding_spec import (
    EDGE_FRAMES,
    EDGE_GEOMETRY_DIM,
    EDGE_RELATIONS,
    NODE_ENCODINGS,
    NODE_GEOMETRY_DIM,
    TAU_PERCENTILES,
    VARIABILITIES,
    EdgeFrame,
    EdgeRelations,
    EmbeddingConfig,
    EmbeddingError,
    EmbeddingSpec,
    FeatureLayout,
    NodeEncoding,
)

__all__ = [
    "EDGE_FRAMES",
    "EDGE_GEOMETRY_DIM",
    "EDGE_RELATIONS",
    "NODE_ENCODINGS",
    "NODE_GEOMETRY_DIM",
    "NODE_KEYS",
    "TAU_PERCENTILES",
    "VARIABILITIES",
    "EdgeFrame",
    "EdgeRelations",
    "EmbeddingConfig",
    "EmbeddingError",
    "EmbeddingSpec",
    "FeatureLayout",
    "NodeEncoding",
    "build_edges",
    "collate_graphs",
    "embed_nodes",
    "fit_embedding",
    "node_geometry",
    "pair_distances",
    "raw_node_vectors",
    "scan_graph",
    "unique_scans",
    "with_labels",
]


# ---------------------------------------------------------------------------------------------
# Raw vectors and pair distances
# ---------------------------------------------------------------------------------------------
def _check_scan(scan: Scan, num_classes: int, num_attributes: int | None) -> None:
    cls = scan.objects.class_ids
    if len(scan.objects) == 0:
        raise EmbeddingError(f"scan {scan.scan_id}: the scan holds no objects")
    bad = (cls < 0) | (cls >= num_classes)
    if bad.any():
        k = int(np.argmax(bad))
        raise EmbeddingError(
            f"scan {scan.scan_id}: object {int(scan.objects.instance_ids[k])} has class id "
            f"{int(cls[k])}, outside the taxonomy's 0..{num_classes - 1}; was the scan read with "
            "another taxonomy?"
        )
    if num_attributes is not None and scan.objects.attributes.shape[1] != num_attributes:
        raise EmbeddingError(
            f"scan {scan.scan_id}: {scan.objects.attributes.shape[1]} attribute bits, the "
            f"embedding expects {num_attributes}"
        )


def raw_node_vectors(
    scan: Scan, group_ids: NDArray[np.int64], num_groups: int, use_attributes: bool
) -> NDArray[np.float64]:
    """(N, G [+ A]) class-group one-hot [+ attribute multi-hot] of a scan's objects."""
    groups = group_ids[scan.objects.class_ids]
    onehot = np.zeros((len(scan.objects), num_groups), dtype=np.float64)
    onehot[np.arange(len(groups)), groups] = 1.0
    if not use_attributes:
        return onehot
    return np.concatenate([onehot, scan.objects.attributes.astype(np.float64)], axis=1)


def pair_distances(scan: Scan) -> NDArray[np.float64]:
    """Centroid distances of all ordered pairs ``j != i`` of a scan, (N (N - 1),)."""
    c = scan.objects.centroids
    d = np.linalg.norm(c[:, None, :] - c[None, :, :], axis=-1)
    return d[~np.eye(len(c), dtype=bool)]


def unique_scans(scans: Iterable[Scan]) -> list[Scan]:
    """Scans in first-seen order, each scan id once."""
    seen: set[str] = set()
    out = []
    for s in scans:
        if s.scan_id not in seen:
            seen.add(s.scan_id)
            out.append(s)
    return out


@dataclass(frozen=True)
class _Projection:
    """How raw (D,) node vectors become ``x``: ``(raw - mean) @ components`` (PCA), or as is.

    Attributes:
        mean: (D,) float64 mean raw node vector (zeros for binary).
        components: (D, d) float64 orthonormal basis (columns), ``None`` for binary.
        explained_variance_ratio: (d,) float64 share of variance kept per component.
        dim: the projected length (d, or D for binary).
    """

    mean: NDArray[np.float64]
    components: NDArray[np.float64] | None
    explained_variance_ratio: NDArray[np.float64] | None
    dim: int


def _pca(raw: NDArray[np.float64], dim: int, level: str) -> _Projection:
    """The leading ``dim`` principal components of the (M, D) raw node vectors.

    An exact eigen-decomposition of the (D, D) covariance; each component's sign is fixed so
    that its largest-magnitude entry is positive (a deterministic basis). A ``dim`` above D
    keeps all D components and warns.
    """
    raw_dim = raw.shape[1]
    mean = raw.mean(axis=0)
    centred = raw - mean
    cov = _matmul(centred.T, centred) / max(len(raw) - 1, 1)
    evals_t, evecs_t = torch.linalg.eigh(torch.from_numpy(cov))
    evals, evecs = evals_t.numpy(), evecs_t.numpy()
    order = np.argsort(evals)[::-1]
    evals, evecs = np.clip(evals[order], 0.0, None), evecs[:, order]
    d = dim
    if d > raw_dim:
        warnings.warn(
            f"PCA dim {d} exceeds the raw node vector length {raw_dim} at level "
            f"{level!r}; keeping all {raw_dim} components",
            stacklevel=3,  # the caller of fit_embedding
        )
        d = raw_dim
    evecs = evecs[:, :d]
    flip = np.sign(evecs[np.argmax(np.abs(evecs), axis=0), np.arange(d)])
    components = np.ascontiguousarray(evecs * np.where(flip == 0, 1.0, flip))
    total = float(evals.sum())
    evr = evals[:d] / total if total > 0 else np.zeros(d)
    return _Projection(mean, components, evr, d)


def _resolve_tau(config: EmbeddingConfig, scans: Sequence[Scan]) -> float:
    """tau in metres: ``config.tau_m``, or its percentile of the scans' pair distances."""
    if config.tau_m is not None:
        return float(config.tau_m)
    dists = np.concatenate([pair_distances(s) for s in scans])
    if dists.size == 0:
        raise EmbeddingError(
            "tau_percentile needs training scans with at least two objects; give tau_m instead"
        )
    return float(np.percentile(dists, float(config.tau_percentile)))  # type: ignore[arg-type]


def _feature_layout(
    config: EmbeddingConfig, taxonomy: Taxonomy, raw_dim: int, projected_dim: int
) -> FeatureLayout:
    """The layout of the tensors ``config`` makes on ``taxonomy`` (raw vectors of ``raw_dim``
    values, projected to ``projected_dim``)."""
    return FeatureLayout(
        level=config.level,
        num_groups=len(taxonomy.group_names(config.level)),
        num_attributes=taxonomy.num_attributes if config.use_attributes else 0,
        raw_dim=raw_dim,
        encoding=config.encoding,
        node_dim=projected_dim + (NODE_GEOMETRY_DIM if config.node_geometry else 0),
        node_geometry=config.node_geometry,
        num_relationships=taxonomy.num_relationships,
        edge_dim=taxonomy.num_relationships * (2 if config.edge_relations == "both" else 1)
        + EDGE_GEOMETRY_DIM,
        edge_frame=config.edge_frame,
        edge_relations=config.edge_relations,
    )


def fit_embedding(
    train_scans: Sequence[Scan], taxonomy: Taxonomy, config: EmbeddingConfig | None = None
) -> EmbeddingSpec:
    """Fit the PCA basis and resolve tau on TRAINING scans only.

    Each scan id counts once, however many pairs it is the source of. The PCA is an exact
    eigen-decomposition of the (D, D) training covariance; each component's sign is fixed so
    that its largest-magnitude entry is positive, which makes the basis deterministic (there is
    no randomness to seed).

    Args:
        train_scans: the training split's scans (reference and rescans of training scenes).
        taxonomy: the taxonomy the scans' class ids refer to.
        config: embedding options (default :class:`EmbeddingConfig`).
    """
    config = config or EmbeddingConfig()
    scans = unique_scans(train_scans)
    if not scans:
        raise EmbeddingError("fit_embedding needs at least one training scan")
    group_ids = np.asarray(taxonomy.group_ids(config.level), dtype=np.int64)
    num_groups = len(taxonomy.group_names(config.level))
    for s in scans:
        _check_scan(s, taxonomy.num_classes, taxonomy.num_attributes)
    raw = np.concatenate(
        [raw_node_vectors(s, group_ids, num_groups, config.use_attributes) for s in scans]
    )
    raw_dim = raw.shape[1]
    if config.encoding == "pca":
        proj = _pca(raw, config.dim, config.level)
    else:
        proj = _Projection(np.zeros(raw_dim), None, None, raw_dim)
    return EmbeddingSpec(
        config=config,
        taxonomy_digest=taxonomy.digest(),
        group_ids=group_ids,
        mean=proj.mean,
        components=proj.components,
        explained_variance_ratio=proj.explained_variance_ratio,
        tau_m=_resolve_tau(config, scans),
        layout=_feature_layout(config, taxonomy, raw_dim, proj.dim),
    )


# ---------------------------------------------------------------------------------------------
# Graph construction
# ---------------------------------------------------------------------------------------------
def node_geometry(scan: Scan) -> NDArray[np.float64]:
    """(N, 4) layout values invariant to yaw and horizontal translation (module doc)."""
    o = scan.objects
    half = 0.5 * np.einsum("nij,nj->ni", np.abs(o.rotations), o.extents)  # world-axis half sizes
    floor = float((o.centroids[:, 2] - half[:, 2]).min())
    horiz = np.sort(2.0 * half[:, :2], axis=1)[:, ::-1]
    return np.column_stack([o.centroids[:, 2] - floor, 2.0 * half[:, 2], horiz])


def embed_nodes(scan: Scan, spec: EmbeddingSpec) -> NDArray[np.float32]:
    """(N, node_dim) float32 node embeddings of a scan."""
    lay = spec.layout
    raw = raw_node_vectors(scan, spec.group_ids, lay.num_groups, spec.config.use_attributes)
    if spec.components is None:
        x = raw
    else:  # torch, not numpy: OpenBLAS threads fight torch's OpenMP pool (~200x slower here)
        x = _matmul(raw - spec.mean, spec.components)
    if lay.node_geometry:
        x = np.concatenate([x, node_geometry(scan)], axis=1)
    return x.astype(np.float32)


def _matmul(a: np.ndarray, b: np.ndarray) -> NDArray[np.float64]:
    """``a @ b`` in float64 through torch (see :func:`embed_nodes`)."""
    return (
        torch.from_numpy(np.ascontiguousarray(a)) @ torch.from_numpy(np.ascontiguousarray(b))
    ).numpy()


def build_edges(
    scan: Scan,
    tau_m: float,
    num_relationships: int,
    edge_frame: EdgeFrame = "invariant",
    to_reference: np.ndarray | None = None,
    edge_relations: EdgeRelations = "sender",
) -> tuple[NDArray[np.int64], NDArray[np.float32]]:
    """Edges of a scan: pairs within ``tau_m`` metres plus related pairs, both directions.

    Returns:
        edge_index: (2, E) int64, row 0 the sender ``j``, row 1 the receiver ``i``, sorted by
            ``(i, j)``; no self loops.
        edge_attr: (E, R + 3) float32 (R = num_relationships), relationship multi-hot of
            ``j --p--> i`` (bit 0 when none) and the geometry of ``c_j - c_i`` (module doc);
            with ``edge_relations="both"`` (E, 2 R + 3): the multi-hot of ``i --p--> j``
            (bit 0 when none) follows the first.
    """
    o = scan.objects
    n = len(o)
    c = o.centroids
    offset = c[:, None, :] - c[None, :, :]  # [j, i] = c_j - c_i
    dist = np.linalg.norm(offset, axis=-1)
    adj = dist <= tau_m
    rel = scan.relationships
    index = o.index_of()
    rel_bits = np.zeros((n, n, num_relationships), dtype=np.float32)
    if len(rel):
        s = np.array([index[int(v)] for v in rel.subjects], dtype=np.int64)
        t = np.array([index[int(v)] for v in rel.objects], dtype=np.int64)
        p = rel.predicates
        if (p >= num_relationships).any():
            k = int(np.argmax(p >= num_relationships))
            raise EmbeddingError(
                f"scan {scan.scan_id}: relationship {k} has predicate {int(p[k])}, outside "
                f"0..{num_relationships - 1}"
            )
        keep = (s != t) & (p > 0)
        s, t, p = s[keep], t[keep], p[keep]
        rel_bits[s, t, p] = 1.0
        adj[s, t] = True
        adj[t, s] = True
    np.fill_diagonal(adj, False)
    ii, jj = np.nonzero(adj.T)  # sorted by receiver i, then sender j
    bits = rel_bits[jj, ii]
    bits[:, 0] = (bits[:, 1:].sum(axis=1) == 0).astype(np.float32)
    if edge_relations == "both":
        back = rel_bits[ii, jj]
        back[:, 0] = (back[:, 1:].sum(axis=1) == 0).astype(np.float32)
        bits = np.concatenate([bits, back], axis=1)
    off = offset[jj, ii]
    if edge_frame == "invariant":
        geo = np.column_stack([np.linalg.norm(off[:, :2], axis=1), off[:, 2], dist[jj, ii]])
    elif edge_frame == "scan":
        geo = off
    elif edge_frame == "reference":
        if to_reference is None:
            raise EmbeddingError(
                f"scan {scan.scan_id}: edge_frame='reference' needs the scan's alignment to the "
                "reference frame (to_reference); this scan has none (3RScan test rescans do not). "
                "Use edge_frame='invariant'."
            )
        geo = off @ np.asarray(to_reference, dtype=np.float64)[:3, :3].T
    else:  # pragma: no cover - EmbeddingConfig validates
        raise EmbeddingError(f"unknown edge frame {edge_frame!r}")
    edge_index = np.stack([jj, ii]).astype(np.int64)
    edge_attr = np.concatenate([bits, geo.astype(np.float32)], axis=1)
    return edge_index, edge_attr


def scan_graph(
    scan: Scan,
    spec: EmbeddingSpec,
    to_reference: np.ndarray | None = None,
    num_attributes: int | None = None,
) -> Data:
    """The input graph of one scan (unlabelled: ``y`` and ``mask`` are zeros).

    Args:
        scan: the source scan (its objects, in its own frame).
        spec: a fitted embedding.
        to_reference: (4, 4) scan -> reference transform, only for ``edge_frame="reference"``.
        num_attributes: expected attribute bits (checked when given).

    Returns:
        ``Data`` with ``x`` (N, node_dim), ``edge_index`` (2, E), ``edge_attr`` (E, edge_dim),
        ``y``/``mask`` (N, 3), ``cls`` (N,), ``instance_ids`` (N,), ``geom`` (N, 4).
    """
    _check_scan(scan, len(spec.group_ids), num_attributes)
    if (
        spec.config.use_attributes
        and scan.objects.attributes.shape[1] != spec.layout.num_attributes
    ):
        raise EmbeddingError(
            f"scan {scan.scan_id}: {scan.objects.attributes.shape[1]} attribute bits, the "
            f"embedding expects {spec.layout.num_attributes}"
        )
    n = len(scan.objects)
    edge_index, edge_attr = build_edges(
        scan,
        spec.tau_m,
        spec.layout.num_relationships,
        spec.config.edge_frame,
        to_reference,
        spec.config.edge_relations,
    )
    return Data(
        x=torch.from_numpy(embed_nodes(scan, spec)),
        edge_index=torch.from_numpy(edge_index),
        edge_attr=torch.from_numpy(edge_attr),
        y=torch.zeros(n, 3),
        mask=torch.zeros(n, 3),
        cls=torch.from_numpy(spec.group_ids[scan.objects.class_ids].copy()),
        class_id=torch.from_numpy(scan.objects.class_ids.astype(np.int64)),
        instance_ids=torch.from_numpy(scan.objects.instance_ids.copy()),
        geom=torch.from_numpy(node_geometry(scan).astype(np.float32)),
        num_nodes=n,
    )


def with_labels(
    graph: Data,
    y: np.ndarray,
    mask: np.ndarray,
    p_true: np.ndarray | None = None,
    **extra: Any,
) -> Data:
    """A shallow copy of ``graph`` with (N, 3) labels, masks and optional true probabilities.

    The node tensors are shared with ``graph`` (no copy), so many pairs with the same source
    scan cost the memory of one graph.
    """
    n = int(graph.num_nodes)
    y_t = torch.as_tensor(np.asarray(y, dtype=np.float32))
    m_t = torch.as_tensor(np.asarray(mask, dtype=np.float32))
    if y_t.shape != (n, 3) or m_t.shape != (n, 3):
        raise EmbeddingError(
            f"labels have shapes {tuple(y_t.shape)} / {tuple(m_t.shape)}, expected ({n}, 3)"
        )
    out = Data(**{k: v for k, v in graph.items()})
    out.y, out.mask = y_t, m_t
    if p_true is not None:
        p = torch.as_tensor(np.asarray(p_true, dtype=np.float32))
        if p.shape != (n, 3):
            raise EmbeddingError(f"p_true has shape {tuple(p.shape)}, expected ({n}, 3)")
        out.p_true = p
    for k, v in extra.items():
        out[k] = v
    return out


#: Node-level tensors concatenated by :func:`collate_graphs` (``p_true`` when every graph has it).
NODE_KEYS: tuple[str, ...] = ("x", "y", "mask", "cls", "class_id", "instance_ids", "geom")


def collate_graphs(graphs: Sequence[Data]) -> Data:
    """Batch graphs into one disconnected graph, like ``Batch.from_data_list`` but ~3x faster.

    Returns a ``Data`` with the node tensors of :data:`NODE_KEYS` (and ``p_true`` if every
    graph has it) concatenated, ``edge_index`` offset per graph, ``edge_attr`` concatenated,
    ``batch`` (N,) graph index per node, ``ptr`` (B + 1,) node offsets and ``num_graphs``.
    """
    if not graphs:
        raise EmbeddingError("collate_graphs needs at least one graph")
    counts = torch.tensor([int(g.num_nodes) for g in graphs], dtype=torch.long)
    ptr = torch.zeros(len(graphs) + 1, dtype=torch.long)
    ptr[1:] = torch.cumsum(counts, 0)
    keys = [k for k in NODE_KEYS if k in graphs[0]]
    if all("p_true" in g for g in graphs):
        keys.append("p_true")
    out = {k: torch.cat([g[k] for g in graphs]) for k in keys}
    out["edge_index"] = torch.cat([g.edge_index + ptr[i] for i, g in enumerate(graphs)], dim=1)
    out["edge_attr"] = torch.cat([g.edge_attr for g in graphs])
    out["batch"] = torch.repeat_interleave(torch.arange(len(graphs)), counts)
    return Data(**out, ptr=ptr, num_nodes=int(ptr[-1]), num_graphs=len(graphs))
