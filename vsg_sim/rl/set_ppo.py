"""A compact masked PPO (CleanRL style) that trains :mod:`vsg_sim.rl.set_policy` on the batched env.

One file, one loop: ``num_envs`` episodes of :class:`~vsg_sim.envs.batched.BatchedVectorEnv`
(tables backend, ``NEXT_STEP`` autoreset, each episode's ``n`` drawn from ``n_values``) are
stepped together; the network scores every object, masked actions get probability 0; every
``n_steps`` steps the rollout is learned from with clipped PPO (GAE, advantage normalisation,
value loss, entropy bonus, gradient clipping, linear learning-rate decay). A step that
``NEXT_STEP`` spends on a reset (its action is ignored) is left out of the losses. Every
episode end logs ``info["episode"]``. Every ``eval_every`` steps the greedy policy plays a
fixed set of seeded episodes of ``select_split`` (validation: never test); the checkpoint with
the shortest mean distance is ``policy.pt`` (the selected one), the latest ``last.pt``, both
written atomically, with ``policy.json`` (the card) and ``progress.jsonl`` (one line per
update and evaluation).

Why not sb3-contrib's MaskablePPO here: on the batched env it spends most of a step in SB3's
per-sub-env Python (info dicts, rollout buffer, mask lookups through ``env_method``), and its
policy API has no slot for the per-episode distance matrix the attention reads; this loop
keeps the whole rollout in arrays (measured in docs/rl.md).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from vsg_sim.data.fileio import atomic_write_bytes, atomic_write_text

#: ``format`` of a set-policy checkpoint (``policy.pt["format"]``).
SET_POLICY_FORMAT = "vsg_sim.set_ppo/1"

#: A forward pass's fixed cost in object rows, rollout and update, for grouping the packed
#: rows (:func:`vsg_sim.rl.set_batching.pack`; speed only: the outputs do not depend on it).
ACT_OVERHEAD, UPDATE_OVERHEAD = 256.0, 1024.0


@dataclass(frozen=True)
class SetPPOConfig:
    """Options of :func:`train_set_ppo` (one source of defaults for ``train-set``).

    Attributes:
        timesteps: env steps to train for (all sub-envs together).
        seed: seeds torch, the envs' resets and the ``n`` draws.
        num_envs: sub-episodes of the batched env.
        n_steps: steps per sub-env per rollout.
        epochs, minibatches: PPO passes over each rollout, and its minibatches per pass.
        learning_rate: Adam's, decayed linearly to 0.
        gamma, gae_lambda, clip, ent_coef, vf_coef, max_grad_norm: PPO's.
        reward_scale: rewards (minus metres) are multiplied by this for learning.
        split: the split training episodes come from (validation: DeltaVSG's predictions are
            out-of-sample there, as on test).
        n_values: changes to find per episode, drawn uniformly.
        max_objects: the env's padded object count.
        variability: ``"default"`` (shipped DeltaVSG), a checkpoint path, or ``None``.
        dataset: a 3RScan-format folder; ``None``: the default synthetic set.
        hidden, heads, layers, pairwise: the network's sizes.
        eval_every: steps between selection evaluations (and checkpoints).
        eval_episodes: seeded episodes of each selection evaluation.
        eval_seed: the first seed of those episodes (fixed: every checkpoint plays the same).
        select_split: their split (never test).
        threads: torch threads (2: 1.5x one thread on the two cores when they are free;
            while other jobs load them, one thread was 2-5x faster: its small kernels
            wait for no second thread; check with ``benchmarks/bench_set_ppo.py
            --threads 1,2``).
    """

    timesteps: int = 2_000_000
    seed: int = 0
    num_envs: int = 128
    n_steps: int = 32
    epochs: int = 4
    minibatches: int = 4
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip: float = 0.2
    ent_coef: float = 0.01
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    reward_scale: float = 0.1
    split: str = "validation"
    n_values: tuple[int, ...] = (1, 2, 3, 5)
    max_objects: int = 96
    variability: str | None = "default"
    dataset: str | None = None
    hidden: int = 64
    heads: int = 4
    layers: int = 1
    pairwise: bool = True
    eval_every: int = 100_000
    eval_episodes: int = 96
    eval_seed: int = 1_000_000
    select_split: str = "validation"
    threads: int = 2

    def __post_init__(self) -> None:
        for name in (
            "timesteps", "num_envs", "n_steps", "epochs", "minibatches", "max_objects",
            "eval_every", "eval_episodes", "threads",
        ):  # fmt: skip
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"SetPPOConfig.{name} must be an int >= 1, got {v!r}")
        for name in ("learning_rate", "reward_scale", "clip", "max_grad_norm"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"SetPPOConfig.{name} must be a positive number, got {v!r}")
        for name in ("gamma", "gae_lambda"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and 0 < v <= 1):
                raise ValueError(f"SetPPOConfig.{name} must be in (0, 1], got {v!r}")
        for name in ("ent_coef", "vf_coef"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and v >= 0):
                raise ValueError(f"SetPPOConfig.{name} must be >= 0, got {v!r}")
        if self.select_split == "test":
            raise ValueError("SetPPOConfig.select_split must not be 'test': choose on validation")
        if not self.n_values or any(
            isinstance(n, bool) or not isinstance(n, int) or n < 1 for n in self.n_values
        ):
            raise ValueError(f"SetPPOConfig.n_values must be ints >= 1, got {self.n_values!r}")


@dataclass
class SetTrainResult:
    """What :func:`train_set_ppo` made."""

    out: Path
    timesteps: int
    wall_s: float
    steps_per_s: float
    episodes: int
    best_step: int
    best_validation_m: float
    evaluations: list[dict[str, float]] = field(default_factory=list)


class _Rollout:
    """The arrays of one rollout; episodes' distance matrices stored once per episode."""

    def __init__(self, t: int, b: int, d: int, m: int) -> None:
        self.obs = np.zeros((t, b, d), np.float32)
        self.mask = np.zeros((t, b, m), bool)
        self.act = np.zeros((t, b), np.int64)
        self.logp = np.zeros((t, b), np.float32)
        self.value = np.zeros((t, b), np.float32)
        self.reward = np.zeros((t, b), np.float32)
        self.done = np.zeros((t, b), bool)
        self.live = np.zeros((t, b), bool)  # False: a NEXT_STEP reset step
        self.episode = np.zeros((t, b), np.int64)
        self.matrices: list[np.ndarray] = []
        self.next_value = np.zeros(b, np.float32)  # the value after the last step


