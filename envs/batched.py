"""A batched vector env of ``VSGChangeDetection-v0``: ``B`` episodes advanced together in numpy.

:class:`BatchedVectorEnv` runs ``B`` sub-episodes on the table-driven backend
(:mod:`vsg_sim.envs.tables`) in one process: a step is a few gathers over ``(B, M)`` arrays,
whatever the pairs. Resets go through a host :class:`VSGChangeDetectionEnv` (its data set, pair
draw, table cache and predictions), one sub-env at a time, with that sub-env's generator.

Seeds: ``reset(seed=s)`` seeds sub-env ``i`` with ``s + i`` (a list seeds each sub-env
explicitly), as Gymnasium's ``SyncVectorEnv`` does; sub-env ``i``'s episodes are then exactly
those of ``VSGChangeDetectionEnv(backend="tables")`` reset with seed ``s + i`` and reset
without a seed after each episode (tested). Autoreset: ``NEXT_STEP`` (default; the step after
an episode's end returns the reset observation, reward 0, and ignores its action) or
``SAME_STEP`` (the final observation and info in ``info["final_obs"]`` / ``info["final_info"]``).
Infos: ``action_mask`` ((B, M) int8), ``changes_found``, ``total_distance``, ``invalid_action``
and, at an episode's end, ``episode`` = ``{"r", "l", "t"}`` as ``RecordEpisodeStatistics``
writes them (with the ``_episode`` mask).

The task rules (masks, sensing, counting, termination) are the single env's, written again for
arrays; ``tests/envs/test_env_batched.py`` holds the two to the same episodes.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from vsg_sim.envs.actions import InvalidActionError, parse_action
from vsg_sim.envs.change_detection import VSGChangeDetectionEnv
from vsg_sim.envs.observation import NUM_GROUPS, capped_distances, flat_feature_names
from vsg_sim.envs.sensing import noise_flip
from vsg_sim.envs.tables import PairKey, PairTables

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]


class _Pool:
    """The tables of the pairs in use, stacked in padded arrays (one slot per pair).

    Shapes: ``P`` slots, ``X`` states (the most of any pair), ``S`` start poses, ``M`` objects.
    """

    def __init__(self, env: VSGChangeDetectionEnv) -> None:
        self.env = env
        self.m = env.config.max_objects
        self.s = env.config.start_poses
        self.flat = env.config.observation == "flat"
        self.f = len(flat_feature_names(env._variability_source is not None))
        self.slots: dict[PairKey, int] = {}
        self.users = np.zeros(0, np.int64)
        self.last_used = np.zeros(0, np.int64)
        self.clock = 0
        self._alloc(0, 0)

    def _alloc(self, p: int, x: int) -> None:
        m, s = self.m, self.s
        self.n_obj = np.zeros(p, np.int64)
        self.truth = np.zeros((p, m), bool)
        self.next_state = np.zeros((p, x, m), np.int64)
        self.dist = np.zeros((p, x, m))
        self.obs_ok = np.zeros((p, x, m), bool)
        self.chg = np.zeros((p, x, m), bool)
        self.pose32 = np.zeros((p, x, 3), np.float32)
        self.node_d = np.zeros((p, s, m + 1, m), np.float32)
        self.centroids = np.zeros((p, 3 * m), np.float32)
        self.extents = np.zeros((p, 3 * m), np.float32)
        self.class_ids = np.zeros((p, m), np.int64)
        self.valid = np.zeros((p, m), np.int8)
        self.variability = np.zeros((p, 3 * m), np.float32)
        self.flat_static = np.zeros((p, m, self.f if self.flat else 0), np.float32)
        self.tables: list[PairTables | None] = [None] * p

    def _grow(self, p: int, x: int) -> None:
        old = {k: v for k, v in vars(self).items() if isinstance(v, np.ndarray)}
        tables = self.tables
        p0, x0 = len(tables), self.dist.shape[1]
        self._alloc(p, x)
        for k, v in old.items():
            new = getattr(self, k)
            if k in ("users", "last_used"):
                grown = np.zeros(p, np.int64)
                grown[:p0] = v
                setattr(self, k, grown)
            elif new.ndim >= 2 and k in ("next_state", "dist", "obs_ok", "chg", "pose32"):
                new[:p0, :x0] = v
            else:
                new[:p0] = v
        self.tables = tables + [None] * (p - p0)

    def acquire(self, t: PairTables, variability: FloatArray | None) -> int:
        """The slot of ``t`` (filled now if it is new); counts one more user."""
        self.clock += 1
        slot = self.slots.get(t.key)
        if slot is None:
            slot = self._free_slot(t.num_states)
            self._fill(slot, t, variability)
        self.users[slot] += 1
        self.last_used[slot] = self.clock
        return slot

    def release(self, slot: int) -> None:
        self.users[slot] -= 1

    def _free_slot(self, x: int) -> int:
        """A slot for a pair of ``x`` states: an empty one, else (at ``table_cache_size``
        pairs) the idle one used least recently, else a new one (the arrays double)."""
        cap = max(self.env.config.table_cache_size, 1)
        present = np.array([t is not None for t in self.tables], dtype=bool)
        idle = np.flatnonzero((self.users == 0) & present)
        p, x0 = len(self.tables), self.dist.shape[1]
        if len(idle) and int(present.sum()) >= cap:
            slot = int(idle[np.argmin(self.last_used[idle])])
            old = self.tables[slot]
            assert old is not None
            del self.slots[old.key]
            self.tables[slot] = None
        elif (~present).any():
            slot = int(np.flatnonzero(~present)[0])
        else:
            slot = p
            p = max(1, 2 * p)
        if p > len(self.tables) or x > x0:
            self._grow(p, max(x, x0))
        return slot

    def _fill(self, slot: int, t: PairTables, variability: FloatArray | None) -> None:
        n, x, m = t.num_objects, t.num_states, self.m
        self.tables[slot] = t
        self.slots[t.key] = slot
        self.n_obj[slot] = n
        self.truth[slot] = False
        self.truth[slot, :n] = t.true_changed
        self.next_state[slot] = 0
        self.next_state[slot, :x, :n] = np.maximum(t.next_state, 0)
        self.dist[slot] = 0.0
        self.dist[slot, :x, :n] = np.nan_to_num(t.distance)
        self.obs_ok[slot] = False
        self.obs_ok[slot, :x, :n] = t.observed
        self.chg[slot] = False
        self.chg[slot, :x, :n] = t.read_changed
        pose = t.poses.astype(np.float32)
        pose[:, 2] = np.clip(pose[:, 2], -np.pi, np.pi)
        self.pose32[slot] = 0.0
        self.pose32[slot, :x] = pose
        self.node_d[slot] = 0.0
        s = t.num_starts
        self.node_d[slot, :s, : n + 1, :n] = capped_distances(t.node_rows[:, :, 1:])
        o = t.objects
        c = np.zeros((m, 3), np.float32)
        c[:n] = o.centroids
        self.centroids[slot] = c.ravel()
        e = np.zeros((m, 3), np.float32)
        e[:n] = o.extents
        self.extents[slot] = e.ravel()
        self.class_ids[slot] = 0
        self.class_ids[slot, :n] = o.class_ids
        self.valid[slot] = 0
        self.valid[slot, :n] = 1
        v = np.zeros((m, 3), np.float32)
        if variability is not None:
            v[:n] = variability
        self.variability[slot] = v.ravel()
        if self.flat:
            tabs = self.env._observations.tables
            f = np.zeros((m, self.f), np.float32)
            f[:n, 0] = 1.0
            f[:n, 4] = o.has_state
            f[:n, 5] = tabs.movable[o.class_ids]
            f[np.arange(n), 6 + tabs.group[o.class_ids]] = 1.0
            if variability is not None:
                f[:n, 6 + NUM_GROUPS :] = variability
            self.flat_static[slot] = f


class BatchedVectorEnv(VectorEnv):
    """``num_envs`` episodes of ``VSGChangeDetection-v0`` stepped together (tables backend).

    Args:
        num_envs: ``B``, the number of sub-episodes.
        autoreset_mode: ``AutoresetMode.NEXT_STEP`` (default) or ``SAME_STEP``.
        n_values: draw each episode's ``n`` uniformly from these (a reset's ``options["n"]``
            wins); the draws come from a generator of their own per sub-env, seeded with
            ``[seed + i, 7919]`` at a seeded reset, so the episodes' other draws are those
            of ``n_values=None`` (default: ``config.n`` for every episode).
        dataset, config, scan_transforms, taxonomy, variability, **overrides: as for
            :class:`~vsg_sim.envs.change_detection.VSGChangeDetectionEnv` (``render_mode``
            and ``backend`` are not options here: the batched env runs on tables only, so
            ``episodic_drives`` is on; an explicit ``episodic_drives=False`` is a
            ``ValueError``).
    """

    def __init__(
        self,
        num_envs: int = 1,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        n_values: Sequence[int] | None = None,
        **env_kwargs: Any,
    ) -> None:
        self.n_values = None if n_values is None else tuple(n_values)
        if self.n_values is not None and (
            not self.n_values
            or any(
                isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1
                for n in self.n_values
            )
        ):
            raise ValueError(f"n_values must be None or ints >= 1, got {n_values!r}")
        if isinstance(num_envs, bool) or not (isinstance(num_envs, int) and num_envs >= 1):
            raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
        mode = AutoresetMode(autoreset_mode)
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(
                f"autoreset_mode must be NEXT_STEP or SAME_STEP for the batched env, got {mode}"
            )
        for bad in ("render_mode", "backend"):
            if env_kwargs.get(bad) not in (None, "tables"):
                raise ValueError(
                    f"{bad}={env_kwargs[bad]!r}: the batched env runs on the tables backend and "
                    "does not render; use vector_mode='sync' or 'async' for MuJoCo sub-envs"
                )
            env_kwargs.pop(bad, None)
        self.host = VSGChangeDetectionEnv(backend="tables", **env_kwargs)
        cfg = self.host.config
        self.config = cfg
        self.num_envs = num_envs
        self.autoreset_mode = mode
        self.metadata = {"autoreset_mode": mode, "render_modes": []}
        self.render_mode = None
        self.single_observation_space = self.host.observation_space
        self.single_action_space = spaces.Discrete(cfg.max_objects)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._pool = _Pool(self.host)
        b, m = num_envs, cfg.max_objects
        self._rngs: list[np.random.Generator] = [seeding.np_random()[0] for _ in range(num_envs)]
        self._n_rngs = [np.random.default_rng() for _ in range(num_envs)]
        self._slot = np.full(b, -1, np.int64)
        self._state = np.zeros(b, np.int64)
        self._start = np.zeros(b, np.int64)
        self._node = np.zeros(b, np.int64)
        self._steps = np.zeros(b, np.int64)
        self._found = np.zeros(b, np.int64)
        self._false = np.zeros(b, np.int64)
        self._n_required = np.zeros(b, np.int64)
        self._total = np.zeros(b)
        self._done = np.zeros(b, bool)
        self._visited = np.zeros((b, m), bool)
        self._observed = np.zeros((b, m), bool)
        self._detected = np.zeros((b, m), bool)
        self._ep_return = np.zeros(b)
        self._ep_len = np.zeros(b, np.int64)
        self._ep_t0 = np.zeros(b)

    # -- reset ----------------------------------------------------------------------------------
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[Any, dict[str, Any]]:
        """Reset every sub-env (``seed``: an int seeds sub-env ``i`` with ``seed + i``)."""
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int | np.integer):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: {len(seeds)} seeds for {self.num_envs} sub-envs")
        for i, s in enumerate(seeds):
            self._reset_one(i, s, options)
        return self._obs(), self._info(np.zeros(self.num_envs, bool))

    def _reset_one(self, i: int, seed: int | None, options: dict[str, Any] | None) -> None:
        """The single env's reset, on sub-env ``i``'s generator (the same draws in order)."""
        if seed is not None:
            self._rngs[i] = seeding.np_random(seed)[0]
            self._n_rngs[i] = np.random.default_rng([seed, 7919])
        rng = self._rngs[i]
        host = self.host
        options = dict(options or {})
        unknown = set(options) - {"scene_id", "pair", "n"}
        if unknown:
            raise ValueError(
                f"unknown reset options {sorted(unknown)}; known: scene_id, pair, n "
                "(dataset_root is the single env's only)"
            )
        if "n" not in options and self.n_values is not None:
            options["n"] = int(self._n_rngs[i].choice(self.n_values))
        n = options.get("n", self.config.n)
        if n is not None and (
            isinstance(n, bool) or not (isinstance(n, int | np.integer) and n >= 1)
        ):
            raise ValueError(f"n must be None or an int >= 1, got {n!r}")
        need = None if n is None else int(n)
        t = host._source.choose(options, need, rng, host._tables_for)
        if self._slot[i] >= 0:
            self._pool.release(int(self._slot[i]))
        variability = host._predicted(t.scene, t.prior_id, t.object_ids)
        self._slot[i] = self._pool.acquire(t, variability)
        self._n_required[i] = int(t.true_changed.sum()) if n is None else int(n)
        start = int(rng.integers(t.num_starts))
        self._start[i] = self._state[i] = start
        self._node[i] = 0
        self._steps[i] = self._found[i] = self._false[i] = 0
        self._total[i] = 0.0
        self._done[i] = False
        self._visited[i] = self._observed[i] = self._detected[i] = False
        self._ep_return[i] = 0.0
        self._ep_len[i] = 0
        self._ep_t0[i] = time.perf_counter()

    # -- step -----------------------------------------------------------------------------------
    def step(self, actions: Any) -> tuple[Any, FloatArray, BoolArray, BoolArray, dict[str, Any]]:
        acts = self._parse(actions)
        b = self.num_envs
        reward = np.zeros(b)
        terminated = np.zeros(b, bool)
        truncated = np.zeros(b, bool)
        invalid = np.zeros(b, bool)
        restart = self._done.copy()  # NEXT_STEP: these sub-envs reset now, action ignored
        for i in np.flatnonzero(restart):
            self._reset_one(int(i), None, None)
        live = np.flatnonzero(~restart)
        if len(live):
            self._advance(live, acts[live], reward, invalid)
            terminated[live] = self._found[live] >= self._n_required[live]
            n_obj = self._pool.n_obj[self._slot[live]]
            covered = (
                self._visited[live] | (np.arange(self.config.max_objects) >= n_obj[:, None])
            ).all(axis=1)
            truncated[live] = ~terminated[live] & (
                covered | (self._steps[live] >= self.config.step_limit)
            )
            self._done[live] = terminated[live] | truncated[live]
            self._ep_return[live] += reward[live]
            self._ep_len[live] += 1
        ended = terminated | truncated
        info = self._info(invalid)
        if ended.any():
            now = time.perf_counter()
            info["episode"] = {
                "r": np.where(ended, self._ep_return, 0.0),
                "l": np.where(ended, self._ep_len, 0),
                "t": np.where(ended, np.round(now - self._ep_t0, 6), 0.0),
            }
            info["_episode"] = ended.copy()
        if self.autoreset_mode == AutoresetMode.SAME_STEP and ended.any():
            info["final_obs"] = self._obs()
            info["final_info"] = dict(info)
            info["_final_obs"] = ended.copy()
            info["_final_info"] = ended.copy()
            for i in np.flatnonzero(ended):
                self._reset_one(int(i), None, None)
            info["action_mask"] = self.action_masks().astype(np.int8)
        return self._obs(), reward, terminated, truncated, info

    def _parse(self, actions: Any) -> IntArray:
        m = self.config.max_objects
        a = np.asarray(actions)
        if a.shape != (self.num_envs,):
            a = a.reshape(-1) if a.size == self.num_envs else a
        if a.shape != (self.num_envs,):
            raise InvalidActionError(
                f"actions must hold one object index per sub-env ({self.num_envs}), got shape "
                f"{np.shape(actions)}"
            )
        if a.dtype.kind in "iu" and ((a >= 0) & (a < m)).all():
            return a.astype(np.int64)
        return np.array([parse_action(v, m) for v in a], dtype=np.int64)

    def _advance(self, idx: IntArray, a: IntArray, reward: FloatArray, invalid: BoolArray) -> None:
        """One step of the live sub-envs ``idx`` with their actions ``a``."""
        pool, cfg = self._pool, self.config
        slot = self._slot[idx]
        masked = (a >= pool.n_obj[slot]) | self._visited[idx, a]
        if masked.any():
            if cfg.invalid_action == "raise":
                j = int(np.flatnonzero(masked)[0])
                raise InvalidActionError(
                    f"sub-env {int(idx[j])}: action {int(a[j])} is masked (a padding row or an "
                    "object already visited); use action_masks()"
                )
            noop = idx[masked]
            self._steps[noop] += 1
            reward[noop] = -float(cfg.invalid_action_penalty)
            invalid[noop] = True
        go = ~masked
        idx, a, slot = idx[go], a[go], slot[go]
        if len(idx) == 0:
            return
        st = self._state[idx]
        ns = pool.next_state[slot, st, a]
        d = pool.dist[slot, st, a]
        rows = np.arange(len(idx))
        if cfg.sensor.noisy:
            self._sense_noisy(idx, a, slot, ns)
        elif cfg.sensing == "object":
            ok, ch = pool.obs_ok[slot, ns, a], pool.chg[slot, ns, a]
            newly = ch & ~self._detected[idx, a]
            self._visited[idx, a] = True
            self._observed[idx, a] |= ok
            self._detected[idx, a] |= ch
            truth = pool.truth[slot, a]
            self._found[idx] += newly & truth
            self._false[idx] += newly & ~truth
        else:
            m = cfg.max_objects
            target = np.zeros((len(idx), m), bool)
            target[rows, a] = True
            ok, ch = pool.obs_ok[slot, ns], pool.chg[slot, ns]
            cand = ~self._visited[idx] & (np.arange(m) < pool.n_obj[slot][:, None]) & ~target
            sensed = target | (ok & cand)
            changed = ch & sensed
            newly = changed & ~self._detected[idx]
            self._visited[idx] |= sensed
            self._observed[idx] |= ok & sensed
            self._detected[idx] |= changed
            truth = pool.truth[slot]
            self._found[idx] += (newly & truth).sum(axis=1)
            self._false[idx] += (newly & ~truth).sum(axis=1)
        self._state[idx] = ns
        self._node[idx] = a + 1
        self._steps[idx] += 1
        self._total[idx] += d
        reward[idx] = -d

    def _sense_noisy(self, idx: IntArray, a: IntArray, slot: IntArray, ns: IntArray) -> None:
        """The single env's sensing loop per sub-env (noise draws in its order)."""
        pool, cfg = self._pool, self.config
        for b, k, sl, st in zip(idx.tolist(), a.tolist(), slot.tolist(), ns.tolist(), strict=True):
            order = [k]
            if cfg.sensing == "viewpoint":
                n = int(pool.n_obj[sl])
                order += [j for j in np.flatnonzero(~self._visited[b, :n]).tolist() if j != k]
            for j in order:
                ok = bool(pool.obs_ok[sl, st, j])
                changed = noise_flip(ok, bool(pool.chg[sl, st, j]), cfg.sensor, self._rngs[b])
                if j != k and not ok:
                    continue
                self._visited[b, j] = True
                self._observed[b, j] |= ok
                if changed and not self._detected[b, j]:
                    self._detected[b, j] = True
                    if pool.truth[sl, j]:
                        self._found[b] += 1
                    else:
                        self._false[b] += 1

    # -- observations, masks, infos ---------------------------------------------------------------
    def _obs(self) -> Any:
        pool, slot = self._pool, self._slot
        dist = pool.node_d[slot, self._start, self._node]
        remaining = np.maximum(self._n_required - self._found, 0).astype(np.float32)[:, None]
        if pool.flat:
            feats = pool.flat_static[slot]
            feats[..., 1] = self._visited
            feats[..., 2] = self._detected
            feats[..., 3] = dist
            b = self.num_envs
            return np.concatenate([feats.reshape(b, -1), remaining], axis=1)
        out: dict[str, np.ndarray] = {
            "centroids": pool.centroids[slot],
            "extents": pool.extents[slot],
            "class_ids": pool.class_ids[slot],
            "valid": pool.valid[slot],
            "visited": self._visited.astype(np.int8),
            "observed": self._observed.astype(np.int8),
            "detected": self._detected.astype(np.int8),
            "object_distances": dist,
            "changes_to_find": remaining,
            "robot_pose": pool.pose32[slot, self._state],
            "distance": self._total.astype(np.float32)[:, None],
        }
        if self.host._variability_source is not None:
            out["variability"] = pool.variability[slot]
        return {k: out[k] for k in self.single_observation_space.keys()}  # type: ignore[attr-defined]

    def pairwise_distances(self) -> NDArray[np.float32]:
        """(B, M, M) float32: driving distances between the objects' viewpoints on the prior
        map (row ``i``, column ``j``: from object ``i``'s viewpoint to object ``j``'s), capped
        at the unreachable distance as ``object_distances`` is; 0 on padding rows. Not in the
        observation (it is fixed per episode): a policy that plans over the set reads it here,
        a planner from ``PlanningProblem.distances[1:, 1:]``."""
        return self._pool.node_d[self._slot, self._start, 1:]

    def action_masks(self) -> BoolArray:
        """(B, M) bool: the actions each sub-env accepts now (all object rows once it ended)."""
        valid = self._pool.valid[self._slot].astype(bool)
        return np.where(self._done[:, None], valid, valid & ~self._visited)

    def _info(self, invalid: BoolArray) -> dict[str, Any]:
        b = self.num_envs
        yes = np.ones(b, bool)
        return {
            "action_mask": self.action_masks().astype(np.int8),
            "_action_mask": yes,
            "changes_found": self._found.copy(),
            "_changes_found": yes,
            "total_distance": self._total.copy(),
            "_total_distance": yes,
            "invalid_action": invalid.copy(),
            "_invalid_action": yes,
        }

    def get_wrapper_attr(self, name: str) -> Any:
        """An attribute of this env (sb3-contrib's ``is_masking_supported`` asks this way)."""
        return getattr(self, name)

    def close_extras(self, **kwargs: Any) -> None:
        self.host.close()


__all__ = ["BatchedVectorEnv"]
