"""What a fitted embedding is: its options, the meaning of its tensors, its fitted state.

:class:`EmbeddingConfig` says how scene graphs become tensors (the unfitted part),
:class:`FeatureLayout` what the model's input tensors mean (a checkpoint refuses to load
against another one), :class:`EmbeddingSpec` the fitted embedding a checkpoint carries (PCA
basis, tau in metres, class grouping). Fitting and applying one: :mod:`vsg_sim.learning.embedding`,
which re-exports every name of this module.
"""

from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np
import torch
from numpy.typing import NDArray

from vsg_sim.data.taxonomy import GROUP_LEVELS, GroupLevel
from vsg_sim.suggestions import suggest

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