def _make_env(config: SetPPOConfig, num_envs: int, split: str, table: Any) -> Any:
    from vsg_sim.envs.batched import BatchedVectorEnv

    return BatchedVectorEnv(
        num_envs,
        n_values=config.n_values,
        dataset=config.dataset,
        split=split,
        max_objects=config.max_objects,
        observation="flat",
        variability=table,
        table_cache_size=4096,  # every pair of a split stays built (1-3 MB each)
    )


def _variability_table(config: SetPPOConfig, split: str) -> Any:
    if config.variability is None:
        return None
    from vsg_sim.rl.factory import precompute_variability

    return precompute_variability(
        config.variability, dataset=config.dataset, split=split, max_objects=config.max_objects
    )


def _crop(obs: np.ndarray, f: int, m: int) -> np.ndarray:
    """Flat observations (..., M * F + 1) cut to their first ``m`` object rows."""
    return np.concatenate([obs[..., : m * f], obs[..., -1:]], axis=-1)


def _act(net: Any, obs: np.ndarray, mask: np.ndarray, dist: np.ndarray, greedy: bool) -> Any:
    """Sample (or take the best) allowed action of each row; (actions, log-probs, values).

    The network sees each row's kept objects only (:func:`~vsg_sim.rl.set_batching.pack`);
    the logits are laid out as the first ``m`` object rows (``m`` one past the last allowed
    action of the batch), :data:`~vsg_sim.rl.set_batching.MASKED` where not allowed, so
    that the draws are those of the full rows.
    """
    import torch as th

    from vsg_sim.rl.set_batching import MASKED, group_logits, pack

    k = len(obs)
    m = int(_rows_used(mask).max())
    with th.inference_mode():
        logits = th.full((k, m), MASKED)
        value = th.zeros(k)
        groups = pack(obs, mask, dist, np.arange(k), net.config.object_features, ACT_OVERHEAD)
        for g in groups:
            scores, v = group_logits(net, g)
            rows = np.broadcast_to(g.rows[:, None], g.allowed.shape)[g.allowed]
            cols = g.index[g.allowed]
            logits[th.from_numpy(rows), th.from_numpy(cols)] = scores[th.from_numpy(g.allowed)]
            value[th.from_numpy(g.rows)] = v
        if greedy:
            action = logits.argmax(-1)
        else:
            action = th.distributions.Categorical(logits=logits).sample()
        logp = th.log_softmax(logits, -1).gather(1, action[:, None])[:, 0]
    return action.numpy(), logp.numpy(), value.numpy()


