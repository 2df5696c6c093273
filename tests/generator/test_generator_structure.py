"""The generator's structure: no import cycle between its modules, function-level imports included
(a deferred import only hides a cycle until the function runs), and the check command's layers
pointing one way."""
from __future__ import annotations

from pathlib import Path

from _structure import find_cycles, import_graph

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = "ancfgen.generator"


def _graph() -> dict[str, set[str]]:
    return import_graph(ROOT / "generator", PACKAGE)


def test_no_import_cycles_in_the_generator():
    cycles = find_cycles(_graph())
    assert not cycles, "import cycles:\n" + "\n".join(" → ".join(m.rsplit(".", 1)[-1] for m in c) for c in cycles)


def test_the_checks_sit_below_the_command_line():
    """The framework knows no check, the checks know neither the discovery, the report nor the
    command line, and what generate --check (sync) uses of the checks needs none of those either."""
    g = {m.removeprefix(PACKAGE + "."): {d.removeprefix(PACKAGE + ".") for d in ds} for m, ds in _graph().items()}

    def reach(m: str) -> set[str]:
        seen, todo = set(), [m]
        while todo:
            for d in g[todo.pop()] - seen:
                seen.add(d)
                todo.append(d)
        return seen

    upper = {"check", "check_cli", "check_report", "check_subjects", "check_suite", "cli", "sync"}
    assert not reach("check_framework") & ({m for m in g if m.startswith("checks_")} | upper)
    for m in (m for m in g if m.startswith("checks_")):
        assert not reach(m) & upper, (m, reach(m) & upper)
    assert not reach("sync") & {"check", "check_cli", "check_report", "check_subjects", "cli"}
    assert not reach("continuum") & ({m for m in g if m.startswith("check")} | upper)
    assert g["polynomials"] == set()  # plain arithmetic: the domains build on it, not the other way


def test_the_cycle_finder_sees_function_level_and_relative_imports(tmp_path):
    """The helper itself: a cycle closed only inside a function body, through a relative import of
    a sibling and an absolute import from a sub-package, is found; TYPE_CHECKING imports are not."""
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from .sub import b\n")
    (pkg / "sub" / "b.py").write_text("def f():\n    if True:\n        from top.pkg import c\n")
    (pkg / "c.py").write_text("import top.pkg.d\ndef g():\n    from . import a\n")
    (pkg / "d.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .a import x\n")
    g = import_graph(pkg, "top.pkg")
    assert g["top.pkg.a"] == {"top.pkg.sub", "top.pkg.sub.b"}
    assert g["top.pkg.d"] == set()
    assert find_cycles(g) == [["top.pkg.a", "top.pkg.sub.b", "top.pkg.c", "top.pkg.a"]]
    (pkg / "c.py").write_text("import top.pkg.d\n")
    assert find_cycles(import_graph(pkg, "top.pkg")) == []
