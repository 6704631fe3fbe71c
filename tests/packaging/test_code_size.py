"""Code size (issue 19): no function over 80 lines and no module over 600 in the packages.

The packages are ``vsg_sim/`` and the top-level ``envs/`` and ``planners/`` it ships as
``vsg_sim.envs`` / ``vsg_sim.planners``. In the checkout those two are symlinks inside
``vsg_sim/``: the scan reads the real folders and never follows a symlink, so every file is
measured once. A function's length counts from its ``def`` line to its last line (decorators
aside), nested functions and methods included; a module's is its number of lines.
"""

from __future__ import annotations

import ast
import os
from pathlib import Path

from tests.packaging.project import REPO

MAX_FUNCTION_LINES = 80
MAX_MODULE_LINES = 600
#: The folders scanned, relative to the repository root.
SOURCE_FOLDERS = ("vsg_sim", "envs", "planners")
#: Functions allowed over the limit (none: split a long function by meaning instead).
ALLOWED_LONG_FUNCTIONS: frozenset[tuple[str, str]] = frozenset()


def source_files() -> list[Path]:
    """Every ``.py`` file of the packages, once each (``os.walk`` follows no symlink)."""
    files = []
    for folder in SOURCE_FOLDERS:
        for root, _dirs, names in os.walk(REPO / folder):
            files += [Path(root) / n for n in names if n.endswith(".py")]
    return sorted(files)


def function_lengths(path: Path) -> list[tuple[str, int]]:
    """(qualified name, lines) of every function and method defined in ``path``."""
    out: list[tuple[str, int]] = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                assert child.end_lineno is not None
                out.append((prefix + child.name, child.end_lineno - child.lineno + 1))
                visit(child, f"{prefix}{child.name}.")
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.")
            else:
                visit(child, prefix)

    visit(ast.parse(path.read_text(encoding="utf-8"), filename=str(path)), "")
    return out


def long_functions() -> dict[tuple[str, str], int]:
    """(file relative to the repository, qualified name) -> lines, for functions over the limit."""
    return {
        (path.relative_to(REPO).as_posix(), name): n
        for path in source_files()
        for name, n in function_lengths(path)
        if n > MAX_FUNCTION_LINES
    }


def test_the_scan_reads_each_package_file_once() -> None:
    files = source_files()
    assert len({f.resolve() for f in files}) == len(files)
    scanned = {f.relative_to(REPO).parts[0] for f in files}
    assert scanned == set(SOURCE_FOLDERS)
    inside_links = {("vsg_sim", "envs"), ("vsg_sim", "planners")}
    assert not any(f.relative_to(REPO).parts[:2] in inside_links for f in files)


def test_no_function_over_80_lines() -> None:
    offenders = {k: n for k, n in long_functions().items() if k not in ALLOWED_LONG_FUNCTIONS}
    listing = "\n".join(
        f"  {path}: {name} ({n} lines)" for (path, name), n in sorted(offenders.items())
    )
    assert not offenders, (
        f"{len(offenders)} functions over {MAX_FUNCTION_LINES} lines; split them by meaning "
        f"(helpers named for what they do, dataclasses for values that travel together):\n"
        f"{listing}"
    )


def test_the_allowlist_holds_only_functions_still_too_long() -> None:
    stale = sorted(ALLOWED_LONG_FUNCTIONS - set(long_functions()))
    assert not stale, (
        "these functions are no longer over the limit (or gone): remove them from "
        f"ALLOWED_LONG_FUNCTIONS: {', '.join(f'{p}: {name}' for p, name in stale)}"
    )


def test_no_module_over_600_lines() -> None:
    sizes = {
        f.relative_to(REPO).as_posix(): len(f.read_text(encoding="utf-8").splitlines())
        for f in source_files()
    }
    offenders = {p: n for p, n in sizes.items() if n > MAX_MODULE_LINES}
    listing = "\n".join(f"  {p} ({n} lines)" for p, n in sorted(offenders.items()))
    assert not offenders, (
        f"{len(offenders)} modules over {MAX_MODULE_LINES} lines; move a cohesive part to a "
        f"module of its own:\n{listing}"
    )
