"""The cache of the default synthetic set: generated on first use, reused afterwards."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path

from vsg_sim.data.fileio import writable_cache_dir
from vsg_sim.synth.config import CONFIG_FILE, GENERATOR_VERSION, GROUND_TRUTH_FILE, SynthConfig
from vsg_sim.synth.generator import write_synthetic

CACHE_ENV = "VSG_SIM_CACHE"


def cache_root(cache_dir: Path | str | None = None) -> Path:
    """The cache folder: ``cache_dir``, else ``$VSG_SIM_CACHE``, else
    ``$XDG_CACHE_HOME/vsg_sim``, else ``~/.cache/vsg_sim`` (where the cache is read; a cache
    that cannot be written is replaced by a temporary one when a set must be generated)."""
    if cache_dir is not None:
        return Path(cache_dir)
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    try:
        base = Path(xdg) if xdg else Path.home() / ".cache"
    except RuntimeError:  # no HOME and no passwd entry
        base = Path(tempfile.gettempdir())
    return base / "vsg_sim"


def _default_config(seed: int) -> SynthConfig:
    """The configuration of the default data set (a hook for tests)."""
    return SynthConfig(seed=seed)


def default_dataset_root(seed: int = 0, cache_dir: Path | str | None = None) -> Path:
    """The default synthetic set's root, generated on first use and reused afterwards.

    The folder is keyed by generator version and seed. Two processes racing both generate
    into private temporary folders; the first rename wins, the other is discarded.
    """
    return cached_dataset_root(_default_config(seed), cache_dir, f"seed{seed}")


def cached_dataset_root(
    config: SynthConfig, cache_dir: Path | str | None = None, key: str | None = None
) -> Path:
    """The root of the synthetic set of ``config`` in the cache, generated on first use.

    The folder is ``synthetic-v<version>-<key>``; the key defaults to the seed and, for a
    config other than the default of that seed, a digest of the config (so every distinct
    config has its own folder, e.g. a ``context_strength`` sweep).
    """
    if key is None:
        key = f"seed{config.seed}"
        if config != SynthConfig(seed=config.seed):
            text = json.dumps(config.to_json(), sort_keys=True)
            key += "-" + hashlib.sha256(text.encode()).hexdigest()[:10]
    name = f"synthetic-v{GENERATOR_VERSION}-{key}"
    root = cache_root(cache_dir) / name
    if (root / CONFIG_FILE).is_file() and (root / GROUND_TRUTH_FILE).is_file():
        return root  # also from a read-only cache
    hint = f"set {CACHE_ENV} to a writable folder to keep the set between runs"
    root = writable_cache_dir(root.parent, "vsg_sim", hint) / name
    if (root / CONFIG_FILE).is_file() and (root / GROUND_TRUTH_FILE).is_file():
        return root  # generated into the temporary cache by an earlier run
    tmp = Path(tempfile.mkdtemp(prefix=f".{root.name}.", suffix=".part", dir=root.parent))
    try:
        write_synthetic(tmp / "data", config)
        try:
            os.rename(tmp / "data", root)
        except OSError:
            if not (root / CONFIG_FILE).is_file():  # not a lost race: a real error
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return root


def resolve_data_root(root: Path | str | None) -> Path:
    """``root`` itself, or the default synthetic set (:func:`default_dataset_root`) when ``None``:
    what every command's ``--data`` / ``DIR`` default means."""
    return Path(root) if root is not None else default_dataset_root()
