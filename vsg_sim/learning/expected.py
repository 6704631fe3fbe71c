r"""Expected metrics against the generator's true probabilities, and paired scene bootstraps.

On synthetic data every reference -> rescan pair has the TRUE change probability :math:`p_i`
of each of its entries (:mod:`vsg_sim.synth.ground_truth`). A realised label is one coin flip
:math:`y_i \sim \mathrm{Bernoulli}(p_i)`; metrics against it are noisy, and they are all that
real data allows. The expected metrics replace the one flip by its distribution:

* ``auroc``: :math:`\mathbb{E}[\mathrm{AUC}(s, y)]` over independent outcomes
  :math:`y_i \sim \mathrm{Bernoulli}(p_i)` on the defined entries (the realised label mask:
  state where the object survived with a state, position where it survived), estimated by
  Monte Carlo with :attr:`ExpectedConfig.draws` seeded draws (``auroc_se`` is the Monte Carlo
  standard error; the same draws for every model, so differences are paired). It is the
  expectation of the ratio, not the ratio of the expected concordant pairs and pairs.
* ``auroc_within_class``: the same with pairs formed only inside an object class (the full
  taxonomy class): per class the AUROC, averaged over the classes weighted by their entries
  (:data:`WITHIN_WEIGHTING`; an entry is one object in one reference -> rescan pair). A
  class takes part in a draw where its entries show both outcomes; with
  :attr:`ExpectedConfig.min_both` > 0 only classes whose probability of showing both outcomes
  (computed exactly) is at least that take part at all. The default, 0, keeps every class, so
  that the expected within-class AUROC is exactly the expectation of the realised one. A class
  prior scores exactly 0.5 here: it is what graph context adds beyond the class rates. The
  definition, the choice of weighting and threshold, and their sensitivity are in
  docs/learning.md ("Within-class AUROC"); ``auroc_within_class_{entries,pairs}_t{t}``
  (:func:`within_key`) are the sensitivity values, computed from the same draws, with the
  classes weighted by entries or by comparable pairs and the threshold at each of
  :data:`WITHIN_THRESHOLDS` (``classes_within_t{t}`` classes take part).
* ``log_loss``: :math:`-\frac1N\sum_i p_i \log q_i + (1 - p_i)\log(1 - q_i)` (predictions
  :math:`q` clipped to :math:`[10^{-6}, 1 - 10^{-6}]`), the expected log-loss, and ``brier``:
  :math:`\frac1N\sum_i (q_i - p_i)^2 + p_i(1 - p_i)`, the expected Brier score; both exact.
  The oracle's values are the floors (the outcomes' own entropy and variance).

Beside them, ``realised_auroc`` and ``realised_auroc_within_class`` are the AUROCs against the
realised labels (within class: over the classes that show both outcomes; weighted by pairs:
``realised_auroc_within_class_pairs``), what real data allows.

:func:`bootstrap_replicates` resamples whole SCENES with replacement (seeded multiplicities,
the same for every model, so that differences are paired) and returns, per replicate, the
realised and expected AUROCs (pooled and within class). The realised labels are data: a
resampled scene brings its labels. The expected ones are the expected metrics OF the
resampled set: every copy of a scene gets its own outcomes (an entry of multiplicity ``m``
has ``Binomial(m, p)`` positive copies), the pairs of an entry's copies with each other are
left out (they are ties that the original set, one outcome per entry, never has), the classes
are included by the same rule on the copies, and :attr:`ExpectedConfig.bootstrap_draws` draws
are averaged (the same draws for every model: paired). :func:`jackknife_values` gives the
leave-one-scene-out values of the same metrics (expected ones over
:data:`JACKKNIFE_DRAWS` draws shared by all left-out scenes and models).
:func:`difference_interval` turns two models' replicates into the 95% interval of their
difference: BCa (bias-corrected and accelerated; bias from the scene-bootstrap replicates,
acceleration from the scene jackknife) where the jackknife values are given, else the
percentile interval; the result records the method, the unit (scene), the number of
clusters (scenes) and of replicates.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from torch_geometric.data import Data

from vsg_sim.learning.concordance import (
    WEIGHTINGS,
    RankIndex,
    concordance,
    pooled_auroc,
    rank_index,
    self_pairs,
    within_class_auroc,
)
from vsg_sim.learning.embedding import VARIABILITIES
from vsg_sim.stats import (
    UNIT,
)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

#: The AUROC figures :func:`bootstrap_replicates` returns per variability.
BOOTSTRAP_METRICS: tuple[str, ...] = (
    "auroc",
    "auroc_within_class",
    "expected_auroc",
    "expected_auroc_within_class",
)
#: The class weighting of ``auroc_within_class`` (docs/learning.md, "Within-class AUROC").
WITHIN_WEIGHTING = "entries"
#: Inclusion thresholds of the within-class sensitivity: a class takes part when P(its entries
#: show both outcomes) >= t (0: every class, as in the realised within-class AUROC).
WITHIN_THRESHOLDS: tuple[float, ...] = (0.0, 0.1, 0.25, 0.5)
#: Outcome draws per left-out scene of the expected metrics' jackknife (BCa acceleration).
JACKKNIFE_DRAWS = 200
_CHUNK = 256  # rows per concordance call (bounds memory: rows x groups floats)
_EPS = 1e-6


def within_key(weighting: str, threshold: float) -> str:
    """Report key of one within-class sensitivity value: ``auroc_within_class_pairs_t0.25``."""
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting must be one of {WEIGHTINGS}, got {weighting!r}")
    return f"auroc_within_class_{weighting}_t{threshold:g}"


def classes_key(threshold: float) -> str:
    """Report key of the number of classes that take part at an inclusion threshold."""
    return f"classes_within_t{threshold:g}"


@dataclass(frozen=True)
class ExpectedConfig:
    """Monte Carlo and bootstrap settings of the expected metrics (module docstring).

    Attributes:
        draws: outcome draws per expected AUROC (2,000: standard errors ~0.0003-0.0008).
        seed: seeds the draws and the bootstrap (the same for every model: paired).
        min_both: a class takes part in the within-class AUROC only when P(its entries show
            both outcomes) >= this (0, the default: every class, in the draws where it shows
            both outcomes; docs/learning.md says why).
        bootstrap: scene bootstrap replicates.
        bootstrap_draws: outcome draws per replicate for the expected AUROCs.
    """

    draws: int = 2000
    seed: int = 0
    min_both: float = 0.0
    bootstrap: int = 1000
    bootstrap_draws: int = 10

    def __post_init__(self) -> None:
        for name in ("draws", "bootstrap", "bootstrap_draws"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"ExpectedConfig.{name} must be a positive integer, got {v!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"ExpectedConfig.seed must be a non-negative int, got {self.seed!r}")
        if not 0.0 <= self.min_both <= 1.0:
            raise ValueError(f"ExpectedConfig.min_both must lie in [0, 1], got {self.min_both!r}")


@dataclass(frozen=True)
class TruthRows:
    """The rows (object, reference -> rescan pair) that expected metrics are computed on.

    Attributes:
        p_true: (M, 3) true probabilities, :data:`VARIABILITIES` order.
        y: (M, 3) realised labels.
        mask: (M, 3) where each label is defined.
        classes: (M,) the object's class id (full taxonomy).
        scenes: (M,) index into ``scene_ids`` of the row's scene.
        scene_ids: the scenes, in first-appearance order.
    """

    p_true: FloatArray
    y: BoolArray
    mask: BoolArray
    classes: IntArray
    scenes: IntArray
    scene_ids: tuple[str, ...]

    def __post_init__(self) -> None:
        m = self.p_true.shape[0]
        if self.p_true.shape != (m, 3) or self.y.shape != (m, 3) or self.mask.shape != (m, 3):
            raise ValueError(
                f"p_true {self.p_true.shape}, y {self.y.shape} and mask {self.mask.shape} "
                "must all be (M, 3)"
            )
        if self.classes.shape != (m,) or self.scenes.shape != (m,):
            raise ValueError(f"classes and scenes must be ({m},)")
        if m and (self.scenes.min() < 0 or self.scenes.max() >= len(self.scene_ids)):
            raise ValueError("scenes index outside scene_ids")
        if m and not (np.isfinite(self.p_true).all() and (0 <= self.p_true).all()):
            raise ValueError("p_true must be finite probabilities")
        if m and (self.p_true > 1).any():
            raise ValueError("p_true must be finite probabilities")

    def __len__(self) -> int:
        return int(self.p_true.shape[0])

    @staticmethod
    def from_graphs(graphs: Sequence[Data], scene_of_graph: Sequence[str]) -> TruthRows:
        """Rows of labelled graphs that carry ``p_true`` and ``class_id``, in graph order (the
        row order of :func:`vsg_sim.learning.inference.predict_graphs`)."""
        if len(graphs) != len(scene_of_graph):
            raise ValueError(f"{len(scene_of_graph)} scene ids for {len(graphs)} graphs")
        missing = [k for k, g in enumerate(graphs) if "p_true" not in g or "class_id" not in g]
        if missing:
            raise ValueError(f"graphs {missing[:5]} carry no p_true / class_id")
        index: dict[str, int] = {}
        scenes = [
            np.full(int(g.num_nodes), index.setdefault(sid, len(index)), dtype=np.int64)
            for g, sid in zip(graphs, scene_of_graph, strict=True)
        ]
        return TruthRows(
            p_true=np.concatenate([g.p_true.double().numpy() for g in graphs]).reshape(-1, 3),
            y=np.concatenate([g.y.numpy() > 0.5 for g in graphs]).reshape(-1, 3),
            mask=np.concatenate([g.mask.numpy() > 0.5 for g in graphs]).reshape(-1, 3),
            classes=np.concatenate([g.class_id.numpy() for g in graphs]).astype(np.int64),
            scenes=np.concatenate(scenes) if scenes else np.zeros(0, dtype=np.int64),
            scene_ids=tuple(index),
        )


def both_outcomes_probability(p: np.ndarray, classes: np.ndarray) -> dict[int, float]:
    """Class -> P(its entries, independent Bernoulli(p), show both outcomes), exactly."""
    p = np.asarray(p, dtype=np.float64)
    out: dict[int, float] = {}
    for c in np.unique(classes):
        pc = p[classes == c]
        with np.errstate(divide="ignore"):
            all_neg = float(np.exp(np.sum(np.log1p(-np.minimum(pc, 1.0)))))
            all_pos = float(np.exp(np.sum(np.log(np.maximum(pc, 0.0)))))
        out[int(c)] = max(0.0, 1.0 - all_neg - all_pos)
    return out


def _rng(config: ExpectedConfig, *key: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([config.seed, *key]))


def _draw_chunks(
    p: FloatArray, draws: int, rng: np.random.Generator
) -> Iterator[NDArray[np.float64]]:
    """Outcome draws (R, n) as 0/1 floats, in chunks of at most :data:`_CHUNK` rows."""
    done = 0
    while done < draws:
        r = min(_CHUNK, draws - done)
        yield (rng.random((r, len(p))) < p[None, :]).astype(np.float64)
        done += r


@dataclass(frozen=True)
class _Column:
    """One variability's defined entries, with the rank indices of one model's scores."""

    p: FloatArray
    y: BoolArray
    scores: FloatArray
    scenes: IntArray
    pooled: RankIndex
    within: RankIndex
    both: FloatArray  # per class segment of ``within``: P(both outcomes)
    min_both: float

    @property
    def include(self) -> BoolArray:
        return self.included(self.min_both)

    def included(self, threshold: float) -> BoolArray:
        """Class segments that take part at an inclusion threshold (P(both) > 0 always)."""
        return (self.both >= threshold) & (self.both > 0)


def _column(scores: np.ndarray, rows: TruthRows, k: int, config: ExpectedConfig) -> _Column:
    m = rows.mask[:, k]
    p = rows.p_true[m, k]
    cls = rows.classes[m]
    s = np.asarray(scores, dtype=np.float64)[m, k]
    within = rank_index(s, cls)
    both = both_outcomes_probability(p, cls)
    both_seg = np.array([both[int(c)] for c in within.classes], dtype=np.float64)
    return _Column(
        p, rows.y[m, k], s, rows.scenes[m], rank_index(s), within, both_seg, config.min_both
    )


def _mean_se(values: FloatArray) -> tuple[float, float]:
    v = values[np.isfinite(values)]
    if not len(v):
        return float("nan"), float("nan")
    se = float(np.std(v, ddof=1) / math.sqrt(len(v))) if len(v) > 1 else float("nan")
    return float(np.mean(v)), se


def expected_report(
    scores: np.ndarray, rows: TruthRows, config: ExpectedConfig | None = None
) -> dict[str, dict[str, float]]:
    """Per variability: the expected metrics of ``scores`` (M, 3) (module docstring), the
    realised AUROCs, the within-class sensitivity, the number of included classes and of
    entries."""
    config = config or ExpectedConfig()
    scores = np.asarray(scores, dtype=np.float64)
    if scores.shape != rows.p_true.shape:
        raise ValueError(f"scores have shape {scores.shape}, rows {rows.p_true.shape}")
    out: dict[str, dict[str, float]] = {}
    variants = [(w, t) for w in WEIGHTINGS for t in WITHIN_THRESHOLDS]
    for k, var in enumerate(VARIABILITIES):
        col = _column(scores, rows, k, config)
        pooled, within = [], []
        sens: dict[tuple[str, float], list[FloatArray]] = {v: [] for v in variants}
        for ys in _draw_chunks(col.p, config.draws, _rng(config, k)):
            pooled.append(pooled_auroc(*concordance(col.pooled, ys, 1.0 - ys)))
            u, pp, qq = concordance(col.within, ys, 1.0 - ys)
            within.append(within_class_auroc(u, pp, qq, col.include, WITHIN_WEIGHTING))
            for w, t in variants:
                sens[w, t].append(within_class_auroc(u, pp, qq, col.included(t), w))
        e_auc, e_se = _mean_se(np.concatenate(pooled)) if pooled else (math.nan, math.nan)
        w_auc, w_se = _mean_se(np.concatenate(within)) if within else (math.nan, math.nan)
        q = np.clip(col.scores, _EPS, 1.0 - _EPS)
        yr = col.y.astype(np.float64)[None, :]
        realised = float(pooled_auroc(*concordance(col.pooled, yr, 1.0 - yr))[0])
        u, pp, qq = concordance(col.within, yr, 1.0 - yr)
        n = len(col.p)
        out[var] = {
            "auroc": e_auc,
            "auroc_se": e_se,
            "auroc_within_class": w_auc,
            "auroc_within_class_se": w_se,
            "log_loss": float(-np.mean(col.p * np.log(q) + (1 - col.p) * np.log1p(-q)))
            if n
            else math.nan,
            "brier": float(np.mean((col.scores - col.p) ** 2 + col.p * (1 - col.p)))
            if n
            else math.nan,
            "realised_auroc": realised,
            "realised_auroc_within_class": float(
                within_class_auroc(u, pp, qq, weighting=WITHIN_WEIGHTING)[0]
            ),
            "realised_auroc_within_class_pairs": float(
                within_class_auroc(u, pp, qq, weighting="pairs")[0]
            ),
            "classes_within": int(col.include.sum()),
            "classes": int(col.within.num_classes),
            "count": n,
        }
        for w, t in variants:
            out[var][within_key(w, t)] = (
                _mean_se(np.concatenate(sens[w, t]))[0] if sens[w, t] else math.nan
            )
        for t in WITHIN_THRESHOLDS:
            out[var][classes_key(t)] = int(col.included(t).sum())
    return out


def scene_multiplicities(num_scenes: int, config: ExpectedConfig) -> NDArray[np.float64]:
    """(B, S) bootstrap multiplicities of the scenes (seeded; the same for every model)."""
    if num_scenes < 1:
        raise ValueError("the scene bootstrap needs at least one scene")
    rng = _rng(config, 1_000_003)
    return rng.multinomial(
        num_scenes, np.full(num_scenes, 1.0 / num_scenes), config.bootstrap
    ).astype(np.float64)


def _class_matrix(index: RankIndex) -> sp.csr_matrix:
    """(N, C) sparse: entry -> its class segment of a within-class :class:`RankIndex`."""
    g = index.onehot.shape[1]
    to_class = sp.csr_matrix(
        (np.ones(g), (np.arange(g), index.group_class)), shape=(g, index.num_classes)
    )
    return sp.csr_matrix(index.onehot @ to_class)


def _all_of(w: FloatArray, p: FloatArray, seg: sp.csr_matrix, positive: bool) -> FloatArray:
    """(R, C) probability that all copies (multiplicities ``w`` (R, N)) of a class's entries
    are positive (or all negative), outcomes independent."""
    q = p if positive else 1.0 - p
    with np.errstate(divide="ignore"):
        logq = np.log(np.maximum(q, 0.0))
    # an entry without copies contributes nothing, also where log q = -inf
    terms = np.where(w > 0, w * np.where(np.isfinite(logq), logq, -1e300)[None, :], 0.0)
    return np.exp(np.asarray((seg.T @ terms.T).T))


def _included_on_copies(
    w: FloatArray, col: _Column, seg: sp.csr_matrix, config: ExpectedConfig
) -> BoolArray | None:
    """(R, C) classes taking part under entry multiplicities ``w`` (R, N): P(both outcomes)
    over the copies >= ``min_both``; None (every class) when ``min_both`` is 0."""
    if config.min_both <= 0:
        return None
    all_neg = _all_of(w, col.p, seg, positive=False)
    all_pos = _all_of(w, col.p, seg, positive=True)
    return np.asarray((1.0 - all_neg - all_pos) >= config.min_both)


def _expected_on_copies(
    col: _Column, pos: FloatArray, neg: FloatArray, include: BoolArray | None
) -> tuple[FloatArray, FloatArray]:
    """(R,) pooled and within-class AUROC of outcome rows ``pos`` / ``neg`` (R, N) of copies,
    the pairs of an entry's copies with each other left out."""
    e_pooled = pooled_auroc(
        *concordance(col.pooled, pos, neg), diagonal=self_pairs(col.pooled, pos, neg)
    )
    u, pp, qq = concordance(col.within, pos, neg)
    e_within = within_class_auroc(
        u, pp, qq, include, WITHIN_WEIGHTING, diagonal=self_pairs(col.within, pos, neg)
    )
    return e_pooled, e_within


