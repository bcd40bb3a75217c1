"""The package has no import cycle among its modules at module level.

Every module under ``uadlib/`` (whatever exists at test time) is parsed with :mod:`ast`; the graph
has an edge ``A -> B`` when ``A`` imports the ``uadlib`` module ``B`` at module level, through
``if`` / ``try`` / ``with`` blocks. Imports inside functions run later and are not edges; imports
under ``if TYPE_CHECKING:`` are (a module that needs another's types to be read depends on it,
and the two cannot be read or tested apart). A package is the node of its ``__init__.py``. The
parents that a submodule import initialises implicitly are not edges, so a package ``__init__``
that re-exports its submodules is no cycle by itself; ``from uadlib.pkg import name`` is an edge
to ``uadlib.pkg.name`` when that is a module and to the package ``uadlib.pkg`` otherwise (the name
then comes from its ``__init__``).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "uadlib"


def module_files(root: Path = ROOT) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` file under ``root`` (packages by ``__init__.py``)."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def module_level_imports(tree: ast.Module) -> list[ast.Import | ast.ImportFrom]:
    """Import statements that run when the module is imported: the body, through if / try / with blocks."""
    found: list[ast.Import | ast.ImportFrom] = []

    def visit(body: list[ast.stmt]) -> None:
        for node in body:
            if isinstance(node, ast.Import | ast.ImportFrom):
                found.append(node)
            elif isinstance(node, ast.If):
                visit(node.body)
                visit(node.orelse)
            elif isinstance(node, ast.Try):
                for block in (node.body, *(h.body for h in node.handlers), node.orelse, node.finalbody):
                    visit(block)
            elif isinstance(node, ast.With):
                visit(node.body)

    visit(tree.body)
    return found


def _base(module: str, is_package: bool, node: ast.ImportFrom) -> str | None:
    """The absolute module a ``from ... import`` reads from (relative levels resolved)."""
    if node.level == 0:
        return node.module
    package = module if is_package else module.rpartition(".")[0]
    for _ in range(node.level - 1):
        package = package.rpartition(".")[0]
    return f"{package}.{node.module}" if node.module else package


def imported_modules(module: str, is_package: bool, tree: ast.Module, known: set[str]) -> set[str]:
    """The ``uadlib`` modules that ``module`` imports at module level."""
    deps: set[str] = set()
    for node in module_level_imports(tree):
        if isinstance(node, ast.Import):
            deps.update(a.name for a in node.names if a.name in known)
            continue
        base = _base(module, is_package, node)
        if base is None or base not in known:
            continue
        for alias in node.names:
            sub = f"{base}.{alias.name}"
            deps.add(sub if sub in known else base)
    deps.discard(module)
    return deps


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    files = module_files(root)
    known = set(files)
    return {
        name: imported_modules(name, path.name == "__init__.py", ast.parse(path.read_text(encoding="utf-8")), known)
        for name, path in files.items()
    }


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle as a path ``[a, b, ..., a]``, or None (iterative depth-first search)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: finished
    for start in sorted(graph):
        if state.get(start):
            continue
        path, stack = [start], [iter(sorted(graph[start]))]
        state[start] = 1
        while stack:
            nxt = next(stack[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                stack.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            elif not state.get(nxt):
                state[nxt] = 1
                path.append(nxt)
                stack.append(iter(sorted(graph.get(nxt, ()))))
    return None


def _graph_of(tmp_path: Path, files: dict[str, str]) -> dict[str, set[str]]:
    for rel, text in files.items():
        p = tmp_path / "uadlib" / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return import_graph(tmp_path / "uadlib")


def test_the_package_has_no_module_level_import_cycle():
    graph = import_graph()
    assert len(graph) > 50 and "uadlib.engine.trainer" in graph  # the walk found the package
    assert "uadlib.engine.loop" in graph["uadlib.engine.trainer"]  # and its edges
    cycle = find_cycle(graph)
    assert cycle is None, "module-level import cycle: " + " -> ".join(cycle)


def test_the_checker_ignores_re_exports_and_lazy_imports(tmp_path):
    graph = _graph_of(
        tmp_path,
        {
            "__init__.py": "",
            "pkg/__init__.py": "from uadlib.pkg.a import f\nfrom .b import g\n",  # re-exports: no cycle
            "pkg/a.py": "import numpy\nfrom . import b\n\ndef f():\n    from uadlib.pkg import c\n",
            "pkg/b.py": "g = 1\n",
            "pkg/c.py": "from ..pkg import a\n",
        },
    )
    assert graph["uadlib.pkg"] == {"uadlib.pkg.a", "uadlib.pkg.b"}
    assert graph["uadlib.pkg.a"] == {"uadlib.pkg.b"}  # numpy is outside; the lazy import is no edge
    assert graph["uadlib.pkg.b"] == set() and graph["uadlib.pkg.c"] == {"uadlib.pkg.a"}
    assert find_cycle(graph) is None


@pytest.mark.parametrize(
    "b_text",
    [
        "from uadlib.pkg.a import f\n",  # direct
        "from . import a\n",  # relative
        "from uadlib.pkg import f\n",  # through the package __init__ that imports b
        "try:\n    from .c import h\nexcept ImportError:\n    h = None\n",  # transitive, inside try
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .a import f\n",  # for type hints only
    ],
)
def test_the_checker_reports_direct_transitive_and_package_cycles(tmp_path, b_text):
    graph = _graph_of(
        tmp_path,
        {
            "__init__.py": "",
            "pkg/__init__.py": "from .a import f\n",
            "pkg/a.py": "from uadlib.pkg.b import g\n\ndef f():\n    pass\n",
            "pkg/b.py": b_text + "g = 1\n",
            "pkg/c.py": "import uadlib.pkg.a\nh = 2\n",
        },
    )
    cycle = find_cycle(graph)
    assert cycle is not None and cycle[0] == cycle[-1] and "uadlib.pkg.b" in cycle
