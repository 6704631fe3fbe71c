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

:class:`TrainConfig` and its option names live in :mod:`vsg_sim.learning.training_config`;
this module re-exports them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor
from torch_geometric.data import Data

from vsg_sim.data.perception import perception_config
from vsg_sim.data.scene import Dataset
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.learning.calibration import describe, fit_platt
from vsg_sim.learning.dataset import (
    PairKey,
    Splits,
    TrainingError,
    make_splits,
    scene_graphs,
    split_scans,
)
from vsg_sim.learning.embedding import VARIABILITIES, EmbeddingSpec, collate_graphs, fit_embedding
from vsg_sim.learning.graph_groups import Group as _Group
from vsg_sim.learning.graph_groups import group_graphs as _group
from vsg_sim.learning.inference import predict_logits, predictions_from_logits
from vsg_sim.learning.metrics import Predictions, choose_thresholds, mean_auroc, report
from vsg_sim.learning.models import ChangeModel, build_model
from vsg_sim.learning.perceived_training import PERCEIVED, PerceivedData, perceived_training_data
from vsg_sim.learning.sampled_outcomes import attach_sampled_outcomes
from vsg_sim.learning.training_config import (
    CALIBRATIONS,
    FUTURE_WEIGHTS,
    PAIR_SETS,
    POS_WEIGHTS,
    SAMPLINGS,
    Calibration,
    FutureWeight,
    PairSet,
    PosWeight,
    Sampling,
    TrainConfig,
)
from vsg_sim.learning.training_progress import (
    EpochLoop,
    TrainingProgress,
    loop_state,
    restore_loop,
)
from vsg_sim.synth.sampled_outcomes import SampledOutcomes

__all__ = [
    "CALIBRATIONS",
    "FUTURE_WEIGHTS",
    "PAIR_SETS",
    "POS_WEIGHTS",
    "SAMPLINGS",
    "Calibration",
    "FutureWeight",
    "PairSet",
    "PosWeight",
    "Sampling",
    "TrainConfig",
    "TrainResult",
    "fit_graphs",
    "focal_loss",
    "positive_weights",
    "source_groups",
    "train",
]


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


def _epoch_order(groups: Sequence[_Group], sampling: Sampling, gen: torch.Generator) -> list[int]:
    """The source graphs of one epoch: a seeded permutation, or (``"positives"``) a draw with
    replacement weighted by the pairs' 1 + positives."""
    if sampling == "positives":
        weights = torch.tensor([g.pairs + g.positives for g in groups])
        order = torch.multinomial(weights, len(groups), replacement=True, generator=gen)
    else:
        order = torch.randperm(len(groups), generator=gen)
    return list(order.tolist())


def _train_epoch(
    model: ChangeModel,
    opt: torch.optim.Optimizer,
    groups: Sequence[_Group],
    order: Sequence[int],
    config: TrainConfig,
    pos_weight: Tensor,
) -> float:
    """One pass of Adam steps over ``order``; returns the mean batch loss."""
    model.train()
    total, steps = 0.0, 0
    for chunk in _batches(groups, order, config.batch_size):
        opt.zero_grad(set_to_none=True)
        logits, y, mask = _forward_groups(model, [groups[g] for g in chunk])
        loss = focal_loss(logits, y, mask, config.gamma, pos_weight)
        loss.backward()
        opt.step()
        total += float(loss.detach())
        steps += 1
    return total / max(steps, 1)


