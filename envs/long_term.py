"""``VSGLongTerm-v0``: one episode is T visits to one place, the belief learning between them.

The robot comes back to the same place ``visits`` times (default 5). Visit ``t`` is one
``VSGChangeDetection-v0`` episode on the pair (scan of visit ``t - 1``, scan of visit ``t``)
of a multi-visit data set (:mod:`vsg_sim.data.visits`; the default is the embedded synthetic
set's multi-visit form): the map is the scene the robot left, and it must find ``n`` of the
changes made since (fewer where the pair has fewer; a visit without changes is passed over).
The action mask and the reward are those of the single-visit env, per visit. When a visit
ends, the objects the robot sensed (``observed`` or ``visited``) are observed by the belief
with the visit's labels, and the next visit starts in the same episode (``info["visit_ended"]``
is set on that step; the observation returned is the next visit's first). The episode
terminates after the last visit (truncates if that visit truncates).

Observation: the single-visit env's dict observation, where ``variability`` is the current
belief ((3 * max_objects,) state, position, instance per object, from ``belief``), plus
``since_observed`` ((max_objects,) days since each object was last observed; -1: never, and
for padding rows) and ``visit`` ((1,) the visit index, 1..T). The belief is a
:class:`VisitBelief` (the factory :func:`vsg_sim.rl.factory.make_long_term_env` builds the
online VSG, the static DeltaVSG or the history-only model; this module never imports the
learning code).

Args of :class:`VSGLongTermEnv`: ``visits`` (1..the data set's), ``belief`` (a
:class:`VisitBelief`), ``dataset`` (a multi-visit data set or its root; default the embedded
one with ``visits`` visits), ``n`` (changes to find per visit, default 3), ``split``
(default ``"train"``), and every other option of the single-visit env (``max_objects``,
``sensing`` ...). ``observation="flat"`` is refused (the observation is a dict).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from vsg_sim.data.labels import pair_labels
from vsg_sim.data.scene import Dataset, Scan
from vsg_sim.data.visits import VisitSequence, read_visit_times, visit_sequences
from vsg_sim.envs import LONG_TERM_ID

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]


#: ``since_observed`` of an object never observed (and of padding rows).
NEVER = -1.0
#: Largest ``since_observed`` in the observation space (days).
DAYS_LIMIT = 1.0e5


class VisitBelief(Protocol):
    """A long-term belief over the objects of one place."""

    def start(self) -> None:
        """A new place: forget every object."""
        ...

    def probabilities(self, scan: Scan) -> tuple[IntArray, FloatArray]:
        """(ids, (N, 3)) the belief for the objects of ``scan`` (the map of the visit)."""
        ...

    def observe(self, ids: IntArray, y: BoolArray, mask: BoolArray, day: float) -> None:
        """Objects ``ids`` (K,) sensed at a visit, their labels and masks (K, 3)."""
        ...

    def since_observed(self, ids: IntArray, day: float) -> FloatArray:
        """(N,) days since each object was last observed (``inf``: never)."""
        ...


class VSGLongTermEnv(gym.Env[Any, Any]):
    """T visits to one place per episode (module docstring)."""

    metadata = {"render_modes": []}  # noqa: RUF012 (gymnasium's convention)

    def __init__(
        self,
        belief: VisitBelief,
        visits: int = 5,
        dataset: Dataset | str | Path | None = None,
        n: int = 3,
        split: str = "train",
        **env_options: Any,
    ) -> None:
        from vsg_sim.envs.change_detection import VSGChangeDetectionEnv

        if not isinstance(visits, int) or isinstance(visits, bool) or visits < 1:
            raise ValueError(f"visits must be an int >= 1, got {visits!r}")
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise ValueError(f"n must be an int >= 1, got {n!r}")
        if env_options.get("observation", "dict") != "dict":
            raise ValueError("VSGLongTerm-v0 observes a dict: observation='flat' is not supported")
        root: Path | None = None
        if dataset is None:
            from vsg_sim.synth import SynthConfig
            from vsg_sim.synth.cache import cached_dataset_root

            root = cached_dataset_root(SynthConfig(visits=max(visits, 5)))
            dataset = root
        elif not isinstance(dataset, Dataset):
            root = Path(dataset)
        self.belief = belief
        self.visits = visits
        self.n = n
        self.inner = VSGChangeDetectionEnv(
            dataset, split=split, variability=self._belief_of, **env_options
        )
        times = read_visit_times(root) if root is not None else None
        self.sequences = [
            s
            for s in visit_sequences(self.inner.dataset, times, min_visits=visits)
            if s.split == split
        ]
        if not self.sequences:
            raise ValueError(
                f"the data set has no {split!r} place with {visits} visits; write one with "
                f"`python -m vsg_sim.data generate --visits {visits}`"
            )
        m = self.inner.config.max_objects
        inner_space = self.inner.observation_space
        assert isinstance(inner_space, spaces.Dict)
        if "variability" not in inner_space.spaces:
            raise ValueError("the inner env must observe the belief (variability)")
        self.observation_space = spaces.Dict(
            {
                **inner_space.spaces,
                "since_observed": spaces.Box(NEVER, DAYS_LIMIT, (m,), np.float32),
                "visit": spaces.Box(0.0, float(visits), (1,), np.float32),
            }
        )
        self.action_space = self.inner.action_space
        self._seq: VisitSequence | None = None
        self._visit = 0

    # -- the belief, as the inner env's variability source --------------------------------------
    def _belief_of(self, scan: Scan) -> tuple[IntArray, FloatArray]:
        return self.belief.probabilities(scan)

    def _day(self, visit: int) -> float:
        assert self._seq is not None
        return float(self._seq.days[visit]) if self._seq.days is not None else float(visit)

    # -- gymnasium API --------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"scene_id"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; known: scene_id")
        if "scene_id" in options:
            match = [s for s in self.sequences if s.scene_id == options["scene_id"]]
            if not match:
                raise ValueError(
                    f"scene {options['scene_id']!r} is not a place of this env's split with "
                    f"{self.visits} visits"
                )
            seq = match[0]
        else:
            seq = self.sequences[int(self.np_random.integers(len(self.sequences)))]
        self._seq = seq
        self.belief.start()
        self._visit = 0
        obs, info = self._next_visit()
        return obs, info

    def _next_visit(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start the next visit that has a change to find (the last one regardless)."""
        assert self._seq is not None
        while True:
            self._visit += 1
            prior_id, scan_id = self._seq.transition(self._visit)
            _, changed = self.inner.true_changes(self.inner.dataset.scene(self._seq.scene_id),
                                                 prior_id, scan_id)  # fmt: skip
            if changed.any() or self._visit == self.visits:
                break
        self.inner.forget_predictions()  # the belief changed since the last visit
        seed = int(self.np_random.integers(2**31 - 1))
        n = min(self.n, int(changed.sum())) or None
        obs, info = self.inner.reset(
            seed=seed, options={"scene_id": self._seq.scene_id, "pair": (prior_id, scan_id),
                                "n": n},
        )  # fmt: skip
        info.update(visit=self._visit, day=self._day(self._visit))
        return self._obs(obs), info

    def _obs(self, inner_obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        m = self.inner.config.max_objects
        since = np.full(m, NEVER, dtype=np.float32)
        ids = self.inner.object_ids
        days = self.belief.since_observed(ids, self._day(self._visit))
        since[: len(ids)] = np.where(np.isfinite(days), np.minimum(days, DAYS_LIMIT), NEVER)
        return {
            **inner_obs,
            "since_observed": since,
            "visit": np.array([self._visit], dtype=np.float32),
        }

    def step(
        self, action: Any
    ) -> tuple[dict[str, np.ndarray], SupportsFloat, bool, bool, dict[str, Any]]:
        if self._seq is None:
            raise RuntimeError("step() before reset()")
        obs, reward, terminated, truncated, info = self.inner.step(action)
        info = {**info, "visit": self._visit, "visit_ended": False}
        if not (terminated or truncated):
            return self._obs(obs), reward, False, False, info
        self._observe_visit(obs)
        info["visit_ended"] = True
        if self._visit >= self.visits:
            return self._obs(obs), reward, bool(terminated), bool(truncated), info
        next_obs, next_info = self._next_visit()
        info["next_visit"] = next_info
        return next_obs, reward, False, False, info

    def _observe_visit(self, obs: dict[str, np.ndarray]) -> None:
        """The belief observes the objects this visit sensed, with the visit's labels."""
        assert self._seq is not None
        ids = self.inner.object_ids
        sensed = (np.asarray(obs["observed"]) | np.asarray(obs["visited"]))[: len(ids)] > 0
        prior_id, scan_id = self._seq.transition(self._visit)
        scene = self.inner.dataset.scene(self._seq.scene_id)
        lab = pair_labels(scene, prior_id, scan_id, self.inner.config.labels)
        rows = np.searchsorted(lab.instance_ids, ids[sensed])
        self.belief.observe(ids[sensed], lab.y[rows], lab.mask[rows], self._day(self._visit))

    def action_masks(self) -> BoolArray:
        """The current visit's action mask (sb3-contrib's MaskablePPO reads it)."""
        return self.inner.action_masks()

    def close(self) -> None:
        self.inner.close()


__all__ = ["DAYS_LIMIT", "LONG_TERM_ID", "NEVER", "VSGLongTermEnv", "VisitBelief"]
