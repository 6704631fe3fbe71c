"""The registered entry point of ``VSGChangeDetection-v0``: the env plus the model's predictions.

``envs`` never imports the learning code; this factory sits above both. It turns a DeltaVSG
checkpoint into a :class:`~vsg_sim.envs.observation.VariabilitySource` (a scan in, ``(ids, (K, 3)
probabilities)`` out) and hands it to :class:`~vsg_sim.envs.change_detection.VSGChangeDetectionEnv`,
so that ``gymnasium.make("VSGChangeDetection-v0")`` observes the shipped model's predicted
variability by default (``variability=None`` switches it off).
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vsg_sim.data.scene import Scan
from vsg_sim.envs import vector as envs_vector
from vsg_sim.envs.batched import BatchedVectorEnv
from vsg_sim.envs.change_detection import VSGChangeDetectionEnv
from vsg_sim.envs.observation import VariabilitySource, VariabilityTable
from vsg_sim.envs.vector import MaskedVectorEnv

#: ``variability="default"``: the shipped DeltaVSG checkpoint.
DEFAULT = "default"


def _prediction_module() -> Any:
    """``vsg_sim.learning.prediction``, imported with torch's own import-time deprecation
    warnings silenced (``torch.jit.script`` inside torch_geometric): under
    ``warnings.simplefilter("error")`` they would make ``gymnasium.make`` fail."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"torch")
        from vsg_sim.learning import prediction
    return prediction


class PredictedVariability:
    """DeltaVSG's per-object change probabilities of a prior scan (its own frame).

    The checkpoint is loaded on first use (and again after unpickling: async vector workers
    and pickled envs do not carry the torch model).

    Args:
        checkpoint: a checkpoint file, or ``"default"`` for the shipped model.
    """

    def __init__(self, checkpoint: str | Path = DEFAULT) -> None:
        path = (
            _prediction_module().DEFAULT_CHECKPOINT
            if str(checkpoint) == DEFAULT
            else Path(checkpoint)
        )
        if str(checkpoint) != DEFAULT and not path.is_file():
            raise FileNotFoundError(f"variability checkpoint {path} does not exist")
        self.checkpoint = path
        self._predictor: Any = None

    def __call__(self, scan: Scan) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        if self._predictor is None:
            predictor = _prediction_module().Predictor
            self._predictor = predictor.from_checkpoint(self.checkpoint)
        vsg = self._predictor.predict(scan)
        return vsg.instance_ids, np.asarray(vsg.probabilities, dtype=np.float64)

    def __getstate__(self) -> dict[str, Any]:
        return {"checkpoint": self.checkpoint, "_predictor": None}

    def __repr__(self) -> str:
        return f"PredictedVariability({str(self.checkpoint)!r})"


def variability_source(
    variability: str | Path | VariabilitySource | None,
) -> VariabilitySource | None:
    """``None`` (off), ``"default"`` (shipped model), a checkpoint path, or a source as is."""
    if variability is None or variability is False:
        return None
    if isinstance(variability, str | Path):
        return PredictedVariability(variability)
    if callable(variability):
        return variability
    raise TypeError(
        "variability must be None, 'default', a checkpoint path or a callable scan -> "
        f"(ids, probabilities), got {type(variability).__name__}"
    )


def precompute_variability(
    variability: str | Path | VariabilitySource, **env_kwargs: Any
) -> VariabilityTable:
    """Predictions for every scan of the split the env would draw from, as one table.

    ``env_kwargs`` are the env's (``dataset``, ``config``, ``split`` ...): the data set and
    split are read exactly as the env reads them.
    """
    source = variability_source(variability)
    if source is None:
        raise ValueError("precompute_variability needs a source, got None")
    probe = VSGChangeDetectionEnv(**env_kwargs)
    scenes = probe.dataset.split(probe.config.split)
    return VariabilityTable(
        {scan.scan_id: source(scan) for scene in scenes for scan in scene.scans}
    )


def make_vector_env(
    num_envs: int = 1,
    variability: str | Path | VariabilitySource | None = DEFAULT,
    **kwargs: Any,
) -> MaskedVectorEnv | BatchedVectorEnv:
    """The registered ``vector_entry_point``: :func:`vsg_sim.envs.vector.make_vector_env` whose
    sub-envs observe ``variability``'s predictions, computed once here for the whole split
    (a :class:`~vsg_sim.envs.observation.VariabilityTable`: workers never load the model, and each
    scan is predicted once for all sub-envs). Other keywords as there (``vector_mode=``,
    ``autoreset_mode=``, ``context=``, the env's options)."""
    vector_keys = {"vector_mode", "autoreset_mode", "max_episode_steps", "context"}
    env_kwargs = {k: v for k, v in kwargs.items() if k not in vector_keys}
    table = None
    if variability_source(variability) is not None:
        assert variability is not None
        table = precompute_variability(variability, **env_kwargs)
    return envs_vector.make_vector_env(num_envs, variability=table, **kwargs)


def make_env(
    variability: str | Path | VariabilitySource | None = DEFAULT, **kwargs: Any
) -> VSGChangeDetectionEnv:
    """``VSGChangeDetectionEnv(**kwargs)`` observing ``variability``'s predictions.

    The entry point ``gymnasium.make("VSGChangeDetection-v0", ...)`` calls; every keyword of
    the env (``dataset``, ``config``, ``render_mode``, ``n=`` ...) passes through.
    """
    return VSGChangeDetectionEnv(variability=variability_source(variability), **kwargs)


def make_long_term_env(
    belief: str = "online",
    checkpoint: str | Path = DEFAULT,
    strengths: Any = None,
    **kwargs: Any,
) -> Any:
    """The entry point of ``gymnasium.make("VSGLongTerm-v0", visits=5, belief="online")``:
    :class:`vsg_sim.envs.long_term.VSGLongTermEnv` with the belief built here.

    ``belief``: ``"online"`` (DeltaVSG of ``checkpoint`` on the latest graph, updated by what
    the robot sensed), ``"static"`` (DeltaVSG on the graph each object first appeared in) or
    ``"history"`` (the observed frequencies only); ``strengths``: the prior strengths
    (default :data:`vsg_sim.learning.online.DEFAULT_STRENGTHS`, fitted on validation). Other
    keywords go to the env (``visits``, ``dataset``, ``n``, ``split``, the single-visit env's
    options)."""
    from vsg_sim.envs.long_term import VSGLongTermEnv
    from vsg_sim.learning.online import DEFAULT_STRENGTHS, VisitBelief

    predict = None if belief == "history" else PredictedVariability(checkpoint)
    return VSGLongTermEnv(VisitBelief(belief, predict, strengths or DEFAULT_STRENGTHS), **kwargs)


__all__ = [
    "DEFAULT",
    "PredictedVariability",
    "make_env",
    "make_long_term_env",
    "make_vector_env",
    "precompute_variability",
    "variability_source",
]
