"""Fuzz the prototype loader and `ancfgen generate` with malformed definition files.

Starting from a valid definition (the one test_custom_prototype.py's bad cases edit), random
mutations: lines deleted, duplicated or swapped, the file truncated, bytes flipped, numbers and
names replaced, hostile snippets inserted. The derivation itself is replaced by a recorder: this
boundary is the loader and the checks that run before any derivation (that is where malformed
files must fail, cheaply). Definition files are Python and executed as such: code that calls
os._exit or loops forever is outside what ancfgen can protect against (and not generated here)."""
from __future__ import annotations

import os
from pathlib import Path

from hypothesis import given, strategies as st

from ancfgen.generator import pipeline
from ancfgen.generator.cli import main
from fuzz_support import FUZZ, assert_clear_message
from test_custom_prototype import definition

BASE = definition()
LINES = BASE.splitlines()

SNIPPETS = [
    'NAME = "x" * 300', 'NAME = ""', 'NAME = "int"', 'NAME = 5', 'NAME = "a b"', "NAME = None",
    'QUAD = {"axial": -1}', 'QUAD = {"nope": 3}', "QUAD = []", 'QUAD = {"axial": 2.5}', 'QUAD = {"axial": 10**9}',
    "SHAPES = []", "SHAPES = SHAPES[:2]", "SHAPES[0] = sp.nan", "SHAPES[0] = sp.zoo", "SHAPES[1] = 1 / x",
    "NODES = []", "NODES = [{x: 0}]", "DOFS = DOFS[:3]", "DOFS = DOFS + DOFS", "ELEMENTS = None", "ELEMENTS = [1]",
    "ELEMENTS = ELEMENTS * 2", "del ELEMENTS", "raise SystemExit(3)", "raise KeyboardInterrupt", "raise MemoryError",
    "raise RecursionError('deep')", "1 / 0", "import no_such_module", 'DESC = "*/ evil"', 'DESC = "\\x00"',
    "PARAMS = {'L': -1}", "PARAMS = None", "ENERGY = None", "x = 3", "sp = None",
]

mutation = st.one_of(
    st.tuples(st.just("delete"), st.integers(0, len(LINES) - 1)),
    st.tuples(st.just("duplicate"), st.integers(0, len(LINES) - 1)),
    st.tuples(st.just("swap"), st.integers(0, len(LINES) - 1), st.integers(0, len(LINES) - 1)),
    st.tuples(st.just("truncate"), st.integers(0, len(BASE))),
    st.tuples(st.just("flip"), st.integers(0, len(BASE.encode()) - 1), st.integers(1, 255)),
    st.tuples(st.just("snippet"), st.sampled_from(SNIPPETS), st.integers(0, len(LINES))),
    st.tuples(st.just("number"), st.sampled_from(["0", "1", "2", "3", "4", "6", "12"]),
              st.sampled_from(["-1", "0", "1e308", "nan", "True", "None", "'3'", "10**6", "0.5"])),
)


def mutate(muts) -> bytes:
    lines = list(LINES)
    data = None
    for m in muts:
        kind = m[0]
        if kind == "delete" and lines:
            del lines[m[1] % len(lines)]
        elif kind == "duplicate" and lines:
            i = m[1] % len(lines)
            lines.insert(i, lines[i])
        elif kind == "swap" and lines:
            i, j = m[1] % len(lines), m[2] % len(lines)
            lines[i], lines[j] = lines[j], lines[i]
        elif kind == "snippet":
            lines.insert(min(m[2], len(lines)), m[1])
        elif kind == "number" and lines:
            lines = [ln.replace(f"({m[1]},", f"({m[2]},").replace(f"= {m[1]}", f"= {m[2]}") for ln in lines]
        elif kind in ("truncate", "flip"):
            data = bytearray(("\n".join(lines) + "\n").encode("utf-8", errors="surrogateescape"))
            if kind == "truncate":
                del data[min(m[1], len(data)):]
            elif data:
                data[m[1] % len(data)] ^= m[2]
            lines = bytes(data).decode("utf-8", errors="surrogateescape").split("\n")
    return "\n".join(lines).encode("utf-8", errors="surrogateescape")


def snapshot(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


@FUZZ
@given(muts=st.lists(mutation, min_size=1, max_size=4), name=st.sampled_from(["beam.py", "b\udcffam.py", "my beam.py"]))
def test_malformed_definition_files(tmp_path_factory, monkeypatch, capsys, muts, name):
    work = tmp_path_factory.mktemp("fuzzdef")
    f = work / name
    f.write_bytes(mutate(muts))
    jobs = []
    monkeypatch.setattr(pipeline, "generate_many", lambda j, *a, **k: jobs.extend(j) or [])
    before = snapshot(work)
    cwd = os.getcwd()
    try:
        rc = main(["generate", str(f), "--out", str(work / "out"), "--quiet"])
    except SystemExit as exc:  # only the CLI's own usage errors may exit
        raise AssertionError(f"SystemExit({exc.code}) escaped for a definition file") from exc
    finally:
        assert os.getcwd() == cwd
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    if rc == 0:
        assert jobs, "rc 0 without an element"
    elif rc == 130:  # the file raised KeyboardInterrupt: indistinguishable from Ctrl-C, reported as such
        assert err.strip() == "ancfgen: interrupted", err
    else:
        assert rc == 2, (rc, err)
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("ancfgen: error: "), err
        assert "beam.py" in lines[0] or "b\\xffam.py" in lines[0] or "my beam.py" in lines[0], lines[0]
        assert_clear_message(Exception(lines[0]))
    assert snapshot(work) == before  # nothing written (the derivation is recorded, not run)
