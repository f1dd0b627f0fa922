"""The package's imports follow the data, one way, with no cycle.

Every ``import`` and ``from ... import`` of the package, at module level and inside
functions alike, is read with :mod:`ast` (nothing is imported). A module may import only
from its own layer or from the layers it is allowed to see:

    core (kernels, neighbours, grid, lattice, containers, scene, parallel, particles, params, startup) -> io (files, formats)
    core -> sph -> surface -> metrics -> render -> report -> pipeline (io too) -> cli

``io`` sees only ``core``: the library stages take and return arrays and dataclasses,
and only ``io`` and ``pipeline`` touch files. The Snakemake scripts sit on ``pipeline``.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "mpfluids"
SCRIPTS = ROOT / "workflow" / "scripts"

#: Layer of each top-level part of the package (a module or a sub-package).
LAYER_OF = {
    "__init__": "core", "kernels": "core", "neighbours": "core", "grid": "core", "lattice": "core",
    "containers": "core", "scene": "core", "parallel": "core", "particles": "core", "params": "core",
    "startup": "core",
    "io": "io", "sph": "sph", "surface": "surface", "metrics": "metrics", "render": "render",
    "report": "report", "pipeline": "pipeline", "cli": "cli", "__main__": "cli",
}
_CHAIN = ["core", "sph", "surface", "metrics", "render", "report", "pipeline", "cli"]
#: Which layers each layer may import from (itself included).
ALLOWED = {layer: set(_CHAIN[: i + 1]) for i, layer in enumerate(_CHAIN)}
ALLOWED["io"] = {"core", "io"}
ALLOWED["pipeline"] |= {"io"}
ALLOWED["cli"] |= {"io"}


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path, module: str) -> list[tuple[str, int]]:
    """Every package module that ``path`` imports, with the line: (dotted name, lineno)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_package = path.name == "__init__.py"
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(a.name, node.lineno) for a in node.names if a.name.split(".")[0] == "mpfluids"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base if is_package else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "mpfluids":
                continue
            # `from pkg import name` may name a sub-module: count it as pkg.name when that exists.
            for a in node.names:
                sub = f"{target}.{a.name}"
                found.append((sub if _exists(sub) else target, node.lineno))
    return found


def _exists(dotted: str) -> bool:
    p = PACKAGE.parent.joinpath(*dotted.split("."))
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def _layer(dotted: str) -> str:
    parts = dotted.split(".")
    return LAYER_OF.get(parts[1] if len(parts) > 1 else "__init__", "unknown")


def _graph():
    modules = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
    edges = defaultdict(set)
    lines = {}
    for name, path in modules.items():
        for target, lineno in _imports(path, name):
            # A module importing a name from its own package's __init__ is not an edge to itself.
            if target != name:
                edges[name].add(target)
                lines[(name, target)] = lineno
    return modules, edges, lines


def test_every_module_has_a_layer():
    modules, _, _ = _graph()
    unknown = sorted(m for m in modules if _layer(m) == "unknown")
    assert not unknown, f"modules outside every layer (add them to LAYER_OF): {unknown}"


def test_imports_follow_the_layers():
    modules, edges, lines = _graph()
    bad = []
    for src, targets in edges.items():
        for dst in targets:
            if _layer(dst) not in ALLOWED[_layer(src)]:
                bad.append(f"{src} ({_layer(src)}) imports {dst} ({_layer(dst)}) at line {lines[(src, dst)]}")
    counts = defaultdict(int)
    for m in modules:
        counts[_layer(m)] += 1
    print("layers and module counts:", {layer: counts[layer] for layer in ["core", "io"] + _CHAIN[1:]})
    assert not bad, "imports against the layering:\n" + "\n".join(sorted(bad))


def _cycles(edges):
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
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

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles():
    _, edges, _ = _graph()
    # A package's __init__ re-exporting its modules is not a cycle of the code's logic:
    # drop the edges from a module to its own parent package's __init__.
    pruned = {s: {t for t in ts if not s.startswith(t + ".")} for s, ts in edges.items()}
    cycles = _cycles(pruned)
    assert not cycles, f"import cycles: {cycles}"


def test_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


@pytest.mark.parametrize("script", sorted(SCRIPTS.glob("*.py")), ids=lambda p: p.name)
def test_workflow_scripts_sit_on_the_pipeline_layer(script):
    targets = {t for t, _ in _imports(script, "workflow_script")}
    off = sorted(t for t in targets if _layer(t) not in {"pipeline", "core"})
    assert not off, f"{script.name} imports {off}: workflow scripts call mpfluids.pipeline only"
