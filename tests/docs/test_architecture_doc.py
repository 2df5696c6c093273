"""docs/architecture.md names only files that exist: every module and C source it mentions, and
every file of its runtime diagram in the sub-package of that row."""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "architecture.md"
PATH = re.compile(r"(?<![\w.*/])([\w]+(?:/[\w]+)*/?[\w]*\.(?:py|c|h|j2))\b")
ROW = re.compile(r"^ (\w+)/ {2,}(.*)$")  # a diagram row: ' solvers/   static.py  dynamic.py …'


def _exists(name: str) -> bool:
    if "/" in name:
        return any((base / name).is_file() for base in (ROOT, ROOT / "runtime", ROOT / "generator",
                                                         ROOT / "runtime" / "engines", ROOT / "runtime" / "engines" / "native"))
    return any(p for p in ROOT.rglob(name) if "generated" not in p.parts and ".git" not in p.parts)


def test_every_named_file_exists():
    text = DOC.read_text(encoding="utf-8")
    names = set(PATH.findall(text))
    assert len(names) > 40  # the pattern reads the doc (a broken pattern would find nothing)
    missing = sorted(n for n in names if not _exists(n))
    assert not missing, missing


def test_the_diagram_rows_name_files_of_their_package():
    rows = [m for m in map(ROW.match, DOC.read_text(encoding="utf-8").splitlines()) if m]
    assert {m.group(1) for m in rows} >= {"solvers", "output", "engines", "meshes", "model", "system", "linalg",
                                           "kernels"}
    missing = []
    for m in rows:
        for name in re.findall(r"\b(\w+\.(?:py|c))\b", m.group(2).split("(")[0]):
            if not (ROOT / "runtime" / m.group(1) / name).is_file():
                missing.append(f"runtime/{m.group(1)}/{name}")
    assert not missing, missing


def test_the_pattern_sees_a_missing_file(tmp_path):  # the tests above can fail
    assert not _exists("runtime/solvers/no_such_module.py")
    assert PATH.findall("see `runtime/solvers/newton.py` and c/loops.c") == ["runtime/solvers/newton.py", "c/loops.c"]