def _realised(col: _Column, w: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(R,) realised pooled and within-class AUROC under entry weights ``w`` (R, N)."""
    y = col.y.astype(np.float64)
    pooled = pooled_auroc(*concordance(col.pooled, w * y, w * (1 - y)))
    u, pp, qq = concordance(col.within, w * y, w * (1 - y))
    return pooled, within_class_auroc(u, pp, qq, weighting=WITHIN_WEIGHTING)


def _nanmean_rows(values: FloatArray, per: int) -> FloatArray:
    """Mean over consecutive groups of ``per`` values, NaNs left out (NaN if all are)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.asarray(np.nanmean(values.reshape(-1, per), axis=1))


def bootstrap_replicates(
    scores: np.ndarray, rows: TruthRows, config: ExpectedConfig | None = None
) -> dict[str, dict[str, FloatArray]]:
    """Per variability and metric of :data:`BOOTSTRAP_METRICS`: (B,) scene-bootstrap replicates
    of ``scores`` (M, 3) (module docstring)."""
    config = config or ExpectedConfig()
    scores = np.asarray(scores, dtype=np.float64)
    if scores.shape != rows.p_true.shape:
        raise ValueError(f"scores have shape {scores.shape}, rows {rows.p_true.shape}")
    mult = scene_multiplicities(len(rows.scene_ids), config)
    out: dict[str, dict[str, FloatArray]] = {}
    for k, var in enumerate(VARIABILITIES):
        col = _column(scores, rows, k, config)
        rng = _rng(config, k, 1_000_033)
        res: dict[str, list[FloatArray]] = {m: [] for m in BOOTSTRAP_METRICS}
        d = config.bootstrap_draws
        step = max(1, _CHUNK // d)
        seg = _class_matrix(col.within)
        for b0 in range(0, config.bootstrap, step):
            w = mult[b0 : b0 + step][:, col.scenes]  # (b, n) entry multiplicities
            r_pooled, r_within = _realised(col, w)
            res["auroc"].append(r_pooled)
            res["auroc_within_class"].append(r_within)
            # every copy of a resampled entry gets its own outcome: Binomial(m, p) positives
            copies = np.repeat(w[:, None, :], d, axis=1).astype(np.int64)
            pos: FloatArray = rng.binomial(copies, col.p).reshape(-1, len(col.p)).astype(np.float64)
            neg = np.repeat(w, d, axis=0) - pos
            include = _included_on_copies(w, col, seg, config)
            if include is not None:
                include = np.repeat(include, d, axis=0)
            e_pooled, e_within = _expected_on_copies(col, pos, neg, include)
            # a replicate whose draws all lack one outcome gives NaN (dropped downstream)
            res["expected_auroc"].append(_nanmean_rows(e_pooled, d))
            res["expected_auroc_within_class"].append(_nanmean_rows(e_within, d))
        out[var] = {m: np.concatenate(v) for m, v in res.items()}
    return out


def jackknife_values(
    scores: np.ndarray, rows: TruthRows, config: ExpectedConfig | None = None
) -> dict[str, dict[str, FloatArray]]:
    """Per variability and metric of :data:`BOOTSTRAP_METRICS`: (S,) leave-one-scene-out
    values of ``scores`` (M, 3), in ``rows.scene_ids`` order, for the acceleration of the BCa
    interval. The expected metrics average :data:`JACKKNIFE_DRAWS` seeded outcome draws, the
    same for every left-out scene and every model (common random numbers: the values differ by
    the scene left out, not by Monte Carlo noise)."""
    config = config or ExpectedConfig()
    scores = np.asarray(scores, dtype=np.float64)
    if scores.shape != rows.p_true.shape:
        raise ValueError(f"scores have shape {scores.shape}, rows {rows.p_true.shape}")
    num_scenes = len(rows.scene_ids)
    keep = 1.0 - np.eye(num_scenes)  # row s leaves scene s out
    out: dict[str, dict[str, FloatArray]] = {}
    for k, var in enumerate(VARIABILITIES):
        col = _column(scores, rows, k, config)
        w_all = keep[:, col.scenes]  # (S, n)
        r_pooled, r_within = _realised(col, w_all)
        rng = _rng(config, k, 1_000_037)
        ys = (rng.random((JACKKNIFE_DRAWS, len(col.p))) < col.p[None, :]).astype(np.float64)
        seg = _class_matrix(col.within)
        e_pooled: list[FloatArray] = []
        e_within: list[FloatArray] = []
        step = max(1, _CHUNK // JACKKNIFE_DRAWS)
        for s0 in range(0, num_scenes, step):
            w = w_all[s0 : s0 + step]
            pos = (w[:, None, :] * ys[None, :, :]).reshape(-1, len(col.p))
            neg = np.repeat(w, JACKKNIFE_DRAWS, axis=0) - pos
            include = _included_on_copies(w, col, seg, config)
            if include is not None:
                include = np.repeat(include, JACKKNIFE_DRAWS, axis=0)
            ep, ew = _expected_on_copies(col, pos, neg, include)
            e_pooled.append(_nanmean_rows(ep, JACKKNIFE_DRAWS))
            e_within.append(_nanmean_rows(ew, JACKKNIFE_DRAWS))
        nan = np.full(num_scenes, np.nan)
        out[var] = {
            "auroc": r_pooled,
            "auroc_within_class": r_within,
            "expected_auroc": np.concatenate(e_pooled) if e_pooled else nan,
            "expected_auroc_within_class": np.concatenate(e_within) if e_within else nan,
        }
    return out


def interval_record(config: ExpectedConfig, clusters: int, level: float = 0.95) -> dict[str, Any]:
    """How the intervals of a section or study were made (for its JSON)."""
    return {
        "method": "BCa",
        "level": level,
        "unit": UNIT,
        "clusters": clusters,
        "replicates": config.bootstrap,
        "paired": True,
        "bias": "scene-bootstrap replicates",
        "acceleration": "leave-one-scene-out jackknife",
        "jackknife_draws": JACKKNIFE_DRAWS,
    }
