"""Train the MaskablePPO baseline (sb3-contrib) on ``VSGChangeDetection-v0``.

The env is the registered one in its flat variant with the shipped model's predicted
variability; each episode asks for ``n`` changes drawn from ``n_values`` (a seeded wrapper).
The policy is :mod:`vsg_sim.rl.policy`'s object-set network. Outputs in ``out``:
``policy.pt`` (the network's weights, ``torch.load(weights_only=True)``), ``policy.json`` (its
card: sizes, config, steps, wall time, versions) and ``model.zip`` (the whole sb3 model, to
continue training). sb3-contrib is the optional ``rl`` extra.
"""

from __future__ import annotations

import json
import math
import pickle
import platform
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import gymnasium
import numpy as np

from vsg_sim.data.fileio import atomic_write_text

#: Version of the policy files' layout (``policy.json["format"]``).
POLICY_FORMAT = 1


class RLDependencyError(ImportError):
    """sb3-contrib is missing; the message says how to install it."""


def require_sb3() -> Any:
    """The ``sb3_contrib`` module, or :class:`RLDependencyError` with the fix."""
    try:
        import sb3_contrib
    except ImportError as exc:
        raise RLDependencyError(
            "training the PPO baseline needs sb3-contrib: pip install 'vsg-sim[rl]' "
            "(or pip install 'sb3-contrib>=2.9' -c constraints.txt)"
        ) from exc
    return sb3_contrib


@dataclass(frozen=True)
class PPOConfig:
    """Options of :func:`train_ppo` (one source of defaults for the CLI).

    Attributes:
        timesteps: env steps to train for.
        seed: seeds the model (torch), the envs' resets and the ``n`` draws.
        n_envs: envs stepped per rollout (``vec="subproc"``: one process each).
        vec: ``"dummy"`` (one process) or ``"subproc"``.
        split: the data set split episodes come from. Default ``"validation"``: DeltaVSG never
            trained on it, so its predictions are as good as they will be on the test split.
        n_values: changes to find per episode, drawn uniformly at each reset.
        max_objects: the env's padded object count.
        variability: ``"default"`` (shipped DeltaVSG), a checkpoint path, or ``None``.
        dataset: a 3RScan-format folder, ``None`` for the default synthetic set.
        n_steps, batch_size, n_epochs, learning_rate, gamma, gae_lambda, ent_coef,
            clip_range: PPO's, per env (sb3's names).
        hidden: width of the object-set network.
        reward_scale: rewards are multiplied by this for learning (metres -> tens of metres).
    """

    timesteps: int = 100_000
    seed: int = 0
    n_envs: int = 4
    vec: Literal["dummy", "subproc"] = "dummy"
    split: str = "validation"
    n_values: tuple[int, ...] = (1, 2, 3, 5)
    max_objects: int = 96
    variability: str | None = "default"
    dataset: str | None = None
    n_steps: int = 128
    batch_size: int = 256
    n_epochs: int = 4
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    ent_coef: float = 0.01
    clip_range: float = 0.2
    hidden: int = 64
    reward_scale: float = 0.1

    def __post_init__(self) -> None:
        for name in ("timesteps", "n_envs", "max_objects", "n_steps", "batch_size", "n_epochs"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"PPOConfig.{name} must be an int >= 1, got {v!r}")
        if self.vec not in ("dummy", "subproc"):
            raise ValueError(f"PPOConfig.vec must be 'dummy' or 'subproc', got {self.vec!r}")
        if not self.n_values or any(
            isinstance(n, bool) or not isinstance(n, int) or n < 1 for n in self.n_values
        ):
            raise ValueError(f"PPOConfig.n_values must be ints >= 1, got {self.n_values!r}")
        for name in ("learning_rate", "reward_scale", "clip_range"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"PPOConfig.{name} must be a positive number, got {v!r}")
        for name in ("gamma", "gae_lambda"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and 0 < v <= 1):
                raise ValueError(f"PPOConfig.{name} must be in (0, 1], got {v!r}")
        if not (isinstance(self.ent_coef, int | float) and self.ent_coef >= 0):
            raise ValueError(f"PPOConfig.ent_coef must be >= 0, got {self.ent_coef!r}")


class RandomChangeCount(gymnasium.Wrapper[Any, Any, Any, Any]):
    """Asks each episode for ``n`` changes drawn uniformly from ``n_values`` (own seeded rng:
    the draw happens before the env's reset, so the env's ``np_random`` stays untouched)."""

    def __init__(self, env: gymnasium.Env[Any, Any], n_values: tuple[int, ...], seed: int) -> None:
        super().__init__(env)
        self.n_values = tuple(int(n) for n in n_values)
        self._rng = np.random.default_rng(seed)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        if seed is not None:
            self._rng = np.random.default_rng([seed, 7919])
        opts = dict(options or {})
        opts.setdefault("n", int(self._rng.choice(self.n_values)))
        return self.env.reset(seed=seed, options=opts)