def evaluate_greedy(net: Any, env: Any, seed: int) -> dict[str, float]:
    """The greedy policy on the first episode of each of ``env``'s sub-envs (reset with
    ``seed``: the same episodes every call); mean metres driven and the share that found
    their ``n`` changes."""
    net.eval()
    obs, info = env.reset(seed=seed)
    b = env.num_envs
    total = np.full(b, np.nan)
    found = np.zeros(b, bool)
    while np.isnan(total).any():
        mask = env.action_masks()
        action, _, _ = _act(net, obs, mask, env.pairwise_distances(), greedy=True)
        obs, _, term, trunc, info = env.step(action)
        ended = (term | trunc) & np.isnan(total)
        total[ended] = info["total_distance"][ended]
        found[ended] = term[ended]
    net.train()
    return {"mean_m": float(total.mean()), "success": float(found.mean())}


def _collect(net: Any, env: Any, state: dict[str, Any], roll: _Rollout, scale: float) -> None:
    """Fill ``roll`` with ``n_steps`` steps of every sub-env; ``state`` carries the env's
    current observation, masks, which sub-envs ended, their episodes and the statistics."""
    first = env.pairwise_distances().copy()
    current = np.arange(env.num_envs)
    store = [first[i] for i in range(env.num_envs)]
    for t in range(roll.obs.shape[0]):
        obs, mask, prev_done = state["obs"], env.action_masks(), state["done"]
        dist = np.stack([store[j] for j in current])
        action, logp, value = _act(net, obs, mask, dist, greedy=False)
        roll.obs[t], roll.mask[t], roll.act[t] = obs, mask, action
        roll.logp[t], roll.value[t], roll.live[t] = logp, value, ~prev_done
        roll.episode[t] = current
        obs, reward, term, trunc, info = env.step(action)
        done = term | trunc
        roll.reward[t], roll.done[t] = reward * scale, done
        if prev_done.any():  # those sub-envs reset in this step: new episodes
            fresh = env.pairwise_distances()
            for i in np.flatnonzero(prev_done):
                store.append(fresh[i].copy())
                current[i] = len(store) - 1
        if "episode" in info:
            ended = info["_episode"]
            state["returns"].extend(info["episode"]["r"][ended].tolist())
            state["lengths"].extend(info["episode"]["l"][ended].tolist())
            state["distances"].extend(info["total_distance"][ended].tolist())
        state["obs"], state["done"] = obs, done
    dist = np.stack([store[j] for j in current])
    roll.next_value = _act(net, state["obs"], env.action_masks(), dist, greedy=False)[2]
    roll.matrices = store


def _advantages(roll: _Rollout, config: SetPPOConfig) -> tuple[np.ndarray, np.ndarray]:
    """GAE over the rollout; an ended episode (terminated, or truncated with every object
    visited: nothing left to earn) is cut with value 0; the last step bootstraps from the
    value of the observation after it."""
    t_len = roll.obs.shape[0]
    adv = np.zeros_like(roll.value)
    last = np.zeros(roll.value.shape[1], np.float32)
    next_value = roll.next_value
    for t in reversed(range(t_len)):
        nonterminal = 1.0 - roll.done[t]
        nv = next_value if t == t_len - 1 else roll.value[t + 1]
        delta = roll.reward[t] + config.gamma * nv * nonterminal - roll.value[t]
        last = delta + config.gamma * config.gae_lambda * nonterminal * last
        adv[t] = last
    return adv, adv + roll.value


def _rows_used(mask: np.ndarray) -> np.ndarray:
    """(K,) one past the last allowed object of each (K, M) mask row: the rows the network
    must see (the others are padding or visited objects, outside the attention and masked)."""
    m = mask.shape[-1]
    return m - np.argmax(mask[:, ::-1], axis=1)


