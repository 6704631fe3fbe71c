"""Training of change-prediction models: focal loss, the fitting loop, calibration, thresholds.

Pipeline (:func:`train`): scene-level splits from the 3RScan ``type`` field (``Scene.split``) ->
embedding fitted on the training scans only -> one graph per ordered scan pair (the SOURCE
scan's scene graph, labelled against the target) -> focal loss with positive-class weights from
the training split only, masked to the defined labels -> Adam, early stopping on the validation
mean AUROC -> thresholds chosen on validation -> a checkpoint.

Focal loss (Lin et al.), per defined entry with :math:`p = \\sigma(z)` and weight :math:`w_v`
for positives of variability :math:`v`:

.. math::
    \\ell = -\\big[w_v\\, y\\, (1 - p)^\\gamma \\log p + (1 - y)\\, p^\\gamma \\log(1 - p)\\big],

averaged over the defined entries of each variability, then over the three variabilities. With
:math:`\\gamma = 0` and :math:`w_v = 1` it is the binary cross-entropy.

Randomness: one ``seed`` drives a ``torch.Generator`` for shuffling / sampling, and the model
initialisation and dropout run inside ``torch.random.fork_rng`` seeded with it, so the global
RNG state of the caller is left untouched and two runs with one seed are identical. Across
processes they are bit-identical only with ``torch.set_num_threads(1)`` (what the CLIs set by
default): with more threads, torch's CPU reductions change their summation order between runs
(differences of ~1e-7 after two epochs, ~0.002 AUROC after a full run).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor
from torch_geometric.data import Data

from vsg_sim.data.labels import LabelConfig
from vsg_sim.data.scene import Dataset
from vsg_sim.data.taxonomy import Taxonomy, suggest
from vsg_sim.learning.calibration import describe, fit_platt
from vsg_sim.learning.dataset import (
    PairKey,
    Splits,
    TrainingError,
    make_splits,
    scene_graphs,
    split_scans,
)
from vsg_sim.learning.embedding import (
    VARIABILITIES,
    EmbeddingConfig,
    EmbeddingSpec,
    collate_graphs,
    fit_embedding,
)
from vsg_sim.learning.inference import predict_logits, predictions_from_logits
from vsg_sim.learning.metrics import Predictions, choose_thresholds, mean_auroc, report
from vsg_sim.learning.models import ChangeModel, build_model, model_class
from vsg_sim.learning.sampled_outcomes import attach_sampled_outcomes
from vsg_sim.synth.sampled_outcomes import SampledOutcomes

PosWeight = Literal["inverse", "sqrt", "none"]
POS_WEIGHTS: tuple[PosWeight, ...] = ("inverse", "sqrt", "none")
Sampling = Literal["uniform", "positives"]
SAMPLINGS: tuple[Sampling, ...] = ("uniform", "positives")
Calibration = Literal["platt", "none"]
CALIBRATIONS: tuple[Calibration, ...] = ("platt", "none")
FutureWeight = Literal["pair", "future"]
FUTURE_WEIGHTS: tuple[FutureWeight, ...] = ("pair", "future")
PairSet = Literal["all", "reference"]
PAIR_SETS: tuple[PairSet, ...] = ("all", "reference")


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run depends on (saved in the checkpoint).

    Attributes:
        model: registry name (:func:`vsg_sim.learning.models.model_names`).
        model_kwargs: hyper-parameters passed to the model constructor (the input sizes come
            from the fitted embedding).
        embedding: node / edge embedding options.
        labels: how change labels are derived.
        epochs: maximum number of epochs.
        batch_size: graphs (scan pairs) per step.
        lr, weight_decay: Adam settings.
        gamma: focal-loss focusing parameter (0 = cross-entropy; the paper uses 0.5).
        pos_weight: positive-class weights from the training split: ``"sqrt"`` (default, the
            square root of n_neg / n_pos), ``"inverse"`` (n_neg / n_pos, the paper; with 2 %
            removals that is a weight of ~45, which overfit the label noise) or ``"none"``.
        sampling: ``"uniform"`` shuffling, or ``"positives"`` importance sampling of pairs with
            probability proportional to 1 + their number of positive labels.
        patience: epochs without a better validation mean AUROC before stopping.
        validation_fraction: if the data has no validation scenes, this share of the training
            scenes (seeded, scene level) is held out instead.
        seed: drives initialisation, dropout, shuffling, the fallback split and the
            ``max_train_pairs`` subset.
        calibration: ``"platt"`` (default): after training, a Platt map per variability is
            fitted on the validation split (:mod:`vsg_sim.learning.calibration`; rankings unchanged,
            probabilities calibrated); ``"none"``: raw sigmoid outputs. Non-trainable models
            (class prior, oracle) are never recalibrated.
        futures: labels per training reference -> rescan pair: 1 is the written rescan only;
            K > 1 adds K - 1 further outcomes drawn from the synthetic generator's change
            process (:mod:`vsg_sim.learning.sampled_outcomes`; needs ``train(futures=...)``). Pairs with
            a rescan as source, validation and test keep their one realised outcome.
        future_weight: ``"pair"`` (default): the K futures of a pair share its weight (1/K
            each; the loss sees the pair's average label, batches hold ``batch_size`` pairs);
            ``"future"``: every future counts as a pair of its own. Validation reference pairs
            get the same K futures, each counted (early stopping and calibration see them).
        pairs: ``"all"`` (default) ordered scan pairs of the training scenes, or only the
            ``"reference"`` -> rescan pairs (the pairs futures exist for).
    """

    model: str = "deltavsg"
    model_kwargs: Mapping[str, Any] = field(default_factory=dict)
    embedding: EmbeddingConfig = field(default_factory=EmbeddingConfig)
    labels: LabelConfig = field(default_factory=LabelConfig)
    epochs: int = 30
    batch_size: int = 16
    lr: float = 3e-3
    weight_decay: float = 0.0
    gamma: float = 0.5
    pos_weight: PosWeight = "sqrt"
    sampling: Sampling = "uniform"
    patience: int = 6
    validation_fraction: float = 0.15
    seed: int = 0
    calibration: Calibration = "platt"
    futures: int = 1
    future_weight: FutureWeight = "pair"
    pairs: PairSet = "all"

    def __post_init__(self) -> None:
        model_class(self.model)  # raises with suggestions
        for name in ("epochs", "batch_size", "patience", "futures"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise TrainingError(f"TrainConfig.{name} must be a positive integer, got {v!r}")
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise TrainingError(f"TrainConfig.lr must be > 0, got {self.lr!r}")
        if not (math.isfinite(self.weight_decay) and self.weight_decay >= 0):
            raise TrainingError(f"TrainConfig.weight_decay must be >= 0, got {self.weight_decay!r}")
        if not (math.isfinite(self.gamma) and self.gamma >= 0):
            raise TrainingError(f"TrainConfig.gamma must be >= 0, got {self.gamma!r}")
        if self.pos_weight not in POS_WEIGHTS:
            raise TrainingError(suggest(str(self.pos_weight), list(POS_WEIGHTS), "pos_weight"))
        if self.sampling not in SAMPLINGS:
            raise TrainingError(suggest(str(self.sampling), list(SAMPLINGS), "sampling"))
        if self.future_weight not in FUTURE_WEIGHTS:
            raise TrainingError(
                suggest(str(self.future_weight), list(FUTURE_WEIGHTS), "future_weight")
            )
        if self.pairs not in PAIR_SETS:
            raise TrainingError(suggest(str(self.pairs), list(PAIR_SETS), "pairs"))
        if self.calibration not in CALIBRATIONS:
            raise TrainingError(suggest(str(self.calibration), list(CALIBRATIONS), "calibration"))
        if not 0.0 < self.validation_fraction < 1.0:
            raise TrainingError(
                f"TrainConfig.validation_fraction must lie in (0, 1), got {self.validation_fraction}"
            )
        if not isinstance(self.embedding, EmbeddingConfig):
            raise TrainingError("TrainConfig.embedding must be an EmbeddingConfig")
        if not isinstance(self.labels, LabelConfig):
            raise TrainingError("TrainConfig.labels must be a LabelConfig")
        object.__setattr__(self, "model_kwargs", dict(self.model_kwargs))

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["model_kwargs"] = dict(self.model_kwargs)
        return d

    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> TrainConfig:
        d = dict(d)
        known = {f.name for f in dataclasses.fields(TrainConfig)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise TrainingError(f"unknown TrainConfig fields {unknown}")
        if "embedding" in d:
            d["embedding"] = EmbeddingConfig(**d["embedding"])
        if "labels" in d:
            d["labels"] = LabelConfig(**d["labels"])
        return TrainConfig(**d)


# ---------------------------------------------------------------------------------------------
# Loss
# ---------------------------------------------------------------------------------------------
def focal_loss(
    logits: Tensor,
    target: Tensor,
    mask: Tensor,
    gamma: float = 0.5,
    pos_weight: Tensor | None = None,
) -> Tensor:
    """Masked focal loss (module docstring), mean per variability, then over variabilities.

    Args:
        logits: (N, V) raw scores.
        target: (N, V) 0/1 labels.
        mask: (N, V) 1 where the label is defined.
        gamma: focusing parameter >= 0.
        pos_weight: (V,) weight of positive entries (default 1).

    Returns:
        a scalar; variabilities without any defined entry in the batch contribute 0.
    """
    logp = F.logsigmoid(logits)
    log1mp = F.logsigmoid(-logits)
    w = torch.ones(logits.shape[1]) if pos_weight is None else pos_weight
    if gamma == 0:
        pos_term, neg_term = logp, log1mp
    else:
        # (1 - p)^gamma = exp(gamma log(1 - p)): finite gradients even where p rounds to 1
        pos_term = torch.exp(gamma * log1mp) * logp
        neg_term = torch.exp(gamma * logp) * log1mp
    loss = -(w * target * pos_term + (1 - target) * neg_term) * mask
    per_var = loss.sum(0) / mask.sum(0).clamp_min(1.0)
    return per_var.mean()


def positive_weights(graphs: Sequence[Data], mode: PosWeight) -> Tensor:
    """(3,) positive-class weights from TRAINING graphs: n_neg / n_pos (or its root, or 1)."""
    if mode == "none":
        return torch.ones(3)
    pos = torch.zeros(3)
    cnt = torch.zeros(3)
    for g in graphs:
        pos += (g.y * g.mask).sum(0)
        cnt += g.mask.sum(0)
    w = (cnt - pos) / pos.clamp_min(1.0)
    w = torch.where(pos > 0, w, torch.ones(3)).clamp_min(1e-3)
    return w.sqrt() if mode == "sqrt" else w


# ---------------------------------------------------------------------------------------------
# Training
# ---------------------------------------------------------------------------------------------
@dataclass
class TrainResult:
    """A trained model with everything a checkpoint needs.

    Attributes:
        history: one dict per epoch (``epoch``, ``loss``, ``val_auroc``, ``seconds``).
        thresholds: per-variability thresholds maximising validation F1.
        validation: the :func:`vsg_sim.learning.evaluation.report` of the best epoch on validation.
    """

    model: ChangeModel
    spec: EmbeddingSpec
    config: TrainConfig
    taxonomy_digest: str
    history: list[dict[str, float]]
    best_epoch: int
    thresholds: tuple[float, float, float]
    validation: dict[str, Any]
    seconds: float
    pos_weight: list[float]
    splits: Splits | None = None
    num_train_pairs: int = 0


@dataclass(frozen=True)
class _Group:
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


def _group(graphs: Sequence[Data], groups: Sequence[int] | None) -> list[_Group]:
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
            _Group(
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


def _batches(groups: Sequence[_Group], order: Sequence[int], batch_size: int) -> list[list[int]]:
    """Consecutive groups of ``order`` until each batch holds >= ``batch_size`` pairs."""
    out: list[list[int]] = []
    cur: list[int] = []
    pairs = 0.0
    for g in order:
        cur.append(g)
        pairs += groups[g].pairs
        if pairs >= batch_size - 1e-9:  # futures carry fractions of a pair
            out.append(cur)
            cur, pairs = [], 0.0
    if cur:
        out.append(cur)
    return out


def _forward_groups(model: ChangeModel, groups: Sequence[_Group]) -> tuple[Tensor, Tensor, Tensor]:
    """Logits of every stacked label row of ``groups``: (R, 3) logits, labels and masks."""
    batch = collate_graphs([g.graph for g in groups])
    logits = model(batch)
    rows = torch.cat([batch.ptr[k] + g.rows for k, g in enumerate(groups)])
    y = torch.cat([g.y for g in groups])
    mask = torch.cat([g.mask for g in groups])
    return logits[rows], y, mask


def fit_graphs(
    model: ChangeModel,
    train_graphs: Sequence[Data],
    val_graphs: Sequence[Data],
    config: TrainConfig,
    progress: bool = False,
    log: Callable[[str], None] | None = None,
    train_groups: Sequence[int] | None = None,
    val_groups: Sequence[int] | None = None,
) -> tuple[list[dict[str, float]], int, list[float]]:
    """Train ``model`` in place on labelled graphs (seeded by ``config.seed``).

    Pairs with the same source scan have the same input graph, so the model's output is the
    same for all of them. ``train_groups`` / ``val_groups`` (one id per graph; equal ids =
    same source graph) let the loop run the model ONCE per source graph and score all its
    pairs' labels, which gives the same loss as pair-level batches at a fraction of the cost.
    An epoch visits every source graph once in a seeded random order; a batch gathers source
    graphs until it holds ``batch_size`` pairs. With ``sampling="positives"`` source graphs are
    drawn with replacement, with probability proportional to their pairs' 1 + positives.

    Non-trainable models (class prior, oracle) are fitted with ``fit_statistics`` only.
    The best state (validation mean AUROC) is loaded back at the end.

    Returns:
        (history, best epoch (0 for non-trainable models), positive weights).
    """
    if not train_graphs:
        raise TrainingError("no training graphs")
    if not val_graphs:
        raise TrainingError("no validation graphs")
    w = positive_weights(train_graphs, config.pos_weight)
    model.fit_statistics(list(train_graphs))
    if not type(model).trainable:
        return [], 0, w.tolist()
    from tqdm.auto import tqdm

    gen = torch.Generator().manual_seed(config.seed)
    groups = _group(train_graphs, train_groups)
    val = _group(val_graphs, val_groups)
    val_chunks = [list(range(i, min(i + 64, len(val)))) for i in range(0, len(val), 64)]
    history: list[dict[str, float]] = []
    best, best_epoch, best_state, bad = -math.inf, 0, None, 0
    weights = torch.tensor([g.pairs + g.positives for g in groups])
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(config.seed)
        model.reset_parameters()
        model.set_calibration(None)  # raw logits while training; fitted afterwards
        opt = torch.optim.Adam(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
        bar = tqdm(
            range(1, config.epochs + 1),
            desc=f"train {model.name}",
            disable=not progress,
            unit="epoch",
            leave=False,
        )
        for epoch in bar:
            t0 = time.perf_counter()
            model.train()
            if config.sampling == "positives":
                order = torch.multinomial(weights, len(groups), replacement=True, generator=gen)
            else:
                order = torch.randperm(len(groups), generator=gen)
            total, steps = 0.0, 0
            for chunk in _batches(groups, order.tolist(), config.batch_size):
                opt.zero_grad(set_to_none=True)
                logits, y, mask = _forward_groups(model, [groups[g] for g in chunk])
                loss = focal_loss(logits, y, mask, config.gamma, w)
                loss.backward()
                opt.step()
                total += float(loss.detach())
                steps += 1
            val_auc = _val_auroc(model, val, val_chunks)
            rec = {
                "epoch": epoch,
                "loss": total / max(steps, 1),
                "val_auroc": val_auc,
                "seconds": time.perf_counter() - t0,
            }
            history.append(rec)
            bar.set_postfix(loss=f"{rec['loss']:.4f}", val_auroc=f"{val_auc:.4f}")
            if log is not None:
                log(
                    f"epoch {epoch:3d}  loss {rec['loss']:.4f}  val mean AUROC {val_auc:.4f}  "
                    f"({rec['seconds']:.1f} s)"
                )
            if val_auc > best + 1e-4 or best_state is None:
                best, best_epoch, bad = val_auc, epoch, 0
                best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
            else:
                bad += 1
                if bad >= config.patience:
                    break
        bar.close()
    if best_state is not None:
        model.load_state_dict(best_state)
    model.eval()
    return history, best_epoch, w.tolist()


@torch.no_grad()
def _val_auroc(model: ChangeModel, groups: Sequence[_Group], chunks: Sequence[list[int]]) -> float:
    model.eval()
    probs, ys, masks = [], [], []
    for chunk in chunks:
        logits, y, mask = _forward_groups(model, [groups[g] for g in chunk])
        probs.append(torch.sigmoid(logits).double().numpy())
        ys.append(y.numpy() > 0.5)
        masks.append(mask.numpy() > 0.5)
    v = mean_auroc(Predictions(np.concatenate(probs), np.concatenate(ys), np.concatenate(masks)))
    return v if math.isfinite(v) else 0.0


def source_groups(keys: Sequence[PairKey]) -> list[int]:
    """One id per pair, equal for pairs with the same source scan."""
    index: dict[tuple[str, str], int] = {}
    return [index.setdefault((k.scene_id, k.source_id), len(index)) for k in keys]


def train(
    dataset: Dataset,
    taxonomy: Taxonomy,
    config: TrainConfig | None = None,
    *,
    progress: bool = False,
    log: Callable[[str], None] | None = None,
    max_train_pairs: int | None = None,
    futures: SampledOutcomes | None = None,
) -> TrainResult:
    """Train ``config.model`` on ``dataset`` (see the module docstring for the pipeline).

    Args:
        dataset: the data set (its class ids refer to ``taxonomy``).
        taxonomy: the taxonomy the data set was read with.
        progress: show a tqdm bar per epoch.
        log: called with one line per epoch and per stage.
        max_train_pairs: keep a seeded random subset (``config.seed``) of this many training
            pairs, in their original order (smoke tests, ``experiments --quick``).
        futures: further outcomes of the training reference -> rescan pairs
            (:func:`vsg_sim.learning.sampled_outcomes.load_sampled_outcomes`); needed when ``config.futures > 1``,
            of which the first ``config.futures - 1`` are used.
    """
    config = config or TrainConfig()
    if dataset.taxonomy_digest and dataset.taxonomy_digest != taxonomy.digest():
        raise TrainingError(
            "the data set was read with another taxonomy than the one given; pass the same one"
        )
    t0 = time.perf_counter()
    say = log or (lambda _msg: None)
    splits = make_splits(dataset, config.validation_fraction, config.seed)
    spec = fit_embedding(split_scans(splits.train), taxonomy, config.embedding)
    train_graphs, train_keys = scene_graphs(
        splits.train, spec, config.labels, reference_source_only=config.pairs == "reference"
    )
    if max_train_pairs is not None and max_train_pairs < len(train_graphs):
        keep = np.sort(
            np.random.default_rng(config.seed).choice(
                len(train_graphs), size=max(max_train_pairs, 1), replace=False
            )
        )
        train_graphs = [train_graphs[i] for i in keep]
        train_keys = [train_keys[i] for i in keep]
    n_pairs = len(train_graphs)
    if config.futures > 1:
        if futures is None:
            raise TrainingError(
                f"TrainConfig.futures={config.futures} needs the generator's futures: pass "
                "futures=vsg_sim.learning.sampled_outcomes.load_sampled_outcomes(root, K - 1, seed)"
            )
        train_graphs, train_keys = attach_sampled_outcomes(
            train_graphs, train_keys, futures, config.futures, config.future_weight
        )
    val_graphs, val_keys = scene_graphs(splits.validation, spec, config.labels)
    if config.futures > 1 and futures is not None:
        # every future a pair of its own: early stopping and calibration see K outcomes
        val_graphs, val_keys = attach_sampled_outcomes(
            val_graphs, val_keys, futures, config.futures, "future"
        )
    say(
        f"{len(splits.train)} train / {len(splits.validation)} validation / {len(splits.test)} "
        f"test scenes{' (validation held out of train)' if splits.held_out_from_train else ''}; "
        f"{n_pairs} train pairs"
        + (f" ({len(train_graphs)} labelled futures)" if config.futures > 1 else "")
        + f", {len(val_graphs)} validation pairs"
        + (" (with futures)" if config.futures > 1 else "")
        + "; "
        f"tau {spec.tau_m:.2f} m; node dim {spec.node_dim}, edge dim {spec.edge_dim} "
        f"({time.perf_counter() - t0:.1f} s)"
    )
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(config.seed)
        model = build_model(config.model, spec.layout, **config.model_kwargs)
    history, best_epoch, w = fit_graphs(
        model,
        train_graphs,
        val_graphs,
        config,
        progress,
        log,
        train_groups=source_groups(train_keys),
        val_groups=source_groups(val_keys),
    )
    logits, y, mask, gid = predict_logits(model, val_graphs)
    if config.calibration == "platt" and type(model).trainable:
        calibration = fit_platt(logits, y, mask)
        model.set_calibration(calibration)
        logits = logits * calibration[0] + calibration[1]  # what the model now outputs
        say(f"calibration (Platt, validation): {describe(calibration, VARIABILITIES)}")
    val_preds = predictions_from_logits(logits, y, mask, gid)
    thresholds = choose_thresholds(val_preds)
    return TrainResult(
        model=model,
        spec=spec,
        config=config,
        taxonomy_digest=taxonomy.digest(),
        history=history,
        best_epoch=best_epoch,
        thresholds=thresholds,
        validation=report(val_preds, thresholds),
        seconds=time.perf_counter() - t0,
        pos_weight=w,
        splits=splits,
        num_train_pairs=n_pairs,
    )