class ScaledReward(gymnasium.RewardWrapper[Any, Any]):
    """Reward times ``scale`` (learning only; evaluations read ``info`` distances)."""

    def __init__(self, env: gymnasium.Env[Any, Any], scale: float) -> None:
        super().__init__(env)
        self.scale = float(scale)

    def reward(self, reward: Any) -> float:
        return float(reward) * self.scale

    def snapshot(self) -> bytes:
        """The wrapped env as it stands (mid-episode: its world, generators, step count),
        pickled where it lives (a subprocess worker too), for a training checkpoint."""
        return pickle.dumps(self.env, protocol=pickle.HIGHEST_PROTOCOL)

    def restore(self, blob: bytes) -> None:
        """Continue with the env of :meth:`snapshot` (the inverse)."""
        self.env = pickle.loads(blob)


class _MakeTrainingEnv:
    """A picklable env factory (subprocess workers); ``variability`` is the precomputed table
    (or None), shared by every env."""

    def __init__(self, config: PPOConfig, rank: int, variability: Any) -> None:
        self.config = config
        self.rank = rank
        self.variability = variability

    def __call__(self) -> gymnasium.Env[Any, Any]:
        import vsg_sim.envs

        cfg = self.config
        env: gymnasium.Env[Any, Any] = gymnasium.make(
            vsg_sim.envs.ENV_ID,
            dataset=cfg.dataset,
            split=cfg.split,
            max_objects=cfg.max_objects,
            observation="flat",
            variability=self.variability,
            max_episode_steps=cfg.max_objects,
        )
        env = RandomChangeCount(env, cfg.n_values, seed=cfg.seed * 1000 + self.rank)
        return ScaledReward(env, cfg.reward_scale)


@dataclass(frozen=True)
class TrainResult:
    """What :func:`train_ppo` made: the files and the run's figures."""

    out: Path
    timesteps: int
    wall_s: float
    episodes: int
    mean_distance_last_100: float


def train_ppo(
    config: PPOConfig,
    out: Path | str,
    progress: bool = True,
    *,
    checkpoint_every: int | None = None,
    resume: bool | Literal["auto"] = False,
    restart: bool = False,
) -> TrainResult:
    """Train MaskablePPO with the object-set policy; write the policy files into ``out``.

    ``checkpoint_every`` env steps (at the next rollout boundary) the run's whole state is
    saved in ``out``; ``resume`` continues from it, giving the uninterrupted run's policy
    (:mod:`vsg_sim.rl.train_progress`; ``"auto"``: only if its options are these);
    ``restart`` discards it.
    """
    sb3c = require_sb3()
    import torch

    from vsg_sim.rl.train_progress import PPOProgress

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    checkpoints = PPOProgress(out, _fingerprint(config), checkpoint_every, resume, restart)
    saved = checkpoints.start()  # refuses other options before any work
    torch.set_num_threads(1)  # tiny networks: threads only add noise and contention
    venv = _training_envs(config)
    probe = venv.observation_space.shape
    f, _ = _object_features(config)
    if probe is None or (probe[0] - 1) != config.max_objects * f:
        raise RuntimeError(f"unexpected flat observation shape {probe} for F={f}")
    distances: list[float] = []
    before = 0.0
    if saved is None:
        model = _new_model(sb3c, config, venv)
    else:
        model, resumed = checkpoints.restore(saved, sb3c.MaskablePPO, venv)
        distances, before = resumed.distances, resumed.wall_s
    t0 = time.perf_counter()
    clock = lambda: before + time.perf_counter() - t0  # noqa: E731
    model.learn(
        total_timesteps=config.timesteps - int(model.num_timesteps),
        callback=_progress_callback(config.timesteps, progress, distances, checkpoints, clock),
        reset_num_timesteps=saved is None,
    )
    wall = clock()
    venv.close()
    mean_last = float(np.nanmean(distances[-100:])) if distances else math.nan
    _save_policy(out, model, _policy_card(config, model, len(distances), wall, mean_last))
    checkpoints.finish()
    return TrainResult(
        out=out,
        timesteps=int(model.num_timesteps),
        wall_s=wall,
        episodes=len(distances),
        mean_distance_last_100=mean_last,
    )


def _fingerprint(config: PPOConfig) -> dict[str, Any]:
    """The options a resumed run must share: the config and the digests of its inputs."""
    from vsg_sim.runtime.journal import file_digest

    data = None if config.dataset is None else file_digest(Path(config.dataset) / "3RScan.json")
    model = config.variability
    model_digest = None if model in (None, "default") else file_digest(str(model))
    return {**asdict(config), "dataset_sha256": data, "variability_sha256": model_digest}


