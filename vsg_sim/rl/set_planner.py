"""The set-pointer policy (:mod:`vsg_sim.rl.set_ppo`) as a planner, ``set_ppo``.

:class:`SetPPOPlanner` rebuilds the env's flat rows from the planner's arrays
(:func:`vsg_sim.envs.observation.flat_object_features`, the env's own function) and the
distances between the objects' viewpoints (``problem.distances[1:, 1:]``, capped as the
batched env's :meth:`~vsg_sim.envs.batched.BatchedVectorEnv.pairwise_distances`), runs the
network and takes the best unvisited object. It needs torch only; the registry lists it by
import path (``"vsg_sim.rl.set_planner:SetPPOPlanner"``). There is no shipped set policy:
it needs a checkpoint (the benchmark's ``--policy``, the RL evaluation's ``--policy``).
"""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any

import numpy as np

from vsg_sim.data.fileio import first_lines
from vsg_sim.data.taxonomy import Taxonomy, default_taxonomy
from vsg_sim.envs.observation import (
    ClassTables,
    capped_distances,
    flat_feature_names,
)
from vsg_sim.planners.base import Observation, Planner, PlanningProblem, RealisedChanges
from vsg_sim.planners.needs import Need
from vsg_sim.planners.tsp import TspConfig
from vsg_sim.rl.planner import PolicyError, flat_observation


def load_set_policy(path: Path | str) -> Any:
    """The :class:`~vsg_sim.rl.set_policy.SetPointerNetwork` of checkpoint ``path`` (as
    :func:`~vsg_sim.rl.set_ppo.save_checkpoint` writes it), in eval mode; loaded once per
    process per unchanged file. Raises :class:`~vsg_sim.rl.planner.PolicyError` naming the
    file and what is wrong."""
    path = Path(path)
    try:
        st = path.stat()
        stamp = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    except OSError:
        raise PolicyError(
            f"set policy {path} does not exist (train one: python -m vsg_sim.rl train-set "
            "--out DIR, then pass DIR/policy.pt)"
        ) from None
    return _load(path, stamp)


@functools.lru_cache(maxsize=4)
def _load(path: Path, stamp: tuple[str, int, int]) -> Any:
    import torch

    from vsg_sim.rl.set_policy import SetPointerNetwork, SetPolicyConfig
    from vsg_sim.rl.set_ppo import SET_POLICY_FORMAT

    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # RuntimeError, EOFError, UnpicklingError, OSError ...
        raise PolicyError(
            f"set policy {path}: cannot read it ({stamp[1]} bytes; truncated or not a "
            f"checkpoint): {first_lines(exc)}"
        ) from None
    if not isinstance(blob, dict) or blob.get("format") != SET_POLICY_FORMAT:
        got = blob.get("format") if isinstance(blob, dict) else type(blob).__name__
        raise PolicyError(
            f"set policy {path}: format {got!r}, this version reads {SET_POLICY_FORMAT!r} "
            "(a ppo policy.pt belongs to the 'ppo' planner)"
        )
    try:
        net = SetPointerNetwork(SetPolicyConfig(**blob["network"]))
        net.load_state_dict(blob["state_dict"])
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise PolicyError(
            f"set policy {path}: its weights do not fit the network it describes "
            f"({first_lines(exc)})"
        ) from None
    for name, tensor in net.state_dict().items():
        if tensor.is_floating_point() and not torch.isfinite(tensor).all():
            raise PolicyError(f"set policy {path}: weight {name} is not finite")
    expected = len(flat_feature_names(net.with_variability))
    if net.config.object_features != expected:
        raise PolicyError(
            f"set policy {path}: {net.config.object_features} features per object, this env "
            f"layout has {expected}"
        )
    net.meta = json.loads(blob.get("meta", "{}"))
    net.eval()
    return net


class SetPPOPlanner(Planner):
    """The trained set-pointer policy: picks the highest-scoring unvisited object.

    Args:
        policy: a checkpoint written by ``train-set`` (``policy.pt``: the validation-selected
            one); required.
        tsp_config: accepted for the runners' uniform call, unused.
        taxonomy: for the class encoding (default taxonomy).
        network: a :class:`~vsg_sim.rl.set_policy.SetPointerNetwork` instead of a file.
    """

    name = "set_ppo"
    label = "set-pointer PPO policy"
    colour = "#17becf"  # cyan
    needs = frozenset({Need.MODEL_PROBABILITIES, Need.POLICY})

    def __init__(
        self,
        policy: Path | str | None = None,
        tsp_config: TspConfig | None = None,
        taxonomy: Taxonomy | None = None,
        network: Any = None,
    ) -> None:
        super().__init__()
        if network is None:
            self.check_policy(policy)
        self.network = network if network is not None else load_set_policy(policy)  # type: ignore[arg-type]
        self.tables = ClassTables.of(taxonomy or default_taxonomy())
        self._pairwise: np.ndarray | None = None

    @staticmethod
    def check_policy(policy: Path | str | None) -> None:
        """Raise :class:`~vsg_sim.rl.planner.PolicyError` now if ``policy`` is unusable."""
        if policy is None:
            raise PolicyError(
                "the set_ppo planner needs a checkpoint (there is no shipped one): pass "
                "--policy DIR/policy.pt from python -m vsg_sim.rl train-set"
            )
        load_set_policy(policy)

    @property
    def needs_predictions(self) -> bool:
        return bool(self.network.with_variability)

    def _reset(self, problem: PlanningProblem, realised: RealisedChanges | None) -> None:
        self._pairwise = capped_distances(problem.distances[1:, 1:]).astype(np.float32)

    def scores(self, observation: Observation) -> np.ndarray:
        """(N,) the network's logits for every object (before masking)."""
        import torch

        flat = flat_observation(self.problem, observation, self.tables, self.needs_predictions)
        assert self._pairwise is not None  # reset() first
        with torch.no_grad():
            logits, _ = self.network(
                torch.from_numpy(flat)[None, :], torch.from_numpy(self._pairwise)[None]
            )
        return np.asarray(logits[0].numpy(), dtype=np.float64)

    def _next_target(self, observation: Observation) -> int | None:
        allowed = ~observation.visited & ~self.problem.structural
        if not allowed.any():
            return None
        scores = np.where(allowed, self.scores(observation), -np.inf)
        return int(np.argmax(scores))


__all__ = ["SetPPOPlanner", "load_set_policy"]
