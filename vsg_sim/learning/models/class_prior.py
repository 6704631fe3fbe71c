"""Non-learned baselines: the per-class change-rate prior and the Bayes oracle."""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor
from torch_geometric.data import Data

from vsg_sim.data.statistics import class_change_counts, smoothed_class_rates
from vsg_sim.learning.models.base import NUM_OUTPUTS, ChangeModel, ModelError, check_positive

_EPS = 1e-4


def _logit(p: Tensor) -> Tensor:
    p = p.clamp(_EPS, 1.0 - _EPS)
    return torch.log(p) - torch.log1p(-p)


class ClassPrior(ChangeModel):
    r"""Per-class change rates from the training split (what a robotics user tries first).

    For class group :math:`c` and variability :math:`v`, over the labelled (unmasked) training
    entries,

    .. math::
        \hat p_{cv} = \frac{k_{cv} + \alpha\, \bar p_v}{n_{cv} + \alpha},

    with :math:`k_{cv}` changes out of :math:`n_{cv}` labelled objects, :math:`\bar p_v` the
    overall training rate and :math:`\alpha` the smoothing strength (classes never seen in
    training get :math:`\bar p_v`; :func:`vsg_sim.data.statistics.smoothed_class_rates`, the
    formula the ``class_prior`` planner uses too). The output is
    :math:`\mathrm{logit}(\hat p_{c_i v})`.

    Args:
        num_classes: number of class groups (``FeatureLayout.num_groups``).
        smoothing: :math:`\alpha`, pseudo-counts towards the overall rate.

    Shapes:
        - **input:** ``Data`` with cls (N,) int64
        - **output:** (N, 3) logits
    """

    name = "class_prior"
    trainable = False
    rates: Tensor
    fitted: Tensor

    def __init__(self, num_classes: int, smoothing: float = 2.0) -> None:
        super().__init__()
        check_positive(num_classes=num_classes, smoothing=smoothing)
        self.hparams = {"num_classes": num_classes, "smoothing": smoothing}
        self.smoothing = smoothing
        self.register_buffer("rates", torch.full((num_classes, NUM_OUTPUTS), 0.5))
        self.register_buffer("fitted", torch.zeros((), dtype=torch.bool))

    def reset_parameters(self) -> None:
        self.rates.fill_(0.5)
        self.fitted.fill_(False)

    def fit_statistics(self, graphs: list[Data]) -> None:
        if not graphs:
            raise ModelError("class_prior needs training graphs to count change rates")
        k, n = class_change_counts(
            ((g.cls.numpy(), g.y.numpy(), g.mask.numpy()) for g in graphs),
            self.rates.shape[0],
            num_outputs=NUM_OUTPUTS,
            dtype=np.float32,
        )
        rates = smoothed_class_rates(torch.from_numpy(k), torch.from_numpy(n), self.smoothing)
        self.rates.copy_(rates)
        self.fitted.fill_(True)

    def forward(self, data: Data) -> Tensor:
        if not bool(self.fitted):
            raise ModelError("class_prior is not fitted; call fit_statistics(train_graphs)")
        if int(data.cls.max()) >= self.rates.shape[0]:
            raise ModelError(
                f"class id {int(data.cls.max())} outside the prior's {self.rates.shape[0]} classes"
            )
        return _logit(self.rates[data.cls])


class BayesOracle(ChangeModel):
    r"""Returns the synthetic generator's TRUE change probabilities (an upper bound).

    No predictor that sees only the source scan can beat it in expectation. Only synthetic
    reference->rescan pairs carry ``Data.p_true``; anything else raises :class:`ModelError`.

    Shapes:
        - **input:** ``Data`` with p_true (N, 3)
        - **output:** (N, 3) logits, :math:`\mathrm{logit}(p_{true})` clamped to
          :math:`[10^{-4}, 1 - 10^{-4}]`
    """

    name = "bayes_oracle"
    trainable = False
    needs_truth = True

    def __init__(self) -> None:
        super().__init__()
        self.hparams = {}

    def forward(self, data: Data) -> Tensor:
        p = getattr(data, "p_true", None)
        if p is None:
            raise ModelError(
                "bayes_oracle needs the generator's true probabilities (Data.p_true); only "
                "synthetic reference->rescan pairs have them"
            )
        return _logit(p)