def fit_graphs(
    model: ChangeModel,
    train_graphs: Sequence[Data],
    val_graphs: Sequence[Data],
    config: TrainConfig,
    progress: bool = False,
    log: Callable[[str], None] | None = None,
    train_groups: Sequence[int] | None = None,
    val_groups: Sequence[int] | None = None,
    checkpoints: TrainingProgress | None = None,
    epoch_groups: Callable[[int], list[_Group]] | None = None,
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
    The best state (validation mean AUROC) is loaded back at the end. ``checkpoints`` saves
    the loop's state after every epoch and, when resuming, continues from the saved one
    (:mod:`vsg_sim.learning.training_progress`): the result is the uninterrupted run's.
    ``epoch_groups`` (epoch -> groups, :mod:`vsg_sim.learning.perceived_training`) replaces
    the training groups every epoch; ``train_graphs`` then only feed the positive weights
    and ``fit_statistics``.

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
    groups = _group(train_graphs, train_groups) if epoch_groups is None else []
    val = _group(val_graphs, val_groups)
    val_chunks = [list(range(i, min(i + 64, len(val)))) for i in range(0, len(val), 64)]
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(config.seed)
        model.reset_parameters()
        model.set_calibration(None)  # raw logits while training; fitted afterwards
        opt = torch.optim.Adam(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
        saved = checkpoints.start() if checkpoints is not None else None
        # after every draw above: the saved states (if any) replace them
        loop = restore_loop(saved, model, opt, gen, config.patience)
        bar = tqdm(
            loop.epochs(config.epochs),
            desc=f"train {model.name}",
            disable=not progress,
            unit="epoch",
            leave=False,
        )
        for epoch in bar:
            t0 = time.perf_counter()
            groups = groups if epoch_groups is None else epoch_groups(epoch)
            order = _epoch_order(groups, config.sampling, gen)
            loss = _train_epoch(model, opt, groups, order, config, w)
            val_auc = _val_auroc(model, val, val_chunks)
            _record(loop, epoch, loss, val_auc, time.perf_counter() - t0, bar, log)
            stop = loop.best.update(model, val_auc, epoch)
            loop.done = stop or epoch == config.epochs
            if checkpoints is not None:
                checkpoints.save(loop_state(loop, epoch, model, opt, gen))
            if stop:
                break
        bar.close()
    if loop.best.state is not None:
        model.load_state_dict(loop.best.state)
    model.eval()
    return loop.history, loop.best.epoch, w.tolist()


def _record(
    loop: EpochLoop,
    epoch: int,
    loss: float,
    val_auc: float,
    seconds: float,
    bar: Any,
    log: Callable[[str], None] | None,
) -> None:
    """An epoch's history entry, progress bar and log line."""
    loop.history.append({"epoch": epoch, "loss": loss, "val_auroc": val_auc, "seconds": seconds})
    bar.set_postfix(loss=f"{loss:.4f}", val_auroc=f"{val_auc:.4f}")
    if log is not None:
        log(f"epoch {epoch:3d}  loss {loss:.4f}  val mean AUROC {val_auc:.4f}  ({seconds:.1f} s)")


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


@dataclass(frozen=True)
class _TrainingData:
    """The fitted embedding and the labelled graphs of one run, with their pairs.

    ``train_graphs`` / ``val_graphs`` hold one graph per labelled outcome (with ``futures``,
    K per reference pair), ``train_keys`` / ``val_keys`` their pairs; ``num_train_pairs`` is
    the number of training scan pairs before futures were attached.
    """

    spec: EmbeddingSpec
    train_graphs: list[Data]
    train_keys: list[PairKey]
    val_graphs: list[Data]
    val_keys: list[PairKey]
    num_train_pairs: int


def _training_data(
    splits: Splits,
    taxonomy: Taxonomy,
    config: TrainConfig,
    max_train_pairs: int | None,
    futures: SampledOutcomes | None,
) -> _TrainingData:
    """Fit the embedding on the training scans, then label the training (a seeded subset of
    ``max_train_pairs``, plus futures) and validation pairs (:func:`train`)."""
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
    return _TrainingData(spec, train_graphs, train_keys, val_graphs, val_keys, n_pairs)


def _describe_data(splits: Splits, data: _TrainingData | PerceivedData, config: TrainConfig) -> str:
    """One line on the splits, the pairs and the embedding (the run's first log line)."""
    spec = data.spec
    return (
        f"{len(splits.train)} train / {len(splits.validation)} validation / {len(splits.test)} "
        f"test scenes{' (validation held out of train)' if splits.held_out_from_train else ''}; "
        f"{data.num_train_pairs} train pairs"
        + (
            f" ({len(data.train_graphs)} labelled futures)"
            if config.futures > 1 and isinstance(data, _TrainingData)
            else ""
        )
        + f", {len(data.val_graphs)} validation pairs"
        + (" (with futures)" if config.futures > 1 else "")
        + "; "
        f"tau {spec.tau_m:.2f} m; node dim {spec.node_dim}, edge dim {spec.edge_dim}"
    )


def _calibrated_predictions(
    model: ChangeModel, val_graphs: Sequence[Data], config: TrainConfig, say: Callable[[str], None]
) -> Predictions:
    """Validation predictions of the trained model, after fitting its Platt calibration on
    them (``config.calibration == "platt"``, trainable models only)."""
    logits, y, mask, gid = predict_logits(model, val_graphs)
    if config.calibration == "platt" and type(model).trainable:
        calibration = fit_platt(logits, y, mask)
        model.set_calibration(calibration)
        logits = logits * calibration[0] + calibration[1]  # what the model now outputs
        say(f"calibration (Platt, validation): {describe(calibration, VARIABILITIES)}")
    return predictions_from_logits(logits, y, mask, gid)


def train(
    dataset: Dataset,
    taxonomy: Taxonomy,
    config: TrainConfig | None = None,
    *,
    progress: bool = False,
    log: Callable[[str], None] | None = None,
    max_train_pairs: int | None = None,
    futures: SampledOutcomes | None = None,
    checkpoints: TrainingProgress | None = None,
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
        checkpoints: the run's epoch checkpoints (:mod:`vsg_sim.learning.training_progress`):
            saved after every epoch; with ``resume`` the run continues from the last one.
    """
    config = config or TrainConfig()
    if dataset.taxonomy_digest and dataset.taxonomy_digest != taxonomy.digest():
        raise TrainingError(
            "the data set was read with another taxonomy than the one given; pass the same one"
        )
    t0 = time.perf_counter()
    say = log or (lambda _msg: None)
    splits = make_splits(dataset, config.validation_fraction, config.seed)
    data: _TrainingData | PerceivedData
    if perception_config(config.perception).is_identity:
        data = _training_data(splits, taxonomy, config, max_train_pairs, futures)
    else:
        spec = fit_embedding(split_scans(splits.train), taxonomy, config.embedding)
        data = perceived_training_data(
            splits.train, splits.validation, spec, taxonomy, config, max_train_pairs, futures
        )
        say(f"perception {config.perception!r} (seed {config.perception_seed}): {PERCEIVED}")
    say(f"{_describe_data(splits, data, config)} ({time.perf_counter() - t0:.1f} s)")
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(config.seed)
        model = build_model(config.model, data.spec.layout, **config.model_kwargs)
    history, best_epoch, w = fit_graphs(
        model,
        data.train_graphs,
        data.val_graphs,
        config,
        progress,
        log,
        train_groups=source_groups(data.train_keys),
        val_groups=source_groups(data.val_keys),
        checkpoints=checkpoints,
        epoch_groups=data.epoch_groups if isinstance(data, PerceivedData) else None,
    )
    val_preds = _calibrated_predictions(model, data.val_graphs, config, say)
    thresholds = choose_thresholds(val_preds)
    return TrainResult(
        model=model,
        spec=data.spec,
        config=config,
        taxonomy_digest=taxonomy.digest(),
        history=history,
        best_epoch=best_epoch,
        thresholds=thresholds,
        validation=report(val_preds, thresholds),
        seconds=time.perf_counter() - t0,
        pos_weight=w,
        splits=splits,
        num_train_pairs=data.num_train_pairs,
    )
