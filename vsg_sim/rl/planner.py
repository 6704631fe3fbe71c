"""The trained policy as a planner, ``ppo``.

:class:`PPOPlanner` rebuilds the env's flat observation rows from the planner's arrays alone
(:func:`vsg_sim.envs.observation.flat_object_features`: the same function the env uses), runs the
object-set network and takes the best unvisited object. It needs torch only (the weights are
a plain ``state_dict``). The planner registry lists it by import path
(``"vsg_sim.rl.planner:PPOPlanner"``), so the benchmark and every worker process find it
without importing this package first.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any

import numpy as np

from vsg_sim.data.assets import DEFAULT_POLICY
from vsg_sim.data.fileio import first_lines
from vsg_sim.data.taxonomy import Taxonomy, default_taxonomy
from vsg_sim.envs.observation import ClassTables, flat_feature_names, flat_object_features
from vsg_sim.planners.base import Observation, Planner, PlanningProblem, RealisedChanges
from vsg_sim.planners.needs import Need
from vsg_sim.planners.tsp import TspConfig
from vsg_sim.rl.training import POLICY_FORMAT


class PolicyError(ValueError):
    """A policy file that cannot be used; names the file and what is wrong."""


def load_policy(path: Path | str = DEFAULT_POLICY) -> Any:
    """The :class:`~vsg_sim.rl.policy.ObjectSetNetwork` of ``path`` (its card ``.json`` beside
    it, as :func:`~vsg_sim.rl.training.train_ppo` writes them), in eval mode.

    A planner is built per episode: the network of an unchanged file is loaded once per
    process (keyed by the path, sizes and modification times of it and its card) and shared
    (it is only evaluated)."""
    path = Path(path)
    stamp = tuple(_stamp(f) for f in (path, path.with_suffix(".json")))
    return _load_policy(path, stamp)


def _stamp(path: Path) -> tuple[str, int, int]:
    try:
        st = path.stat()
        return str(path.resolve()), st.st_size, st.st_mtime_ns
    except OSError:
        return str(path), -1, -1


@functools.lru_cache(maxsize=4)
def _load_policy(path: Path, stamp: tuple[tuple[str, int, int], ...]) -> Any:
    import torch

    from vsg_sim.rl.policy import ObjectSetNetwork

    path = Path(path)
    card_path = path.with_suffix(".json")
    if not path.is_file():
        raise PolicyError(f"policy {path} does not exist (train one: python -m vsg_sim.rl train)")
    if not card_path.is_file():
        raise PolicyError(f"policy {path}: its card {card_path.name} is missing beside it")
    try:
        card = json.loads(card_path.read_text())
        net_cfg = card["network"]
        if card.get("format") != POLICY_FORMAT:
            raise PolicyError(
                f"policy {path}: format {card.get('format')!r}, this version reads {POLICY_FORMAT}"
            )
        net = ObjectSetNetwork(
            int(net_cfg["object_features"]),
            bool(net_cfg["with_variability"]),
            int(net_cfg["hidden"]),
        )
    except PolicyError:
        raise
    except (OSError, KeyError, TypeError, ValueError) as exc:
        raise PolicyError(f"policy {path}: its card {card_path.name} is unusable ({exc})") from None
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises RuntimeError, EOFError, UnpicklingError, OSError ...
        raise PolicyError(
            f"policy {path}: cannot read its weights ({path.stat().st_size} bytes; truncated or "
            f"not a policy file): {first_lines(exc)}"
        ) from None
    try:
        net.load_state_dict(state)
    except (TypeError, KeyError, RuntimeError) as exc:  # another network, or not a state dict
        raise PolicyError(
            f"policy {path}: its weights do not fit the network its card describes ("
            f"{first_lines(exc)})"
        ) from None
    for name, tensor in net.state_dict().items():
        if not torch.isfinite(tensor).all():
            raise PolicyError(f"policy {path}: weight {name} is not finite")
    if len(flat_feature_names(net.with_variability)) != net.object_features:
        raise PolicyError(
            f"policy {path}: {net.object_features} features per object, this env layout has "
            f"{len(flat_feature_names(net.with_variability))}"
        )
    net.eval()
    return net


def flat_observation(
    problem: PlanningProblem, observation: Observation, tables: Any, with_predictions: bool
) -> np.ndarray:
    """(N * F + 1,) float32: the env's flat observation rebuilt from the planning problem and
    what was sensed (the rows a policy trained on the flat env reads, then changes to find)."""
    n = problem.n_objects
    has_state = problem.has_state if problem.has_state is not None else np.ones(n, dtype=bool)
    rows = flat_object_features(
        n,
        problem.class_ids,
        has_state,
        observation.visited,
        observation.changed,
        problem.distances[observation.current_node, 1:],
        problem.change_probs if with_predictions else None,
        tables,
    )
    remaining = max(problem.n_changes - observation.n_found, 0)
    return np.concatenate([rows.ravel(), [remaining]]).astype(np.float32)


class PPOPlanner(Planner):
    """The trained object-set policy: picks the highest-scoring unvisited object.

    Uses the predictions (``problem.change_probs``) when the policy was trained with them.

    Args:
        policy: a ``policy.pt`` written by training (``None``: the shipped one).
        tsp_config: accepted for the runners' uniform call, unused.
        taxonomy: for the class encoding (default taxonomy).
        network: an :class:`~vsg_sim.rl.policy.ObjectSetNetwork` instead of a file.
    """

    name = "ppo"
    label = "MaskablePPO policy"
    colour = "#9467bd"  # purple
    needs = frozenset({Need.MODEL_PROBABILITIES, Need.POLICY})

    def __init__(
        self,
        policy: Path | str | None = None,
        tsp_config: TspConfig | None = None,
        taxonomy: Taxonomy | None = None,
        network: Any = None,
    ) -> None:
        super().__init__()
        self.network = network if network is not None else load_policy(policy or DEFAULT_POLICY)
        self.tables = ClassTables.of(taxonomy or default_taxonomy())

    @property
    def needs_predictions(self) -> bool:
        return bool(self.network.with_variability)

    def _reset(self, problem: PlanningProblem, realised: RealisedChanges | None) -> None:
        pass  # reset() checked the predictions (the policy's observation rows need them)

    def scores(self, observation: Observation) -> np.ndarray:
        """(N,) the network's logits for every object (before masking)."""
        import torch

        flat = flat_observation(self.problem, observation, self.tables, self.needs_predictions)
        with torch.no_grad():
            logits, _ = self.network(torch.from_numpy(flat)[None, :])
        return np.asarray(logits[0].numpy(), dtype=np.float64)

    def _next_target(self, observation: Observation) -> int | None:
        allowed = ~observation.visited & ~self.problem.structural
        if not allowed.any():
            return None
        scores = np.where(allowed, self.scores(observation), -np.inf)
        return int(np.argmax(scores))


__all__ = ["DEFAULT_POLICY", "PPOPlanner", "PolicyError", "load_policy"]
