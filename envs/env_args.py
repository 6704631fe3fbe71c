"""Checking the arguments of :class:`~vsg_sim.envs.change_detection.VSGChangeDetectionEnv`.

The constructor's (backend, render mode, config with its overrides, variability source),
``reset``'s options and whether ``step``'s action is masked: each is turned into what the env
keeps, or refused with a ``TypeError`` / ``ValueError`` that says what to pass instead.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vsg_sim.envs.config import EnvConfig

#: The env's backends: the MuJoCo simulation (reference, renders) and its precomputed tables.
BACKENDS = ("mujoco", "tables")
#: The options ``reset(options=...)`` accepts.
RESET_OPTIONS = ("dataset_root", "scene_id", "pair", "n")


def check_backend(backend: str, render_mode: str | None) -> None:
    """``backend`` is one of :data:`BACKENDS`, and can render when a ``render_mode`` is set."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "tables" and render_mode is not None:
        raise ValueError(
            f"render_mode={render_mode!r} needs backend='mujoco': the tables backend keeps "
            "no MuJoCo world to render (pass backend='mujoco' to render or record)"
        )


def check_render_mode(render_mode: str | None, render_modes: Collection[str]) -> None:
    """``render_mode`` is None or one the env's metadata lists."""
    if render_mode is not None and render_mode not in render_modes:
        raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")


def check_variability(variability: object) -> None:
    """A variability source, when given, is a callable (the protocol is not checkable)."""
    if variability is not None and not callable(variability):
        raise TypeError(
            "variability must be a callable scan -> (instance_ids, (K, 3) probabilities)"
        )


def resolve_config(
    config: EnvConfig | Mapping[str, Any] | None, overrides: Mapping[str, Any], backend: str
) -> EnvConfig:
    """The env's config: ``config`` (an :class:`EnvConfig`, its ``to_dict()`` or None for the
    defaults) with ``overrides`` replacing its top-level fields; the tables backend forces
    ``episodic_drives`` on unless it was explicitly set off (then a ``ValueError``)."""
    resolved = _with_overrides(_as_config(config), overrides)
    if backend == "tables" and not resolved.episodic_drives:
        if _explicit_episodic_drives(config, overrides) is False:
            raise ValueError(
                "backend='tables' needs episodic_drives=True (its tables are the drives "
                "from finitely many rest poses): leave episodic_drives unset or use "
                "backend='mujoco'"
            )
        # the tables backend always runs episodic drives (documented in EnvConfig)
        resolved = replace(resolved, episodic_drives=True)
    if backend == "tables" and resolved.odometry.noisy:
        raise ValueError(
            f"backend='tables' cannot run odometry noise (EnvConfig.odometry={resolved.odometry}): "
            "its drives are tabulated from finitely many rest poses and drift makes the poses "
            "continuous; use backend='mujoco' (episodic or not), or odometry rates of 0"
        )
    return resolved


def _as_config(config: EnvConfig | Mapping[str, Any] | None) -> EnvConfig:
    if config is None:
        return EnvConfig()
    if isinstance(config, Mapping):
        return EnvConfig.from_dict(config)
    if not isinstance(config, EnvConfig):
        raise TypeError(
            f"config must be an EnvConfig or a mapping of its fields, got {type(config).__name__}"
        )
    return config


def _with_overrides(config: EnvConfig, overrides: Mapping[str, Any]) -> EnvConfig:
    if not overrides:
        return config
    known = {f.name for f in fields(EnvConfig)}
    bad = sorted(set(overrides) - known)
    if bad:
        raise TypeError(f"unknown VSGChangeDetectionEnv options {bad}; known: {sorted(known)}")
    return replace(config, **overrides)


def _explicit_episodic_drives(
    config: EnvConfig | Mapping[str, Any] | None, overrides: Mapping[str, Any]
) -> Any:
    """``episodic_drives`` as the caller wrote it (an override, else a config mapping's key),
    None when unset: an EnvConfig's default cannot be told from an explicit value."""
    explicit = overrides.get("episodic_drives", None)
    if explicit is None and isinstance(config, Mapping):
        explicit = config.get("episodic_drives", None)
    return explicit


def check_reset_options(options: Mapping[str, Any] | None) -> dict[str, Any]:
    """A copy of ``reset``'s options, refusing names outside :data:`RESET_OPTIONS`."""
    out = dict(options or {})
    unknown = set(out) - set(RESET_OPTIONS)
    if unknown:
        raise ValueError(
            f"unknown reset options {sorted(unknown)}; known: {', '.join(RESET_OPTIONS)}"
        )
    return out


def masked_reason(k: int, object_ids: NDArray[np.int64], visited: NDArray[np.bool_]) -> str | None:
    """Why action ``k`` (inside the space) is masked now, or None when it is allowed: a padding
    row past the episode's objects ``object_ids``, or an object already ``visited``."""
    n = len(object_ids)
    if k >= n:
        return (
            f"action {k} is a padding row: this episode has {n} objects (0..{n - 1}); "
            "use info['action_mask'] or action_masks()"
        )
    if visited[k]:
        return f"action {k} (object {int(object_ids[k])}) was already visited"
    return None


def changes_required(n: Any) -> int | None:
    """``n`` (the changes an episode asks for) as an int, or None (every change of the pair)."""
    if n is not None and (isinstance(n, bool) or not (isinstance(n, int | np.integer) and n >= 1)):
        raise ValueError(f"n must be None or an int >= 1, got {n!r}")
    return None if n is None else int(n)


__all__ = [
    "BACKENDS",
    "RESET_OPTIONS",
    "changes_required",
    "check_backend",
    "check_render_mode",
    "check_reset_options",
    "check_variability",
    "masked_reason",
    "resolve_config",
]
