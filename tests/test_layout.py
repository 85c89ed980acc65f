"""The package's architecture, checked: layers import only downward, no import cycles, the
planners see only the paper's model, and functions stay short.

The import graph is read from the source (every ``import`` statement, including those inside
functions, except under ``if TYPE_CHECKING:``), so a cycle hidden by a local import counts.
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("aavsim", "planners")
MAX_FUNCTION_LINES = 60
STDLIB = set(sys.stdlib_module_names)


def _modules() -> dict[str, Path]:
    out: dict[str, Path] = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(path: Path, module: str) -> set[str]:
    """Every module named by an import in ``path`` (resolved to the longest known module)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = module.split(".")
                if path.name != "__init__.py":
                    pkg = pkg[:-1]
                pkg = pkg[: len(pkg) - (node.level - 1)]
                base = ".".join([*pkg, base] if base else pkg)
            names.add(base)
            names.update(f"{base}.{a.name}" for a in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return names


def _internal_graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for mod, path in MODULES.items():
        deps = {n for n in _imports(path, mod) if n in MODULES and n != mod}
        # ``import a.b.c`` also imports the packages a and a.b: those are not dependencies of
        # interest (a package's __init__ is curated), so keep the named modules only.
        graph[mod] = deps
    return graph


def _find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 1:
                return [*stack[stack.index(dep):], dep]
            if dep not in state:
                found = dfs(dep)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = dfs(node)
            if found:
                return found
    return None


def _is_package_init(mod: str) -> bool:
    return MODULES[mod].name == "__init__.py"


def test_no_import_cycle_between_modules() -> None:
    graph = {m: {d for d in deps if not _is_package_init(d)} for m, deps in _internal_graph().items()}
    assert _find_cycle(graph) is None, " -> ".join(_find_cycle(graph) or [])


# What each layer may import of this project (prefixes); anything not listed is refused.
ALLOWED = {
    "aavsim.errors": (),
    # The C library's log, exp and atan2 as numpy ufuncs (the same bits on every CPU).
    "aavsim.fmath": (),
    # The terrain and river model on a grid (numpy, its compiled lookups), under the config.
    "aavsim.terrain": ("aavsim._terrain_kernels",),
    "aavsim._terrain_kernels": (),
    "aavsim.procedural": ("aavsim.fmath",),
    "aavsim.terrain_io": ("aavsim.errors",),
    # A scenario's terrain resolved into its grid (raster, generator, flow routing), for the config.
    "aavsim.worldgrid": ("aavsim.errors", "aavsim.terrain", "aavsim.procedural", "aavsim.terrain_io"),
    # The config validates a scenario's terrain through the grid; it no longer imports the world model.
    "aavsim.config": ("aavsim.errors", "aavsim.terrain", "aavsim.worldgrid"),
    "aavsim.world": ("aavsim.config", "aavsim.errors", "aavsim.fmath", "aavsim.terrain"),
    "aavsim.drift": ("aavsim.config", "aavsim.errors"),
    # The trackers' compiled Kalman steps (numba): a leaf, as the other kernels.
    "aavsim.sim._track_kernels": (),
    # The planners' known map: the world model and, on a grid terrain, its compiled lookups.
    "planners": ("planners", "aavsim.config", "aavsim.world", "aavsim.errors", "aavsim.fmath",
                 "aavsim._terrain_kernels"),
    # System identification of the planner's vehicle model: drives the MuJoCo world, fits the world model.
    "aavsim.calibrate": ("aavsim.config", "aavsim.world", "aavsim.errors", "aavsim.physics", "aavsim.sim"),
    "aavsim.physics": ("aavsim.physics", "aavsim.config", "aavsim.world", "aavsim.errors", "aavsim.drift",
                       "aavsim.models", "aavsim.fmath", "aavsim.terrain", "aavsim._terrain_kernels"),
}


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_layer_imports_only_what_is_below_it(layer: str) -> None:
    allowed = ALLOWED[layer]
    bad = []
    for mod, path in MODULES.items():
        if not (mod == layer or mod.startswith(layer + ".")):
            continue
        for name in _imports(path, mod):
            top = name.split(".")[0]
            if top in PACKAGES and not any(name == a or name.startswith(a + ".") for a in allowed):
                if name != "aavsim" and not name.startswith(layer):
                    bad.append(f"{mod} imports {name}")
    assert not bad, bad


def test_planners_use_no_simulator_library() -> None:
    forbidden = ("mujoco", "dm_control", "rerun", "imageio", "matplotlib", "ray")
    bad = [f"{mod} imports {name}" for mod, path in MODULES.items() if mod.startswith("planners")
           for name in _imports(path, mod) if name.split(".")[0] in forbidden]
    assert not bad, bad


def _functions(tree: ast.AST) -> list[ast.FunctionDef | ast.AsyncFunctionDef]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)]


def test_no_function_longer_than_the_limit() -> None:
    long = []
    for mod, path in MODULES.items():
        for fn in _functions(ast.parse(path.read_text(encoding="utf-8"))):
            n = (fn.end_lineno or fn.lineno) - fn.lineno + 1
            if n > MAX_FUNCTION_LINES:
                long.append(f"{mod}.{fn.name}: {n} lines")
    assert not long, long


def test_no_reference_to_documents_outside_the_repository() -> None:
    """Comments and docstrings name documents that a reader of the repository can open."""
    bad = []
    for path in [*MODULES.values(), *sorted((ROOT / "tests").glob("*.py")), *sorted((ROOT / "models").rglob("*.md"))]:
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if re.search(r"\b(issue|ticket)\s+#?\d+", line, re.IGNORECASE) and path.name != "test_layout.py":
                bad.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()}")
    assert (ROOT / "docs" / "DESIGN.md").is_file()
    assert not bad, bad
