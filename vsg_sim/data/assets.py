"""Where the shipped assets are: the one place that resolves them, for every module.

The repository keeps its assets (the taxonomy files, the default DeltaVSG checkpoint and its
model card) in the top-level ``assets/`` folder beside ``vsg_sim/``. A built wheel ships the same
folder as package data at ``vsg_sim/assets/`` (``pyproject.toml`` maps the package
``vsg_sim.assets`` onto ``assets/`` with setuptools' ``package-dir``). Both places are looked up
relative to the ``vsg_sim`` package that was actually imported, in this order:

1. ``importlib.resources.files("vsg_sim") / "assets"``: an installed wheel;
2. ``<checkout>/assets`` beside the imported ``vsg_sim/``: a source checkout on ``PYTHONPATH``
   or an editable install. A folder counts as a checkout only with its ``pyproject.toml``, so a
   stray ``site-packages/assets`` of some other distribution is never taken.

Because both are relative to the imported package, a checkout never reads another copy's assets
(e.g. an editable install of a different checkout in the same virtual environment).

>>> from vsg_sim.data.assets import asset_path
>>> asset_path("taxonomy", "classes.tsv")  # a pathlib.Path, raises AssetError when absent
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

#: The package whose data holds the assets in an installed wheel.
ASSETS_ANCHOR = "vsg_sim"
#: The name of the assets folder, inside the package (wheel) and at the checkout's top level.
ASSETS_FOLDER = "assets"


class AssetError(FileNotFoundError):
    """A shipped asset (taxonomy file, default checkpoint, ...) cannot be found."""


def asset_candidates(package_dir: Path) -> tuple[Path, ...]:
    """The folders that may hold the assets for a ``vsg_sim`` package at ``package_dir``.

    Returns the wheel location first, then the checkout location where ``package_dir`` lies in
    a source checkout (its parent holds ``pyproject.toml``).
    """
    candidates = [package_dir / ASSETS_FOLDER]
    root = package_dir.parent
    if (root / "pyproject.toml").is_file():
        candidates.append(root / ASSETS_FOLDER)
    return tuple(candidates)


def locate_assets(package_dir: Path) -> Path:
    """The first of :func:`asset_candidates` that is a folder, else the wheel location.

    Never raises: the returned folder may be missing, in which case :func:`asset_path` raises
    an :class:`AssetError` that names every place looked in.
    """
    candidates = asset_candidates(package_dir)
    return next((c for c in candidates if c.is_dir()), candidates[0])


def _package_dir() -> Path:
    """The directory of the imported ``vsg_sim`` package, through ``importlib.resources``."""
    root = importlib.resources.files(ASSETS_ANCHOR)
    # Installed wheels are unpacked (pip never installs zipped), so this is a real directory;
    # torch.load and the TSV readers need file-system paths, not a zip Traversable.
    if not isinstance(root, Path):
        raise AssetError(
            f"{ASSETS_ANCHOR} is imported from {root!r}, not a directory; install it with pip "
            "(unpacked) to use its assets"
        )
    return root


#: The folder of the shipped assets (see the module docstring for how it is found).
ASSETS_DIR: Path = locate_assets(_package_dir())
#: The shipped learned policy (MaskablePPO, ``python -m vsg_sim.rl train``; card beside it):
#: named here, below the parts that use it (the ``ppo`` planner, the benchmark's fingerprint).
DEFAULT_POLICY: Path = ASSETS_DIR / "policies" / "ppo_default.pt"


def asset_path(*parts: str) -> Path:
    """The path of a shipped asset below :data:`ASSETS_DIR`, e.g. ``asset_path("taxonomy")``.

    Raises:
        AssetError: the asset does not exist; the message lists where assets were looked for.
    """
    path = ASSETS_DIR.joinpath(*parts)
    if not path.exists():
        tried = " and ".join(str(c) for c in asset_candidates(_package_dir()))
        raise AssetError(
            f"{path}: shipped asset not found (vsg_sim looks for its assets in {tried}); "
            "reinstall vsg-sim (its wheel ships them as vsg_sim/assets) or run from a "
            "complete checkout"
        )
    return path