def _minibatches(roll: _Rollout, count: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Indices of the live steps in ``count`` minibatches of similar object counts (sorted by
    the rows used, random within ties, the order of the minibatches shuffled): the
    attention's cost grows with the largest scene of a minibatch."""
    live = np.flatnonzero(roll.live.ravel())
    sizes = _rows_used(roll.mask.reshape(-1, roll.mask.shape[-1])[live])
    order = live[np.lexsort((rng.random(len(live)), sizes))]
    chunks = [c for c in np.array_split(order, count) if len(c)]
    rng.shuffle(chunks)
    return chunks


def _minibatch_terms(
    net: Any, roll: _Rollout, idx: np.ndarray, matrices: np.ndarray
) -> tuple[np.ndarray, Any, Any, Any]:
    """The network on minibatch ``idx`` (flat rollout steps), packed in groups; returns the
    steps in the order of the terms, and (K,) log-prob of the taken action, entropy, value."""
    import torch as th

    from vsg_sim.rl.set_batching import group_logits, pack

    d, m = roll.obs.shape[-1], roll.mask.shape[-1]
    obs, mask = roll.obs.reshape(-1, d)[idx], roll.mask.reshape(-1, m)[idx]
    act = roll.act.ravel()[idx]
    groups = pack(obs, mask, matrices, roll.episode.ravel()[idx], net.config.object_features,
                  UPDATE_OVERHEAD)  # fmt: skip
    logps, entropies, values = [], [], []
    for g in groups:
        logits, value = group_logits(net, g)
        logp_all = th.log_softmax(logits, -1)
        pos = th.from_numpy(g.positions(act))
        logps.append(logp_all.gather(1, pos[:, None])[:, 0])
        entropies.append(-(logp_all.exp() * logp_all.clamp(min=-1e8)).sum(-1))
        values.append(value)
    order = idx[np.concatenate([g.rows for g in groups])]
    return order, th.cat(logps), th.cat(entropies), th.cat(values)


def _update(net: Any, opt: Any, roll: _Rollout, config: SetPPOConfig, rng: Any) -> dict[str, float]:
    """PPO's clipped update over the rollout (``epochs`` passes)."""
    import torch as th

    adv, ret = _advantages(roll, config)
    logp0, adv, ret = roll.logp.ravel(), adv.ravel(), ret.ravel()
    matrices = np.stack(roll.matrices)
    stats: dict[str, list[float]] = {"policy": [], "value": [], "entropy": [], "kl": []}
    for _ in range(config.epochs):
        for idx in _minibatches(roll, config.minibatches, rng):
            sel, logp, entropies, value = _minibatch_terms(net, roll, idx, matrices)
            ratio = th.exp(logp - th.from_numpy(logp0[sel]))
            a = th.from_numpy(adv[sel])
            a = (a - a.mean()) / (a.std() + 1e-8)
            pg = th.max(-a * ratio, -a * th.clamp(ratio, 1 - config.clip, 1 + config.clip)).mean()
            v_loss = 0.5 * ((value - th.from_numpy(ret[sel])) ** 2).mean()
            entropy = entropies.mean()
            loss = pg + config.vf_coef * v_loss - config.ent_coef * entropy
            opt.zero_grad()
            loss.backward()
            th.nn.utils.clip_grad_norm_(net.parameters(), config.max_grad_norm)
            opt.step()
            with th.no_grad():
                stats["kl"].append(float(((ratio - 1) - th.log(ratio)).mean()))
            stats["policy"].append(pg.item())
            stats["value"].append(v_loss.item())
            stats["entropy"].append(entropy.item())
    return {k: float(np.mean(v)) for k, v in stats.items()}


def save_checkpoint(path: Path, net: Any, meta: dict[str, Any]) -> None:
    """One file: format, the network's config, its weights and ``meta`` (written atomically;
    readable with ``torch.load(weights_only=True)``)."""
    import io

    import torch as th

    buf = io.BytesIO()
    state = {k: v.detach().clone() for k, v in net.state_dict().items()}
    th.save(
        {
            "format": SET_POLICY_FORMAT,
            "network": net.config.to_dict(),
            "state_dict": state,
            "meta": json.dumps(meta),
        },
        buf,
    )
    atomic_write_bytes(path, buf.getvalue())


def _network(config: SetPPOConfig) -> Any:
    from vsg_sim.envs.observation import flat_feature_names
    from vsg_sim.rl.set_policy import SetPointerNetwork, SetPolicyConfig

    with_var = config.variability is not None
    return SetPointerNetwork(
        SetPolicyConfig(
            object_features=len(flat_feature_names(with_var)),
            with_variability=with_var,
            hidden=config.hidden,
            heads=config.heads,
            layers=config.layers,
            pairwise=config.pairwise,
        )
    )


def _log(out: Path, record: dict[str, Any], progress: bool) -> None:
    with (out / "progress.jsonl").open("a") as fh:
        fh.write(json.dumps(record) + "\n")
    if progress:
        print(
            " ".join(
                f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in record.items()
            ),
            flush=True,
        )


def train_set_ppo(config: SetPPOConfig, out: Path | str, progress: bool = True) -> SetTrainResult:
    """Train the set-pointer policy; checkpoints, card and progress log in ``out``."""
    import torch as th

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "progress.jsonl").unlink(missing_ok=True)
    th.set_num_threads(config.threads)
    th.manual_seed(config.seed)
    rng = np.random.default_rng([config.seed, 17])
    t_setup = time.perf_counter()
    table = _variability_table(config, config.split)
    env = _make_env(config, config.num_envs, config.split, table)
    same = config.select_split == config.split
    eval_table = table if same else _variability_table(config, config.select_split)
    eval_env = _make_env(config, config.eval_episodes, config.select_split, eval_table)
    if same:  # the same pairs and env config: one table cache (a pair's tables built once)
        eval_env.host._table_cache = env.host._table_cache
    net = _network(config)
    opt = th.optim.Adam(net.parameters(), lr=config.learning_rate, eps=1e-5)
    obs, _ = env.reset(seed=config.seed * 100_003)
    state: dict[str, Any] = {
        "obs": obs, "done": np.zeros(config.num_envs, bool),
        "returns": [], "lengths": [], "distances": [],
    }  # fmt: skip
    roll = _Rollout(config.n_steps, config.num_envs, obs.shape[1], config.max_objects)
    per_update = config.n_steps * config.num_envs
    updates = max(1, math.ceil(config.timesteps / per_update))
    steps, best, best_step, evaluations = 0, math.inf, 0, []
    t0, next_eval = time.perf_counter(), config.eval_every
    _log(out, {"event": "setup", "setup_s": round(t0 - t_setup, 1)}, progress)
    for u in range(updates):
        for group in opt.param_groups:
            group["lr"] = config.learning_rate * (1.0 - u / updates)
        _collect(net, env, state, roll, config.reward_scale)
        losses = _update(net, opt, roll, config, rng)
        steps += per_update
        wall = time.perf_counter() - t0
        recent = state["distances"][-200:]
        _log(out, {
            "event": "update", "steps": steps, "steps_per_s": round(steps / wall, 1),
            "episodes": len(state["distances"]),
            "episode_r": float(np.mean(state["returns"][-200:])) if recent else math.nan,
            "episode_l": float(np.mean(state["lengths"][-200:])) if recent else math.nan,
            "distance_m": float(np.mean(recent)) if recent else math.nan, **losses,
        }, progress)  # fmt: skip
        if steps >= next_eval or u == updates - 1:
            next_eval += config.eval_every
            figures = evaluate_greedy(net, eval_env, config.eval_seed)
            evaluations.append({"steps": steps, **figures})
            meta = {"steps": steps, "config": _jsonable(config), "validation": figures}
            save_checkpoint(out / "last.pt", net, meta)
            if figures["mean_m"] < best:
                best, best_step = figures["mean_m"], steps
                save_checkpoint(
                    out / "policy.pt", net, {**meta, "selected_on": config.select_split}
                )
            _log(out, {"event": "evaluate", "steps": steps, **figures, "best_m": best}, progress)
    wall = time.perf_counter() - t0
    env.close()
    eval_env.close()
    result = SetTrainResult(
        out, steps, wall, steps / wall, len(state["distances"]), best_step, best, evaluations
    )
    _write_card(out, config, result)
    return result


