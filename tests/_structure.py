"""Import graphs of a package's own modules, read from the source, and the cycles in them.

Shared by the structure tests (tests/generator/test_generator_structure.py; the runtime can use the same
functions). Every ``import`` and ``from … import`` counts, at any depth: a function-level import is
still a dependency, it only hides a cycle until the function runs. ``if TYPE_CHECKING:`` blocks are
left out: they never run.
"""
from __future__ import annotations

import ast
from pathlib import Path


def _module_names(package_dir: Path, package_name: str) -> dict[str, Path]:
    """Dotted name → file of every module under ``package_dir`` (a package's ``__init__.py`` is the
    package itself)."""
    out = {}
    for path in sorted(package_dir.rglob("*.py")):
        parts = list(path.relative_to(package_dir).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join([package_name, *parts])] = path
    return out


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            test = node.test
            name = test.id if isinstance(test, ast.Name) else test.attr if isinstance(test, ast.Attribute) else None
            if name == "TYPE_CHECKING":
                skip |= {id(n) for n in ast.walk(node)}
    return skip


def _imported(node: ast.Import | ast.ImportFrom, module: str, is_package: bool) -> list[str]:
    """The dotted names ``node`` imports, relative imports resolved against ``module``; for
    ``from A import n`` both A and A.n (A.n counts only if it is a module)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if node.level:
        base = module.split(".")
        if not is_package:
            base = base[:-1]
        base = base[:len(base) - (node.level - 1)]
        target = ".".join(base + ([node.module] if node.module else []))
    else:
        target = node.module or ""
    return [target] + [f"{target}.{a.name}" for a in node.names if a.name != "*"]


def import_graph(package_dir: Path, package_name: str) -> dict[str, set[str]]:
    """Module → the package's modules it imports, for every module under ``package_dir`` (which is
    imported as ``package_name``). Names are dotted and full (``ancfgen.generator.check``). An import
    of ``P.a.b`` also depends on the sub-package ``P.a`` (its ``__init__`` runs first); the package
    ``P`` itself is left out as a target (every module is inside it), and so are self-imports."""
    modules = _module_names(Path(package_dir), package_name)
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        skip = _type_checking_nodes(tree)
        deps: set[str] = set()
        for node in ast.walk(tree):
            if id(node) in skip or not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            for target in _imported(node, name, path.name == "__init__.py"):
                parts = target.split(".")
                for k in range(len(parts), 0, -1):
                    prefix = ".".join(parts[:k])
                    if prefix in modules and prefix != package_name:
                        deps.add(prefix)
        deps.discard(name)
        graph[name] = deps
    return graph


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Import cycles, closed (``[a, b, a]``); [] when the graph is acyclic. For every strongly connected
    component of more than one module (Tarjan), the shortest cycle through each of its members, each
    cycle once: a component check ↔ continuum, check → cli → sync → check shows both loops."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[set[str]] = []

    def strongconnect(v: str) -> None:  # recursive: module graphs are shallow
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                components.append(comp)

    for v in sorted(graph):
        if v not in index:
            strongconnect(v)
    cycles: list[list[str]] = []
    seen: set[tuple[str, ...]] = set()
    for comp in sorted(components, key=min):
        for start in sorted(comp):
            cycle = _shortest_cycle(graph, comp, start)
            k = cycle.index(min(cycle[:-1]))
            key = tuple(cycle[k:-1] + cycle[:k])  # the same loop entered elsewhere
            if key not in seen:
                seen.add(key)
                cycles.append(cycle)
    return cycles


def _shortest_cycle(graph: dict[str, set[str]], comp: set[str], start: str) -> list[str]:
    """The shortest closed path start → … → start inside one strongly connected component."""
    prev: dict[str, str | None] = {start: None}
    queue = [start]
    while queue:
        v = queue.pop(0)
        for w in sorted(graph.get(v, ())):
            if w == start:
                path = [v]
                while prev[path[-1]] is not None:
                    path.append(prev[path[-1]])
                return list(reversed(path)) + [start]
            if w in comp and w not in prev:
                prev[w] = v
                queue.append(w)
    raise AssertionError(f"{start} is on no cycle of its component")  # not reached: comp is strongly connected
