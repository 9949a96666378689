"""The import structure: the core is pure and light, and no two modules import each other.

The graph is read from the source with `ast`, every `import` statement counted wherever it
stands (module level, inside functions, under `if`/`try`): `import a.b` and `from a.b import c`
(c a module or a name), relative imports resolved against the importing module. Importing a
module runs the `__init__` of each package above it, so an import of `a.b.c` from outside the
package `a.b` is also an edge to `a.b` (and to `a` from outside `a`).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("sim_core", "server")
HEAVY = ("fastapi", "uvicorn", "viser", "matplotlib", "starlette")


def project_modules() -> dict[str, Path]:
    """Dotted module name → file, for every module of the project's packages."""
    mods: dict[str, Path] = {}
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(f.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            mods[".".join(parts)] = f
    return mods


def _is_package(name: str, mods: dict[str, Path]) -> bool:
    return mods[name].name == "__init__.py"


def imports_of(name: str, mods: dict[str, Path]) -> list[tuple[str, int, bool]]:
    """(imported project module, line, inside a function) for every import in module `name`."""
    tree = ast.parse(mods[name].read_text(), filename=str(mods[name]))
    package = name if _is_package(name, mods) else name.rpartition(".")[0]
    found: list[tuple[str, int, bool]] = []

    def add(target: str, node: ast.AST, in_fn: bool) -> None:
        if target.split(".")[0] in PACKAGES:
            found.append((target, node.lineno, in_fn))

    def visit(node: ast.AST, in_fn: bool) -> None:
        for child in ast.iter_child_nodes(node):
            fn = in_fn or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.Import):
                for alias in child.names:
                    add(alias.name, child, fn)
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package.split(".")
                    base = base[: len(base) - (child.level - 1)]
                    src = ".".join(base + ([child.module] if child.module else []))
                else:
                    src = child.module or ""
                for alias in child.names:
                    sub = f"{src}.{alias.name}"
                    add(sub if sub in mods else src, child, fn)
            visit(child, fn)

    visit(tree, False)
    return found


def _edges_for(importer: str, target: str, mods: dict[str, Path]) -> set[str]:
    """The modules an import of `target` from `importer` runs: the target and the packages above
    it that `importer` is not inside."""
    out = set()
    parts = target.split(".")
    for k in range(1, len(parts) + 1):
        mod = ".".join(parts[:k])
        inside = importer == mod or importer.startswith(mod + ".")
        if mod in mods and not inside:
            out.add(mod)
    return out - {importer}


def import_graph() -> dict[str, set[str]]:
    mods = project_modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m in mods:
        for target, _, _ in imports_of(m, mods):
            assert target in mods, f"{m} imports {target}, which is not a module of the project"
            graph[m] |= _edges_for(m, target, mods)
    return graph


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for v in sorted(graph):
        if v not in index:
            strong(v)
    return out


def test_the_graph_sees_the_imports_it_should():
    # the reader itself: a relative import, a function-level import, a parent-package edge
    mods = project_modules()
    assert "sim_core.twin" in mods and "server.cli" in mods and "sim_core.control" in mods
    cli = imports_of("server.cli", mods)
    assert ("sim_core.twin", True) in {(t, f) for t, _, f in cli}
    graph = import_graph()
    assert "sim_core.planning" in graph["sim_core.control.base"]  # runs planning/__init__
    assert "sim_core.planning.path" in graph["sim_core.control.base"]
    assert "sim_core.control" not in graph["sim_core.control.base"]  # its own package
    # a made-up cycle is found
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_cycle():
    cycles = find_cycles(import_graph())
    assert cycles == [], "import cycles: " + "; ".join(" ↔ ".join(c) for c in cycles)


def test_the_core_imports_nothing_from_the_edges():
    mods = project_modules()
    bad = [
        f"{m} line {line}: {t}"
        for m in mods
        if m.startswith("sim_core")
        for t, line, _ in imports_of(m, mods)
        if t.split(".")[0] == "server"
    ]
    assert bad == []


def test_the_core_has_no_function_level_import_of_its_own_modules():
    mods = project_modules()
    lazy = [
        f"{m} line {line}: {t}"
        for m in mods
        if m.startswith("sim_core")
        for t, line, in_fn in imports_of(m, mods)
        if in_fn
    ]
    assert lazy == []


def test_importing_the_twin_loads_no_web_stack_and_no_matplotlib():
    code = (
        "import sys\n"
        "import sim_core.twin\n"
        f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules) or 'none')\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
        cwd=ROOT,
    )
    assert out.stdout.strip() == "none"


def test_the_cli_help_loads_neither_the_core_nor_the_edges():
    code = (
        "import sys\n"
        "from server.cli import build_parser\n"
        "build_parser()\n"
        "heavy = ('sim_core.twin', 'casadi', 'scipy', 'numpy') + "
        f"{HEAVY!r}\n"
        "print(' '.join(m for m in heavy if m in sys.modules) or 'none')\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
        cwd=ROOT,
    )
    assert out.stdout.strip() == "none"