def _jsonable(config: SetPPOConfig) -> dict[str, Any]:
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(config).items()}


def _write_card(out: Path, config: SetPPOConfig, result: SetTrainResult) -> None:
    card = {
        "format": SET_POLICY_FORMAT,
        "selected": "policy.pt",
        "selected_on": config.select_split,
        "selected_step": result.best_step,
        "selection_mean_m": round(result.best_validation_m, 3),
        "timesteps": result.timesteps,
        "wall_s": round(result.wall_s, 1),
        "steps_per_s": round(result.steps_per_s, 1),
        "episodes": result.episodes,
        "evaluations": result.evaluations,
        "config": _jsonable(config),
    }
    atomic_write_text(out / "policy.json", json.dumps(card, indent=2) + "\n")


def tiny_config(**overrides: Any) -> SetPPOConfig:
    """A config of a few thousand steps (tests, smoke runs)."""
    base = SetPPOConfig(
        timesteps=2048, num_envs=16, n_steps=32, eval_every=1024, eval_episodes=8, hidden=32
    )
    return replace(base, **overrides)


__all__ = [
    "SET_POLICY_FORMAT",
    "SetPPOConfig",
    "SetTrainResult",
    "evaluate_greedy",
    "save_checkpoint",
    "tiny_config",
    "train_set_ppo",
]
