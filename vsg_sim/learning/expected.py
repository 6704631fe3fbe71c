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
  ("pairs" of object and rescan). A class is included when the probability that its entries
  show both outcomes is at least :attr:`ExpectedConfig.min_both` (computed exactly), and in a
  draw where it shows only one outcome it is left out of that draw's average. A class prior
  scores exactly 0.5 here: it is what graph context adds beyond the class rates.
* ``log_loss``: :math:`-\frac1N\sum_i p_i \log q_i + (1 - p_i)\log(1 - q_i)` (predictions
  :math:`q` clipped to :math:`[10^{-6}, 1 - 10^{-6}]`), the expected log-loss, and ``brier``:
  :math:`\frac1N\sum_i (q_i - p_i)^2 + p_i(1 - p_i)`, the expected Brier score; both exact.
  The oracle's values are the floors (the outcomes' own entropy and variance).

Beside them, ``realised_auroc`` and ``realised_auroc_within_class`` are the AUROCs against the
realised labels (within class: over the classes that show both outcomes), what real data
allows.

:func:`bootstrap_replicates` resamples whole SCENES with replacement (seeded multiplicities,
the same for every model, so that differences are paired) and returns, per replicate, the
realised and expected AUROCs (pooled and within class). The realised labels are data: a
resampled scene brings its labels. The expected ones are the expected metrics OF the
resampled set: every copy of a scene gets its own outcomes (an entry of multiplicity ``m``
has ``Binomial(m, p)`` positive copies), the classes are included by the same rule on the
copies, and :attr:`ExpectedConfig.bootstrap_draws` draws are averaged (the same draws for
every model: paired).
:func:`difference_interval` turns two models' replicates into the 95% basic (pivotal)
bootstrap interval of their difference.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from torch_geometric.data import Data

from vsg_sim.learning.concordance import (
    RankIndex,
    concordance,
    pooled_auroc,
    rank_index,
    within_class_auroc,
)
from vsg_sim.learning.embedding import VARIABILITIES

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
_CHUNK = 256  # rows per concordance call (bounds memory: rows x groups floats)
_EPS = 1e-6


