"""pyproject.toml against the checkout: packages, package data, licence and version bounds."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

import pytest
from packaging.requirements import Requirement
from packaging.version import Version

from tests.packaging.project import (
    MAPPED_FOLDERS,
    REPO,
    lower_bound,
    lowest_constraints,
    packages_on_disk,
    pyproject,
)


def test_every_package_on_disk_is_listed() -> None:
    setuptools = pyproject()["tool"]["setuptools"]
    listed = set(setuptools["packages"])
    missing = sorted(packages_on_disk() - listed)
    assert not missing, f"add {missing} to [tool.setuptools] packages in pyproject.toml"
    assert listed - packages_on_disk() == {"vsg_sim.assets"}


def test_assets_are_the_package_data_of_vsg_sim_assets() -> None:
    setuptools = pyproject()["tool"]["setuptools"]
    assert setuptools["package-data"]["vsg_sim.assets"] == ["**/*"]
    assert (REPO / "assets" / "taxonomy" / "classes.tsv").is_file()


def test_envs_and_planners_ship_inside_vsg_sim() -> None:
    """The fixed top-level folders are mapped into vsg_sim for the wheel and symlinked into it
    for the checkout, so one import name works in both."""
    assert pyproject()["tool"]["setuptools"]["package-dir"] == MAPPED_FOLDERS
    for package, folder in MAPPED_FOLDERS.items():
        if folder == "assets":
            continue
        link = REPO / "vsg_sim" / package.split(".")[1]
        assert link.is_symlink() and link.resolve() == (REPO / folder).resolve(), link
    assert "envs" not in pyproject()["tool"]["setuptools"]["packages"]


def test_the_package_is_typed() -> None:
    assert (REPO / "vsg_sim" / "py.typed").is_file()
    assert pyproject()["tool"]["setuptools"]["package-data"]["vsg_sim"] == ["py.typed"]


def test_no_module_imports_the_top_level_folders_by_their_own_name() -> None:
    """``import envs`` / ``import planners`` would load a second copy of the modules (and, from
    a wheel, fail): everything imports ``vsg_sim.envs`` and ``vsg_sim.planners``."""
    import re

    pattern = re.compile(r"^\s*(from|import)\s+(envs|planners)\b", re.MULTILINE)
    offenders = []
    for folder in ("vsg_sim", "envs", "planners", "tests", "benchmarks"):
        for path in (REPO / folder).rglob("*.py"):
            if pattern.search(path.read_text(encoding="utf-8")):
                offenders.append(str(path.relative_to(REPO)))
    assert not offenders, offenders


def test_licence_is_the_declared_mit() -> None:
    project = pyproject()["project"]
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]
    text = (REPO / "LICENSE").read_text()
    assert text.startswith("MIT License\n") and "WITHOUT WARRANTY OF ANY KIND" in text
    assert not any(c.startswith("License ::") for c in project["classifiers"])  # PEP 639


def _all_requirements() -> list[str]:
    project = pyproject()["project"]
    extras = project["optional-dependencies"]
    return [*project["dependencies"], *(r for reqs in extras.values() for r in reqs)]


@pytest.mark.parametrize("requirement", _all_requirements())
def test_lower_bound_is_within_what_this_environment_tests(requirement: str) -> None:
    """Each bound is one ``>=`` that the versions the suite runs on satisfy."""
    req = Requirement(requirement)
    lower_bound(req)  # exactly one '>=': the wheel test can pin it
    try:
        installed = Version(version(req.name))
    except PackageNotFoundError:
        pytest.skip(f"{req.name} is not installed here (an extra)")
    assert req.specifier.contains(installed, prereleases=True), (req, installed)


def test_lowest_constraints_pin_every_dependency() -> None:
    deps = pyproject()["project"]["dependencies"]
    pins = lowest_constraints(deps)
    assert len(pins) == len(deps)
    assert "rerun-sdk==0.46.1" in pins and all("==" in p for p in pins)
    with pytest.raises(ValueError, match="lower bound"):
        lowest_constraints(["numpy<3"])
