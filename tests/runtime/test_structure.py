"""The runtime's structure: data flows one way (no import cycle between its modules, function-level
imports included), the sub-packages are layered as docs/architecture.md draws them, and the runtime
never imports sympy (it must run where only the generated kernels are)."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

RUNTIME = Path(__file__).resolve().parents[2] / "runtime"
PKG = "ancfgen.runtime"


def _graph() -> dict[str, set[str]]:
    """module → the runtime modules it imports anywhere in its body (TYPE_CHECKING blocks excluded)."""
    mods = {}
    for p in RUNTIME.rglob("*.py"):
        if "_namespace" in p.parts:
            continue
        parts = list(p.relative_to(RUNTIME).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join([PKG, *parts])] = p
    graph = {}
    for name, p in mods.items():
        tree = ast.parse(p.read_text(encoding="utf-8"))
        skip = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
                skip |= {id(n) for n in ast.walk(node)}
        base = name.split(".") if p.name == "__init__.py" else name.split(".")[:-1]
        out = set()
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            if isinstance(node, ast.ImportFrom):
                mod = ".".join(base[:len(base) - node.level + 1] + ([node.module] if node.module else [])) \
                    if node.level else (node.module or "")
                subs = [f"{mod}.{a.name}" for a in node.names]
                cands = subs if any(c in mods for c in subs) else [mod]  # `from pkg import module`
            elif isinstance(node, ast.Import):
                cands = [a.name for a in node.names]
            else:
                continue
            out |= {c for c in cands if c in mods and c != name}
        graph[name] = out
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    state: dict[str, int] = {}
    cycles = []

    def visit(u, stack):
        state[u] = 1
        stack.append(u)
        for v in sorted(graph[u]):
            if state.get(v) == 1:
                cycles.append(stack[stack.index(v):] + [v])
            elif v not in state:
                visit(v, stack)
        stack.pop()
        state[u] = 2

    for u in sorted(graph):
        if u not in state:
            visit(u, [])
    return cycles


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[2] if len(parts) > 2 else ""


def test_no_import_cycles_in_the_runtime():
    assert not _cycles(_graph())


def test_the_finder_sees_a_cycle():  # the test above can fail: a made-up graph with one
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c", "a"]]


def test_sub_packages_are_layered():
    """Bottom to top: errors, kernels, linalg, system, model, meshes, engines, solvers, output;
    a sub-package imports only from those below it (the solvers' result types excepted, below)."""
    order = ["errors", "kernels", "linalg", "system", "model", "meshes", "engines", "solvers", "output"]
    rank = {k: i for i, k in enumerate(order)}
    bad = []
    for u, vs in _graph().items():
        lu = _layer(u)
        if lu not in rank:
            continue
        for v in vs:
            lv = _layer(v)
            if lv in rank and rank[lv] > rank[lu] and not _allowed(u, v):
                bad.append(f"{u} → {v}")
    assert not bad, bad


def _allowed(u: str, v: str) -> bool:
    # known upward edges, each to be removed by the layering work (docs/architecture.md says why)
    return (v.endswith(("solvers.results", "solvers.schemes")) and _layer(u) == "engines") \
        or (v.endswith("system.diagnose") and _layer(u) == "linalg") \
        or (_layer(u) == "solvers" and _layer(v) == "output")


def test_runtime_never_imports_sympy():
    code = ("import sys, ancfgen.runtime.model, ancfgen.runtime.solvers.static, ancfgen.runtime.solvers.dynamic, "
            "ancfgen.runtime.solvers.eigen, ancfgen.runtime.meshes.plates, ancfgen.runtime.meshes.triangles, "
            "ancfgen.runtime.engines.native.engine; print('sympy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_old_module_paths_are_the_moved_modules():
    code = ("import ancfgen.runtime.static as a, ancfgen.runtime.solvers.static as b; "
            "from ancfgen.runtime import native, plot; import ancfgen.runtime.engines.native.engine as n; "
            "print(a is b, native is n, plot.__name__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["True", "True", "ancfgen.runtime.output.plot"]
