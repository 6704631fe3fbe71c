"""The data flow of the architecture, checked on the code: imports go one way.

Every ``import`` of the project's own modules (at the top of a module or inside a function)
is read with ``ast``. Two rules:

* **layers**: a part imports only the parts below it (``ALLOWED``; docs/architecture.md);
* **no cycles**: no two modules import each other, directly or through others.
"""

from __future__ import annotations

import ast
import os
from collections import defaultdict
from pathlib import Path

from tests.packaging.project import REPO

#: Repository folders and the package each one is (envs/ and planners/ ship inside vsg_sim).
FOLDERS = {"vsg_sim": "vsg_sim", "envs": "vsg_sim.envs", "planners": "vsg_sim.planners"}
#: part -> the parts it may import (itself always). ``root``: the package's own modules
#: (``vsg_sim/__init__.py``, the ``python -m vsg_sim.X`` shims). ``stats`` (the module
#: ``vsg_sim.stats``, numpy only) imports nothing of the project; every part may import it.
ALLOWED: dict[str, set[str]] = {
    "stats": set(),
    "suggestions": set(),
    "data": {"suggestions"},
    "synth": {"data", "suggestions"},
    "runtime": {"data"},
    "planners": {"suggestions"},
    "envs": {"data", "synth", "planners"},
    "learning": {"data", "synth", "runtime", "suggestions"},
    "recording": {"data", "planners", "runtime"},
    "benchmark": {
        "data",
        "synth",
        "learning",
        "envs",
        "planners",
        "runtime",
        "recording",
        "suggestions",
    },
    "rl": {"data", "synth", "learning", "envs", "planners", "runtime", "suggestions"},
    "cli": {
        "data",
        "synth",
        "learning",
        "envs",
        "planners",
        "runtime",
        "recording",
        "benchmark",
        "rl",
        "suggestions",
    },
    "root": {"envs", "cli"},
}
for _part, _below in ALLOWED.items():
    if _part != "stats":
        _below.add("stats")


def modules() -> dict[str, Path]:
    """Dotted module name -> file, every module once (``os.walk`` follows no symlink)."""
    out = {}
    for folder, package in FOLDERS.items():
        for root, _dirs, names in os.walk(REPO / folder):
            for name in names:
                if not name.endswith(".py"):
                    continue
                rel = (Path(root) / name).relative_to(REPO / folder).with_suffix("")
                parts = [p for p in rel.parts if p != "__init__"]
                out[".".join([package, *parts])] = Path(root) / name
    return out


def part_of(module: str) -> str:
    """The part a module belongs to; ``python -m`` entry points (``__main__``) are the root;
    the module ``vsg_sim.stats`` is the part ``stats``."""
    parts = module.split(".")
    if parts[-1] == "__main__":
        return "root"
    return parts[1] if len(parts) > 1 and parts[1] in ALLOWED else "root"


def test_stats_is_its_own_part_that_imports_nothing_of_the_project() -> None:
    assert part_of("vsg_sim.stats") == "stats"
    assert not imports(modules()).get("vsg_sim.stats")


def imports(known: dict[str, Path]) -> dict[str, set[str]]:
    """module -> the project modules it imports (``from a.b import c``: ``a.b.c`` when that
    is a module, else ``a.b``)."""
    graph: dict[str, set[str]] = defaultdict(set)
    for module, path in known.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [
                    f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in known else node.module
                    for a in node.names
                ]
            for t in targets:
                if t.split(".")[0] == "vsg_sim" and t != module:
                    graph[module].add(t if t in known else t.rsplit(".", 1)[0])
    return graph


def test_every_part_imports_only_the_parts_below_it() -> None:
    known = modules()
    bad = []
    for module, targets in imports(known).items():
        mine = part_of(module)
        for t in sorted(targets):
            theirs = part_of(t)
            if t != "vsg_sim" and theirs != mine and theirs not in ALLOWED[mine]:
                bad.append(f"{module} ({mine}) imports {t} ({theirs})")
    assert not bad, "imports against the layers:\n  " + "\n  ".join(bad)


def test_rl_and_the_benchmark_never_import_each_other() -> None:
    assert "benchmark" not in ALLOWED["rl"] and "rl" not in ALLOWED["benchmark"]


def test_no_two_modules_import_each_other() -> None:
    """No cycle in the module graph (Tarjan's strongly connected components)."""
    graph = imports(modules())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in list(graph):
        if v not in index:
            visit(v)
    assert not cycles, f"modules that import each other: {cycles}"
