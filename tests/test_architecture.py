"""The package's layers, read from the source with ``ast`` (every import, also the ones inside functions).

core (``motion/``, ``social/``, ``data/``, ``config.py``) <- ``adapters/`` <- ``evaluation/``, ``cli.py``; no import
cycle between the package's modules; ``evaluation/`` assigns no attribute of a host tracker.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PKG = "socialtrack_plugins"
CORE = (f"{PKG}.motion", f"{PKG}.social", f"{PKG}.data", f"{PKG}.config")


def _modules() -> dict[str, Path]:
    """Module name -> file, with ``adapters/`` mapped to ``socialtrack_plugins.adapters`` (as pyproject does)."""
    out = {}
    for root, prefix in ((REPO / PKG, PKG), (REPO / "adapters", f"{PKG}.adapters")):
        for path in root.rglob("*.py"):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([prefix, *parts])] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Package modules that ``name`` imports (absolute and relative, at any depth of the file)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = base[: len(base) - node.level + 1]
                mod = ".".join(anchor + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
        else:
            continue
        for t in targets:
            # the deepest package module the import names (``from pkg import mod`` names ``pkg.mod``)
            while t and t not in MODULES:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _in(name: str, layer: tuple[str, ...] | str) -> bool:
    layer = (layer,) if isinstance(layer, str) else layer
    return any(name == p or name.startswith(p + ".") for p in layer)


def test_the_graph_sees_known_imports():
    # guards the parser itself: edges that exist in the code must be found
    assert f"{PKG}.config" in GRAPH[f"{PKG}.motion.vackf"]
    assert f"{PKG}.adapters._common" in GRAPH[f"{PKG}.adapters.boxmot"]
    assert f"{PKG}.evaluation.datasets" in GRAPH[f"{PKG}.evaluation.hosts"]  # a relative import
    assert f"{PKG}.motion.cmc" in GRAPH[f"{PKG}.motion"]


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_cycle():
    # the package __init__ files re-export their modules lazily or eagerly; an edge child -> parent package is an
    # import of the package's public face, so it counts too
    assert _cycles(GRAPH) == []


@pytest.mark.parametrize("name", sorted(n for n in MODULES if _in(n, CORE)))
def test_core_imports_no_adapter_no_evaluation_no_host(name):
    bad = {m for m in GRAPH[name] if _in(m, (f"{PKG}.adapters", f"{PKG}.evaluation", f"{PKG}.cli"))}
    assert not bad, f"core module {name} imports {sorted(bad)}"
    tree = ast.parse(MODULES[name].read_text())
    hosts = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    hosts |= {(n.module or "").split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and not n.level}
    assert not hosts & {"boxmot", "ultralytics", "yolox", "trackers"}, f"core module {name} imports a host"


@pytest.mark.parametrize("name", sorted(n for n in MODULES if _in(n, f"{PKG}.adapters")))
def test_adapters_import_no_evaluation(name):
    bad = {m for m in GRAPH[name] if _in(m, (f"{PKG}.evaluation", f"{PKG}.cli"))}
    assert not bad, f"adapter module {name} imports {sorted(bad)}"


def test_evaluation_sets_no_host_attribute():
    """No ``<tracker>.<attr> = ...`` in evaluation/: host settings go through the adapters' public functions."""
    offenders = []
    for name, path in MODULES.items():
        if not _in(name, f"{PKG}.evaluation"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            targets = node.targets if isinstance(node, ast.Assign) else (
                [node.target] if isinstance(node, (ast.AugAssign, ast.AnnAssign)) else [])
            flat = [e for t in targets for e in (t.elts if isinstance(t, ast.Tuple) else [t])]
            for t in flat:
                if isinstance(t, ast.Attribute):
                    owner = ast.unparse(t.value)
                    if "tracker" in owner or owner in ("tr", "t", "self.tracker"):
                        offenders.append(f"{path.name}:{node.lineno} {ast.unparse(t)}")
    assert offenders == []