@dataclass(frozen=True)
class ExpectedConfig:
    """Monte Carlo and bootstrap settings of the expected metrics (module docstring).

    Attributes:
        draws: outcome draws per expected AUROC (2,000: standard errors ~0.0003-0.0008).
        seed: seeds the draws and the bootstrap (the same for every model: paired).
        min_both: a class enters the within-class AUROC when P(its entries show both
            outcomes) >= this.
        bootstrap: scene bootstrap replicates.
        bootstrap_draws: outcome draws per replicate for the expected AUROCs.
    """

    draws: int = 2000
    seed: int = 0
    min_both: float = 0.5
    bootstrap: int = 1000
    bootstrap_draws: int = 10

    def __post_init__(self) -> None:
        for name in ("draws", "bootstrap", "bootstrap_draws"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"ExpectedConfig.{name} must be a positive integer, got {v!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"ExpectedConfig.seed must be a non-negative int, got {self.seed!r}")
        if not 0.0 < self.min_both <= 1.0:
            raise ValueError(f"ExpectedConfig.min_both must lie in (0, 1], got {self.min_both!r}")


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
    include: BoolArray  # per class segment of ``within``


def _column(scores: np.ndarray, rows: TruthRows, k: int, config: ExpectedConfig) -> _Column:
    m = rows.mask[:, k]
    p = rows.p_true[m, k]
    cls = rows.classes[m]
    s = np.asarray(scores, dtype=np.float64)[m, k]
    within = rank_index(s, cls)
    both = both_outcomes_probability(p, cls)
    include = np.array([both[int(c)] >= config.min_both for c in within.classes], dtype=bool)
    return _Column(p, rows.y[m, k], s, rows.scenes[m], rank_index(s), within, include)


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
    realised within-class AUROC, the number of included classes and of entries."""
    config = config or ExpectedConfig()
    scores = np.asarray(scores, dtype=np.float64)
    if scores.shape != rows.p_true.shape:
        raise ValueError(f"scores have shape {scores.shape}, rows {rows.p_true.shape}")
    out: dict[str, dict[str, float]] = {}
    for k, var in enumerate(VARIABILITIES):
        col = _column(scores, rows, k, config)
        pooled, within = [], []
        for ys in _draw_chunks(col.p, config.draws, _rng(config, k)):
            pooled.append(pooled_auroc(*concordance(col.pooled, ys, 1.0 - ys)))
            u, pp, qq = concordance(col.within, ys, 1.0 - ys)
            within.append(within_class_auroc(u, pp, qq, col.include))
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
            "realised_auroc_within_class": float(within_class_auroc(u, pp, qq)[0]),
            "classes_within": int(col.include.sum()),
            "count": n,
        }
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
        y = col.y.astype(np.float64)
        res: dict[str, list[FloatArray]] = {m: [] for m in BOOTSTRAP_METRICS}
        d = config.bootstrap_draws
        step = max(1, _CHUNK // d)
        seg = _class_matrix(col.within)
        for b0 in range(0, config.bootstrap, step):
            w = mult[b0 : b0 + step][:, col.scenes]  # (b, n) entry multiplicities
            res["auroc"].append(pooled_auroc(*concordance(col.pooled, w * y, w * (1 - y))))
            res["auroc_within_class"].append(
                within_class_auroc(*concordance(col.within, w * y, w * (1 - y)))
            )
            # every copy of a resampled entry gets its own outcome: Binomial(m, p) positives
            pos = rng.binomial(np.repeat(w[:, None, :], d, axis=1).astype(np.int64), col.p)
            pos = pos.reshape(-1, len(y)).astype(np.float64)
            neg = np.repeat(w, d, axis=0) - pos
            # classes included in this replicate (P(both outcomes) over its copies)
            all_neg = _all_of(w, col.p, seg, positive=False)
            all_pos = _all_of(w, col.p, seg, positive=True)
            include = np.repeat((1.0 - all_neg - all_pos) >= config.min_both, d, axis=0)
            e_pooled = pooled_auroc(*concordance(col.pooled, pos, neg)).reshape(-1, d)
            u, pp, qq = concordance(col.within, pos, neg)
            e_within = within_class_auroc(u, pp, qq, include).reshape(-1, d)
            # a replicate whose draws all lack one outcome gives NaN (dropped downstream)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                res["expected_auroc"].append(np.nanmean(e_pooled, axis=1))
                res["expected_auroc_within_class"].append(np.nanmean(e_within, axis=1))
        out[var] = {m: np.concatenate(v) for m, v in res.items()}
    return out


def difference_interval(
    a: Sequence[FloatArray] | FloatArray,
    b: Sequence[FloatArray] | FloatArray,
    point: float,
    level: float = 0.95,
) -> dict[str, float]:
    """``point`` (the difference a - b on the full test set) with its basic (pivotal) bootstrap
    interval ``[2 point - q_hi, 2 point - q_lo]`` from the quantiles of the replicate
    differences, which corrects for the bootstrap bias of these ratio statistics (stored as
    ``bias``, mean replicate minus point, beside the plain percentile interval). ``a`` / ``b``
    may be lists of replicate vectors (one per training seed, same multiplicities): the
    seed-mean difference is resampled."""
    ra = np.mean(np.atleast_2d(np.asarray(a, dtype=np.float64)), axis=0)
    rb = np.mean(np.atleast_2d(np.asarray(b, dtype=np.float64)), axis=0)
    diff = ra - rb
    diff = diff[np.isfinite(diff)]
    if not len(diff) or not math.isfinite(point):
        return {"diff": point, "low": math.nan, "high": math.nan, "replicates": len(diff)}
    lo, hi = np.quantile(diff, [(1 - level) / 2, (1 + level) / 2])
    return {
        "diff": float(point),
        "low": float(2 * point - hi),
        "high": float(2 * point - lo),
        "percentile_low": float(lo),
        "percentile_high": float(hi),
        "bias": float(np.mean(diff) - point),
        "replicates": len(diff),
    }


def expected_section(
    scores: Mapping[str, np.ndarray],
    rows: TruthRows,
    config: ExpectedConfig | None = None,
    differences: Sequence[tuple[str, str]] = (),
) -> dict[str, Any]:
    """Expected reports of every named score set (M, 3) and the bootstrap intervals of the
    named differences ``(a, b)`` (a - b), per variability and :data:`BOOTSTRAP_METRICS`."""
    config = config or ExpectedConfig()
    reports = {name: expected_report(s, rows, config) for name, s in scores.items()}
    needed = sorted({n for pair in differences for n in pair})
    unknown = [n for n in needed if n not in scores]
    if unknown:
        raise ValueError(f"differences name unknown score sets {unknown}; known: {list(scores)}")
    reps = {n: bootstrap_replicates(scores[n], rows, config) for n in needed}
    diffs: dict[str, Any] = {}
    for a, b in differences:
        diffs[f"{a} - {b}"] = {
            var: {
                m: difference_interval(
                    reps[a][var][m],
                    reps[b][var][m],
                    headline(reports[a], var, m) - headline(reports[b], var, m),
                )
                for m in BOOTSTRAP_METRICS
            }
            for var in VARIABILITIES
        }
    return {
        "config": {
            "draws": config.draws,
            "seed": config.seed,
            "min_both": config.min_both,
            "bootstrap": config.bootstrap,
            "bootstrap_draws": config.bootstrap_draws,
        },
        "scenes": len(rows.scene_ids),
        "entries": [int(rows.mask[:, k].sum()) for k in range(len(VARIABILITIES))],
        "reports": reports,
        "differences": diffs,
    }


def headline(report: Mapping[str, Mapping[str, float]], var: str, metric: str) -> float:
    """The full-test-set value of a :data:`BOOTSTRAP_METRICS` name in an expected report
    (``auroc`` / ``auroc_within_class``: realised; ``expected_*``: expected)."""
    key = {
        "auroc": "realised_auroc",
        "auroc_within_class": "realised_auroc_within_class",
        "expected_auroc": "auroc",
        "expected_auroc_within_class": "auroc_within_class",
    }[metric]
    return float(report[var][key])


def format_expected(section: Mapping[str, Any]) -> str:
    """Text tables of :func:`expected_section`: one line per score set, then the differences."""
    cols = (("auroc", "AUROC"), ("auroc_within_class", "within"), ("log_loss", "logloss"))
    head = "".join(f" | {v[:5]} {c}" for v in VARIABILITIES for _, c in cols)
    lines = [
        "expected metrics against the true probabilities (Monte Carlo, "
        f"{section['config']['draws']} draws):",
        f"{'':26s}{head}",
    ]
    for name, rep in section["reports"].items():
        cells = "".join(
            f" | {rep[v][c]:.3f}".ljust(len(f" | {v[:5]} {s}"))
            for v in VARIABILITIES
            for c, s in cols
        )
        lines.append(f"{name[:26]:26s}{cells}")
    for label, per_var in section["differences"].items():
        lines.append(f"\n{label} (95% scene-bootstrap interval):")
        for var, cells in per_var.items():
            lines.append(
                f"  {var:9s}"
                + "; ".join(
                    f"{m} {c['diff']:+.3f} [{c['low']:+.3f}, {c['high']:+.3f}]"
                    for m, c in cells.items()
                )
            )
    return "\n".join(lines)
