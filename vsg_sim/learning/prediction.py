"""Prediction: a scene graph in, a Variable Scene Graph (per-object change probabilities) out.

>>> from vsg_sim.learning.prediction import Predictor
>>> vsg = Predictor.from_checkpoint("assets/models/deltavsg_default.pt").predict(scan)
>>> vsg.probabilities  # (N, 3): state, position, instance change, rows = sorted instance ids

CLI::

    python -m vsg_sim.predict [DIR] --scan ID [--checkpoint C] [--json]

``DIR`` defaults to the embedded synthetic data set and ``--checkpoint`` to the shipped model in
``assets/models/``. Objects that carry no state value get state probability 0 (a state change
is undefined for them; the model is trained only where states exist).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from vsg_sim.data.assets import ASSETS_DIR
from vsg_sim.data.scene import Scan
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.learning.checkpoint import Checkpoint, CheckpointError, load_checkpoint
from vsg_sim.learning.embedding import VARIABILITIES, scan_graph
from vsg_sim.learning.inference import PredictionError

#: The shipped default checkpoint.
DEFAULT_CHECKPOINT = ASSETS_DIR / "models" / "deltavsg_default.pt"


@dataclass(frozen=True)
class VariableSceneGraph:
    """A scan's scene graph with per-object change probabilities.

    Attributes:
        scan: the input scene graph (node order: sorted instance ids).
        probabilities: (N, 3) float64, columns state, position, instance change.
        thresholds: the per-variability decision thresholds chosen on validation.
        model: the registry name of the model that predicted them.
    """

    scan: Scan
    probabilities: NDArray[np.float64]
    thresholds: tuple[float, float, float]
    model: str

    @property
    def instance_ids(self) -> NDArray[np.int64]:
        return self.scan.objects.instance_ids

    def probability(self, instance_id: int) -> NDArray[np.float64]:
        """(3,) probabilities of one object."""
        rows = np.flatnonzero(self.instance_ids == instance_id)
        if not len(rows):
            raise ValueError(f"scan {self.scan.scan_id}: no object {instance_id}")
        return self.probabilities[int(rows[0])]

    def any_change(self) -> NDArray[np.float64]:
        """(N,) probability of at least one change, treating the three as independent."""
        return 1.0 - np.prod(1.0 - self.probabilities, axis=1)

    def to_dict(self) -> dict[str, Any]:
        o = self.scan.objects
        return {
            "scan_id": self.scan.scan_id,
            "model": self.model,
            "thresholds": dict(zip(VARIABILITIES, self.thresholds, strict=True)),
            "objects": [
                {
                    "id": int(o.instance_ids[k]),
                    "label": o.labels[k],
                    **{
                        v: round(float(self.probabilities[k, j]), 6)
                        for j, v in enumerate(VARIABILITIES)
                    },
                }
                for k in range(len(o))
            ],
        }


class Predictor:
    """A loaded checkpoint ready to predict (eval mode, no gradients)."""

    def __init__(self, checkpoint: Checkpoint) -> None:
        if type(checkpoint.model).needs_truth:
            raise CheckpointError(
                f"model {checkpoint.model.name!r} needs the generator's true probabilities and "
                "cannot predict on a plain scan"
            )
        self.checkpoint = checkpoint
        self.model = checkpoint.model.eval()
        self.spec = checkpoint.spec

    @classmethod
    def from_checkpoint(
        cls, path: Path | str = DEFAULT_CHECKPOINT, taxonomy: Taxonomy | None = None
    ) -> Predictor:
        """Load and check a checkpoint (:func:`~vsg_sim.learning.checkpoint.load_checkpoint`).

        Args:
            taxonomy: the taxonomy of the data it will predict on (default: the project's,
                what :func:`~vsg_sim.data.reader.load_dataset` reads with by default); a
                checkpoint trained with another is refused.
        """
        path = Path(path)
        if not path.exists() and path == DEFAULT_CHECKPOINT:
            raise CheckpointError(
                f"{path}: the default checkpoint is missing; train one with "
                "`python -m vsg_sim.train --out assets/models/deltavsg_default.pt`"
            )
        return cls(load_checkpoint(path, taxonomy=taxonomy))

    def predict(self, scan: Scan, to_reference: np.ndarray | None = None) -> VariableSceneGraph:
        """Per-object change probabilities of ``scan`` (its objects, in its own frame).

        Args:
            to_reference: (4, 4) scan -> reference transform; only needed by checkpoints
                trained with ``edge_frame="reference"``.

        Raises:
            PredictionError: the model predicted NaN for an object.
        """
        graph = scan_graph(scan, self.spec, to_reference=to_reference)
        with torch.inference_mode():
            prob = torch.sigmoid(self.model(graph)).double().numpy()
        nan = np.isnan(prob).any(axis=1)
        if nan.any():  # checked before the state column is masked: NaN anywhere is an error
            raise PredictionError(
                f"scan {scan.scan_id}: the model predicted NaN for {int(nan.sum())} of "
                f"{len(prob)} objects (first: object {int(scan.objects.instance_ids[nan][0])}); "
                "its weights or the scan's features are not finite"
            )
        prob[~scan.objects.has_state(), 0] = 0.0
        return VariableSceneGraph(scan, prob, self.checkpoint.thresholds, self.model.name)


def format_vsg(vsg: VariableSceneGraph) -> str:
    lines = [f"scan {vsg.scan.scan_id} ({vsg.model}): change probabilities per object"]
    lines.append(f"{'id':>6s}  {'label':24s}" + "".join(f"{v:>10s}" for v in VARIABILITIES))
    o = vsg.scan.objects
    for k in range(len(o)):
        p = vsg.probabilities[k]
        lines.append(
            f"{int(o.instance_ids[k]):6d}  {o.labels[k][:24]:24s}"
            + "".join(f"{x:10.3f}" for x in p)
        )
    return "\n".join(lines)