def _new_model(sb3c: Any, config: PPOConfig, venv: Any) -> Any:
    """A fresh MaskablePPO with the object-set policy on ``venv``."""
    from vsg_sim.rl.policy import object_set_policy_class

    f, with_var = _object_features(config)
    return sb3c.MaskablePPO(
        object_set_policy_class(),
        venv,
        n_steps=config.n_steps,
        batch_size=config.batch_size,
        n_epochs=config.n_epochs,
        learning_rate=config.learning_rate,
        gamma=config.gamma,
        gae_lambda=config.gae_lambda,
        ent_coef=config.ent_coef,
        clip_range=config.clip_range,
        policy_kwargs={
            "object_features": f,
            "with_variability": with_var,
            "hidden": config.hidden,
        },
        seed=config.seed,
        device="cpu",
        verbose=0,
    )


def _training_envs(config: PPOConfig) -> Any:
    """The monitored, seeded vector env of ``config.n_envs`` training envs (one process, or
    one subprocess each), all sharing one precomputed variability table."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    from vsg_sim.rl.factory import precompute_variability

    table = (
        None
        if config.variability is None
        else precompute_variability(
            config.variability,
            dataset=config.dataset,
            split=config.split,
            max_objects=config.max_objects,
        )
    )  # each scan predicted once, for every env (and no model in subprocess workers)
    fns = [_MakeTrainingEnv(config, rank, table) for rank in range(config.n_envs)]
    inner = (
        DummyVecEnv(fns)  # type: ignore[arg-type]
        if config.vec == "dummy"
        else SubprocVecEnv(fns, start_method="spawn")  # type: ignore[arg-type]
    )
    venv = VecMonitor(inner)
    venv.seed(config.seed)
    return venv


def _progress_callback(
    total: int, progress: bool, distances: list[float], checkpoints: Any, clock: Any
) -> Any:
    """An sb3 callback that appends every finished episode's total distance to ``distances``,
    shows a progress bar (``progress``) with the mean of the last 100 and saves the run at
    rollout boundaries when ``checkpoints`` says it is due."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Progress(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.bar: Any = None

        def _on_training_start(self) -> None:
            from tqdm import tqdm

            done = int(self.model.num_timesteps)
            self.bar = tqdm(
                total=total, initial=done, desc="ppo", unit="step", disable=not progress
            )

        def _on_rollout_start(self) -> None:
            steps = int(self.model.num_timesteps)
            if steps > 0 and checkpoints.due(steps):
                checkpoints.save(self.model, self.training_env, distances, clock())

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", ()):
                if "episode" in info:
                    distances.append(float(info.get("total_distance", math.nan)))
            self.bar.update(self.training_env.num_envs)
            if distances and self.n_calls % 50 == 0:
                self.bar.set_postfix(dist=f"{np.nanmean(distances[-100:]):.2f} m")
            return True

        def _on_training_end(self) -> None:
            self.bar.close()

    return Progress()


def _policy_card(
    config: PPOConfig, model: Any, episodes: int, wall: float, mean_last: float
) -> dict[str, Any]:
    """``policy.json``: the network's sizes, the config, the run's figures and versions."""
    f, with_var = _object_features(config)
    return {
        "format": POLICY_FORMAT,
        "network": {"object_features": f, "with_variability": with_var, "hidden": config.hidden},
        "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(config).items()},
        "timesteps": int(model.num_timesteps),
        "episodes": episodes,
        "wall_s": round(wall, 1),
        "mean_distance_last_100": None if math.isnan(mean_last) else round(mean_last, 3),
        "versions": _versions(),
    }


def _save_policy(out: Path, model: Any, card: dict[str, Any]) -> None:
    """``policy.pt`` (the network's weights, written atomically), ``model.zip`` (the whole
    sb3 model) and ``policy.json`` (``card``)."""
    import torch

    network = model.policy.mlp_extractor.network
    torch.save(network.state_dict(), out / "policy.pt.tmp")
    (out / "policy.pt.tmp").replace(out / "policy.pt")
    model.save(out / "model.zip")
    atomic_write_text(out / "policy.json", json.dumps(card, indent=2) + "\n")


def _object_features(config: PPOConfig) -> tuple[int, bool]:
    from vsg_sim.envs.observation import flat_feature_names

    with_var = config.variability is not None
    return len(flat_feature_names(with_var)), with_var


def _versions() -> dict[str, str]:
    import importlib.metadata as md

    out = {"python": platform.python_version()}
    for pkg in ("torch", "gymnasium", "stable_baselines3", "sb3_contrib", "mujoco"):
        try:
            out[pkg] = md.version(pkg.replace("_", "-"))
        except md.PackageNotFoundError:
            out[pkg] = "absent"
    return out


__all__ = [
    "POLICY_FORMAT",
    "PPOConfig",
    "RLDependencyError",
    "RandomChangeCount",
    "ScaledReward",
    "TrainResult",
    "require_sb3",
    "train_ppo",
]
