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
"""

from __future__ import annotations

import hashlib
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np
import torch
from numpy.typing import NDArray
from torch_geometric.data import Data

from vsg_sim.data.scene import Scan
from vsg_sim.data.taxonomy import GROUP_LEVELS, GroupLevel, Taxonomy, suggest

NodeEncoding = Literal["binary", "pca"]
EdgeFrame = Literal["invariant", "scan", "reference"]
NODE_ENCODINGS: tuple[NodeEncoding, ...] = ("binary", "pca")
EDGE_FRAMES: tuple[EdgeFrame, ...] = ("invariant", "scan", "reference")
EdgeRelations = Literal["sender", "both"]
EDGE_RELATIONS: tuple[EdgeRelations, ...] = ("sender", "both")
#: The paper's tau ablation points (percentiles of training pair distances).
TAU_PERCENTILES: tuple[float, ...] = (0.0, 25.0, 50.0, 75.0, 100.0)
#: Label columns of ``y`` / ``mask`` / predictions, in order.
VARIABILITIES: tuple[str, ...] = ("state", "position", "instance")
#: Number of geometry values appended to each edge vector.
EDGE_GEOMETRY_DIM = 3
#: Number of layout values in ``Data.geom``.
NODE_GEOMETRY_DIM = 4


class EmbeddingError(ValueError):
    """A scan cannot be embedded with a spec, or a spec/config is invalid."""


@dataclass(frozen=True)
class EmbeddingConfig:
    """How scene graphs become tensors (the unfitted part of an :class:`EmbeddingSpec`).

    Attributes:
        level: taxonomy level of the class one-hot.
        encoding: ``"binary"`` (default: the raw vector, which beat PCA 120 and PCA 48 on the
            synthetic validation split) or ``"pca"`` (projection fitted on training scans).
        dim: number of principal components for ``encoding="pca"`` (120 and 48 in the paper).
            If it exceeds the raw vector length the fit keeps all components and warns.
        tau_m: edge distance threshold in metres; exactly one of ``tau_m`` and
            ``tau_percentile`` is set.
        tau_percentile: percentile (0-100) of the training pair-distance distribution.
        edge_frame: how the sender's relative position enters the edge vector (module doc).
        use_attributes: append the attribute multi-hot to the class one-hot.
        node_geometry: append ``geom`` (4 layout values) to ``x`` after the projection.
        edge_relations: ``"sender"`` (the paper): the edge ``j -> i`` carries the predicates of
            ``j --p--> i`` only; ``"both"`` appends a second multi-hot with the predicates of
            ``i --p--> j``, so an object also hears what IT is standing on / inside of / attached
            to (with ``"sender"`` those triples only reach the support).
    """

    level: GroupLevel = "full"
    encoding: NodeEncoding = "binary"
    dim: int = 120
    tau_m: float | None = None
    tau_percentile: float | None = 75.0
    edge_frame: EdgeFrame = "invariant"
    use_attributes: bool = True
    node_geometry: bool = False
    edge_relations: EdgeRelations = "sender"

    def __post_init__(self) -> None:
        if self.level not in GROUP_LEVELS:
            raise EmbeddingError(suggest(str(self.level), list(GROUP_LEVELS), "taxonomy level"))
        if self.encoding not in NODE_ENCODINGS:
            raise EmbeddingError(suggest(str(self.encoding), list(NODE_ENCODINGS), "encoding"))
        if self.edge_frame not in EDGE_FRAMES:
            raise EmbeddingError(suggest(str(self.edge_frame), list(EDGE_FRAMES), "edge frame"))
        if self.edge_relations not in EDGE_RELATIONS:
            raise EmbeddingError(
                suggest(str(self.edge_relations), list(EDGE_RELATIONS), "edge relations")
            )
        if isinstance(self.dim, bool) or not isinstance(self.dim, int) or self.dim < 1:
            raise EmbeddingError(f"dim must be a positive integer, got {self.dim!r}")
        if (self.tau_m is None) == (self.tau_percentile is None):
            raise EmbeddingError(
                "give exactly one of tau_m (metres) and tau_percentile (0-100), got "
                f"tau_m={self.tau_m!r}, tau_percentile={self.tau_percentile!r}"
            )
        if self.tau_m is not None and not (np.isfinite(self.tau_m) and self.tau_m >= 0):
            raise EmbeddingError(f"tau_m must be a finite distance >= 0 m, got {self.tau_m!r}")
        if self.tau_percentile is not None and not 0.0 <= self.tau_percentile <= 100.0:
            raise EmbeddingError(
                f"tau_percentile must lie in [0, 100], got {self.tau_percentile!r}"
            )


@dataclass(frozen=True)
class FeatureLayout:
    """What the model's input tensors mean; a checkpoint refuses to load against another one.

    Attributes:
        level: taxonomy level of the class one-hot; ``num_groups`` its size.
        num_attributes: attribute bits in the raw node vector (0 if attributes are off).
        raw_dim: raw node vector length (``num_groups + num_attributes``).
        encoding: ``"pca"`` or ``"binary"``; ``node_dim`` the length of ``x``.
        node_geometry: whether ``x`` ends with the 4 layout values.
        num_relationships: relationship bits of the edge vector; ``edge_dim`` its length.
        edge_frame: the geometry part of the edge vector.
        edge_relations: ``"sender"`` or ``"both"`` (:class:`EmbeddingConfig`).
    """

    level: str
    num_groups: int
    num_attributes: int
    raw_dim: int
    encoding: str
    node_dim: int
    node_geometry: bool
    num_relationships: int
    edge_dim: int
    edge_frame: str
    edge_relations: str = "sender"  # default: layouts saved before the option existed

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict[str, Any]) -> FeatureLayout:
        return FeatureLayout(**d)

    def differences(self, other: FeatureLayout) -> list[str]:
        """Human-readable ``field: mine != other`` lines (empty when equal)."""
        a, b = self.to_dict(), other.to_dict()
        return [f"{k}: {a[k]!r} != {b[k]!r}" for k in a if a[k] != b[k]]


@dataclass(frozen=True)
class EmbeddingSpec:
    """A fitted embedding: config, taxonomy digest, class grouping, PCA basis and tau in metres.

    Attributes:
        config: the :class:`EmbeddingConfig` it was fitted with.
        taxonomy_digest: :meth:`Taxonomy.digest` of the taxonomy the class ids refer to.
        group_ids: (C,) int64 group index of every class of the taxonomy.
        mean: (D,) float64 mean raw node vector of the training scans (zeros for binary).
        components: (D, d) float64 orthonormal PCA basis (columns), or ``None`` for binary.
        explained_variance_ratio: (d,) float64 share of training variance kept per component.
        tau_m: the edge distance threshold in metres.
        layout: the resulting :class:`FeatureLayout`.
    """

    config: EmbeddingConfig
    taxonomy_digest: str
    group_ids: NDArray[np.int64]
    mean: NDArray[np.float64]
    components: NDArray[np.float64] | None
    explained_variance_ratio: NDArray[np.float64] | None
    tau_m: float
    layout: FeatureLayout

    @property
    def node_dim(self) -> int:
        return self.layout.node_dim

    @property
    def edge_dim(self) -> int:
        return self.layout.edge_dim

    @property
    def num_groups(self) -> int:
        return self.layout.num_groups

    def digest(self) -> str:
        """SHA-256 over the layout, tau and the basis (identifies a fitted embedding)."""
        h = hashlib.sha256(repr(sorted(self.layout.to_dict().items())).encode())
        h.update(self.taxonomy_digest.encode())
        h.update(np.float64(self.tau_m).tobytes())
        h.update(np.ascontiguousarray(self.mean).tobytes())
        if self.components is not None:
            h.update(np.ascontiguousarray(self.components).tobytes())
        return h.hexdigest()

    # -- (de)serialisation: plain types and tensors only, so torch.load(weights_only=True) works
    def to_dict(self) -> dict[str, Any]:
        def t(a: np.ndarray | None) -> torch.Tensor | None:
            return None if a is None else torch.from_numpy(np.array(a))

        return {
            "config": asdict(self.config),
            "taxonomy_digest": self.taxonomy_digest,
            "group_ids": t(self.group_ids),
            "mean": t(self.mean),
            "components": t(self.components),
            "explained_variance_ratio": t(self.explained_variance_ratio),
            "tau_m": float(self.tau_m),
            "layout": self.layout.to_dict(),
        }

    @staticmethod
    def from_dict(d: dict[str, Any]) -> EmbeddingSpec:
        def a(x: torch.Tensor | None) -> Any:
            return None if x is None else x.numpy().copy()

        try:
            return EmbeddingSpec(
                config=EmbeddingConfig(**d["config"]),
                taxonomy_digest=str(d["taxonomy_digest"]),
                group_ids=a(d["group_ids"]),
                mean=a(d["mean"]),
                components=a(d["components"]),
                explained_variance_ratio=a(d["explained_variance_ratio"]),
                tau_m=float(d["tau_m"]),
                layout=FeatureLayout.from_dict(d["layout"]),
            )
        except (KeyError, TypeError, AttributeError) as exc:
            raise EmbeddingError(f"malformed embedding spec ({exc!r})") from exc

    def check_taxonomy(self, taxonomy: Taxonomy) -> None:
        """Raise :class:`EmbeddingError` if ``taxonomy`` is not the one the spec was fitted on."""
        if taxonomy.digest() != self.taxonomy_digest:
            raise EmbeddingError(
                "the embedding was fitted on taxonomy "
                f"{self.taxonomy_digest[:12]}, but the data uses taxonomy {taxonomy.digest()[:12]} "
                f"({taxonomy.num_classes} classes); class ids would mean different things. "
                "Retrain on this data or load the data with the checkpoint's taxonomy."
            )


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
    num_attr = taxonomy.num_attributes if config.use_attributes else 0
    for s in scans:
        _check_scan(s, taxonomy.num_classes, taxonomy.num_attributes)
    raw = np.concatenate(
        [raw_node_vectors(s, group_ids, num_groups, config.use_attributes) for s in scans]
    )
    raw_dim = raw.shape[1]
    components: NDArray[np.float64] | None = None
    evr: NDArray[np.float64] | None = None
    if config.encoding == "pca":
        mean = raw.mean(axis=0)
        centred = raw - mean
        cov = _matmul(centred.T, centred) / max(len(raw) - 1, 1)
        evals_t, evecs_t = torch.linalg.eigh(torch.from_numpy(cov))
        evals, evecs = evals_t.numpy(), evecs_t.numpy()
        order = np.argsort(evals)[::-1]
        evals, evecs = np.clip(evals[order], 0.0, None), evecs[:, order]
        d = config.dim
        if d > raw_dim:
            warnings.warn(
                f"PCA dim {d} exceeds the raw node vector length {raw_dim} at level "
                f"{config.level!r}; keeping all {raw_dim} components",
                stacklevel=2,
            )
            d = raw_dim
        evecs = evecs[:, :d]
        flip = np.sign(evecs[np.argmax(np.abs(evecs), axis=0), np.arange(d)])
        components = np.ascontiguousarray(evecs * np.where(flip == 0, 1.0, flip))
        total = float(evals.sum())
        evr = evals[:d] / total if total > 0 else np.zeros(d)
        node_dim = d
    else:
        mean = np.zeros(raw_dim)
        node_dim = raw_dim
    if config.tau_m is not None:
        tau = float(config.tau_m)
    else:
        dists = np.concatenate([pair_distances(s) for s in scans])
        if dists.size == 0:
            raise EmbeddingError(
                "tau_percentile needs training scans with at least two objects; give tau_m instead"
            )
        tau = float(np.percentile(dists, float(config.tau_percentile)))  # type: ignore[arg-type]
    layout = FeatureLayout(
        level=config.level,
        num_groups=num_groups,
        num_attributes=num_attr,
        raw_dim=raw_dim,
        encoding=config.encoding,
        node_dim=node_dim + (NODE_GEOMETRY_DIM if config.node_geometry else 0),
        node_geometry=config.node_geometry,
        num_relationships=taxonomy.num_relationships,
        edge_dim=taxonomy.num_relationships * (2 if config.edge_relations == "both" else 1)
        + EDGE_GEOMETRY_DIM,
        edge_frame=config.edge_frame,
        edge_relations=config.edge_relations,
    )
    return EmbeddingSpec(
        config=config,
        taxonomy_digest=taxonomy.digest(),
        group_ids=group_ids,
        mean=mean,
        components=components,
        explained_variance_ratio=evr,
        tau_m=tau,
        layout=layout,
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
