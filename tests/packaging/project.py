"""What the packaging tests read from the repository: pyproject.toml and the packages on disk."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from packaging.requirements import Requirement

REPO = Path(__file__).resolve().parents[2]
#: The one top-level import package the wheel ships (``envs`` and ``planners`` are names of
#: other distributions on the package index: they ship inside it).
TOP_LEVEL_PACKAGES = ("vsg_sim",)
#: Repository folders shipped as subpackages of vsg_sim (symlinked into vsg_sim/ in the checkout).
MAPPED_FOLDERS = {
    "vsg_sim.assets": "assets",
    "vsg_sim.envs": "envs",
    "vsg_sim.planners": "planners",
}


def pyproject() -> dict[str, Any]:
    """The parsed ``pyproject.toml`` of the checkout."""
    with (REPO / "pyproject.toml").open("rb") as f:
        return tomllib.load(f)


def packages_on_disk() -> set[str]:
    """Dotted names of every regular package (a folder with ``__init__.py``) of the project."""
    found = set()
    for init in (REPO / "vsg_sim").rglob("__init__.py"):  # rglob does not enter the symlinks
        found.add(".".join(init.parent.relative_to(REPO).parts))
    for package, folder in MAPPED_FOLDERS.items():
        for init in (REPO / folder).rglob("__init__.py"):
            found.add(".".join((package, *init.parent.relative_to(REPO / folder).parts)))
    return found


def lower_bound(requirement: Requirement) -> str:
    """The version of the single ``>=`` specifier of ``requirement``.

    Raises:
        ValueError: the requirement has no ``>=`` bound or more than one specifier.
    """
    specs = list(requirement.specifier)
    if len(specs) != 1 or specs[0].operator != ">=":
        raise ValueError(f"{requirement}: expected exactly one '>=' lower bound")
    return specs[0].version


def lowest_constraints(requirements: list[str]) -> list[str]:
    """pip constraints that pin each requirement to its lower bound (``name==bound``)."""
    return [f"{req.name}=={lower_bound(req)}" for req in (Requirement(r) for r in requirements)]
