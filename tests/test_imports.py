"""The library's import graph: what each module imports when it is loaded (its top-level
imports, not those inside functions or under ``TYPE_CHECKING``) makes no circle, so any
module can be imported first, whatever the order the package's own imports run in."""

from __future__ import annotations

import ast
import importlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"


def _name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _loaded(tree: ast.Module) -> list[str]:
    """The modules a module's top level names (``from a import b``: ``a`` and ``a.b``)."""
    out: list[str] = []
    for node in tree.body:
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            continue
        for sub in ast.walk(node) if isinstance(node, ast.If | ast.Try) else [node]:
            if isinstance(sub, ast.Import):
                out += [a.name for a in sub.names]
            elif isinstance(sub, ast.ImportFrom) and sub.module and sub.level == 0:
                out += [sub.module, *(f"{sub.module}.{a.name}" for a in sub.names)]
    return out


def _parsed(paths: list[Path]) -> dict[str, list[str]]:
    """Each file's :func:`_loaded` modules, parsed in a fresh interpreter.

    CPython 3.11 keeps the AST constructor's recursion depth in one per-interpreter
    counter (python/cpython#106905): an ``ast.parse`` that runs while another parse is
    under way, in a thread or in a finalizer that formats a traceback (3.11's carets parse
    the line), fails with ``SystemError: AST constructor recursion depth mismatch``. The
    suite's worker holds what earlier tests left behind; a fresh process holds nothing.
    """
    script = (
        "import json, sys, ast\n"
        "from tests.test_imports import _loaded\n"
        "paths = json.load(sys.stdin)\n"
        "json.dump({p: _loaded(ast.parse(open(p, encoding='utf-8').read())) "
        "for p in paths}, sys.stdout)\n"
    )
    out = subprocess.run([sys.executable, "-c", script], input=json.dumps(list(map(str, paths))),
                         capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parents[1])
    parsed: dict[str, list[str]] = json.loads(out.stdout)
    return parsed


def import_graph(root: Path) -> dict[str, set[str]]:
    """Each module of ``root``'s packages and the modules loading it loads, among them:
    the module named and the packages above it (their ``__init__`` runs first), but not
    the packages the importer is itself inside (those are already being loaded)."""
    modules = {_name(p, root): p for p in root.rglob("*.py")}
    loaded = _parsed(sorted(modules.values()))
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        edges: set[str] = set()
        for target in loaded[str(path)]:
            parts = target.split(".")
            for k in range(1, len(parts) + 1):
                above = ".".join(parts[:k])
                inside = name == above or name.startswith(above + ".")
                if above in modules and not inside:
                    edges.add(above)
        graph[name] = edges
    return graph


def circles(graph: dict[str, set[str]]) -> set[tuple[str, ...]]:
    """The circles depth-first search meets, each from its least module."""
    found: set[tuple[str, ...]] = set()
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(u: str) -> None:
        state[u] = 1
        path.append(u)
        for v in sorted(graph[u]):
            if state.get(v) == 1:
                loop = path[path.index(v):]
                k = loop.index(min(loop))
                found.add(tuple(loop[k:] + loop[:k]))
            elif v not in state:
                visit(v)
        path.pop()
        state[u] = 2

    for u in sorted(graph):
        if u not in state:
            visit(u)
    return found


def test_circles_are_found(tmp_path: Path) -> None:
    pkg = tmp_path / "p"
    (pkg / "q").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from p.a import x\n")
    (pkg / "a.py").write_text("import p.b\nx = 1\n")
    (pkg / "b.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                              "    import p.a\ndef f():\n    import p.a\n")
    (pkg / "q" / "__init__.py").write_text("from p.q.c import y\n")
    (pkg / "q" / "c.py").write_text("from p.q import d\ny = 1\n")  # inside q: no edge to it
    (pkg / "q" / "d.py").write_text("from p.a import x\n")
    graph = import_graph(tmp_path)
    assert graph["p.q.c"] == {"p.q.d"} and graph["p.b"] == set()
    assert graph["p.q.d"] == {"p.a"}  # p is an ancestor of p.q.d: already loading
    assert circles(graph) == set()
    (pkg / "b.py").write_text("from p.q.d import z\n")  # b -> q/__init__ -> c -> d -> a -> b
    assert circles(import_graph(tmp_path)) == {("p.a", "p.b", "p.q", "p.q.c", "p.q.d")}


def test_the_library_imports_without_a_circle() -> None:
    graph = import_graph(SRC)
    assert {"pkmcheck.curves.ranges", "pkmcheck.validate.generic_pave"} <= set(graph)
    assert circles(graph) == set()


@pytest.mark.parametrize("name", ["pkmcheck.curves", "pkmcheck.validate.generic",
                                  "pkmcheck.zone.spatial"])
def test_a_split_module_s_names_are_its_parts_objects(name: str) -> None:
    # what other code imports from the module it was written in is still there: the
    # objects of the parts, not copies
    module = importlib.import_module(name)
    parts = 0
    for attr in module.__all__:
        value = getattr(module, attr)
        home = getattr(value, "__module__", "")
        if home.startswith("pkmcheck.") and home != name:
            assert getattr(importlib.import_module(home), attr) is value, attr
            parts += 1
    assert parts >= 4
