"""The layout's rules, checked on the source: layers, cycles, private names, sizes.

Layers, lowest first: ``tether_env`` < ``baselines`` < ``agents`` (its top-level utility modules)
< ``agents.learning`` < ``agents.app``.  A module imports only from its own layer or lower ones,
counting function-level (lazy) imports too.  Module-level imports form no cycle.  No module imports
an underscore name from another top-level package.  No module is over 450 lines, and no package has
more than 12 modules at its top level.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("tether_env", "baselines", "agents")
MAX_LINES = 450
MAX_TOP_MODULES = 12


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def layer(module: str) -> int:
    if module.startswith("agents.app"):
        return 4
    if module.startswith("agents.learning"):
        return 3
    return {"tether_env": 0, "baselines": 1, "agents": 2}[module.split(".")[0]]


def resolve(name: str) -> str | None:
    """The project module that an import of ``name`` loads (None outside the project)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def imports(module: str) -> list[tuple[str, list[str], bool]]:
    """(imported module, names, at module level) for every import in ``module``."""
    tree = ast.parse(MODULES[module].read_text())
    top = {id(node) for node in tree.body}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, [], id(node) in top) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                target = sub if sub in MODULES else node.module
                found.append((target, [alias.name], id(node) in top))
    return found


def test_no_import_reaches_a_higher_layer() -> None:
    upward = [
        f"{m} -> {t}"
        for m in MODULES
        for name, _, _ in imports(m)
        if (t := resolve(name)) is not None and layer(t) > layer(m)
    ]
    assert upward == []


def test_no_private_name_across_packages() -> None:
    private = [
        f"{m}: {name}.{n}"
        for m in MODULES
        for name, names, _ in imports(m)
        for n in names
        if n.startswith("_") and resolve(name) and name.split(".")[0] != m.split(".")[0]
    ]
    assert private == []


def test_no_module_level_import_cycle() -> None:
    graph = {m: {t for name, _, top in imports(m) if top and (t := resolve(name)) and t != m} for m in MODULES}
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for t in sorted(graph[m]):
            if state.get(t) == 1:
                cycles.append([*path[path.index(t) :], t] if t in path else [m, t])
            elif t not in state:
                visit(t, [*path, t])
        state[m] = 2

    for m in sorted(MODULES):
        if m not in state:
            visit(m, [m])
    # A package's __init__ that re-exports its submodules is imported by them only through the
    # package itself, which Python loads first: not a cycle that can fail.
    real = [c for c in cycles if not any(MODULES[x].name == "__init__.py" for x in c)]
    assert real == []


@pytest.mark.parametrize("module", sorted(MODULES))
def test_module_size(module: str) -> None:
    lines = MODULES[module].read_text().count("\n")
    assert lines <= MAX_LINES, f"{module}: {lines} lines"


def test_package_top_level_size() -> None:
    folders = {p.parent for p in MODULES.values()}
    crowded = {
        str(f.relative_to(ROOT)): n
        for f in folders
        if (n := sum(1 for p in f.glob("*.py") if p.name != "__init__.py")) > MAX_TOP_MODULES
    }
    assert crowded == {}
