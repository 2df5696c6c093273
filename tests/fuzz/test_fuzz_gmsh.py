"""Fuzz the Gmsh reader (runtime/meshes/gmsh.py): the shipped .msh files with byte flips, truncations and
edited numbers, built as shells, plates and beams. Invariant: a mesh, or an AncfgenError with a clear message;
never an IndexError, a KeyError, a numpy error or an exit from meshio."""
from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, strategies as st

from ancfgen.runtime.errors import AncfgenError
from ancfgen.runtime.meshes.gmsh import add_mesh
from ancfgen.runtime.model import Model
from fuzz_support import FUZZ, assert_clear_message

pytest.importorskip("meshio")
DATA = Path(__file__).resolve().parents[1] / "runtime" / "meshes" / "data"
CASES = {"square_plate_4x4.msh": ("acm_plate", 3, dict(E=1.0, nu=0.3, h=0.1, rhoh=1.0)),
         "beam_line_8.msh": ("fp_beam3d_24", 3, dict(b=0.1, h=0.1, E=1.0, nu=0.3, rho=1.0)),
         "triangles_4x4.msh": ("specht_triangle", 3, dict(E=1.0, nu=0.3, h=0.1, rhoh=1.0))}


def _build(path: Path, case: str) -> None:
    element, m, section = CASES[case]
    try:
        add_mesh(Model(m), element, path, **section)
    except AncfgenError as exc:
        assert_clear_message(exc)


@FUZZ
@given(case=st.sampled_from(sorted(CASES)), flips=st.lists(st.tuples(st.integers(0, 10**5), st.integers(1, 255)),
                                                             max_size=4),
       cut=st.one_of(st.none(), st.floats(0.0, 1.0)))
def test_damaged_gmsh_files(tmp_path_factory, case, flips, cut):
    raw = bytearray((DATA / case).read_bytes())
    for at, x in flips:
        raw[at % len(raw)] ^= x
    if cut is not None:
        raw = raw[: int(len(raw) * cut)]
    path = tmp_path_factory.mktemp("gmsh") / "m.msh"
    path.write_bytes(bytes(raw))
    _build(path, case)


@FUZZ
@given(case=st.sampled_from(sorted(CASES)), line=st.integers(0, 400),
       value=st.sampled_from(["0", "-1", "99999", "1e300", "nan", "inf", "2.5", "", "0 0", "3 1 1"]))
def test_edited_numbers_in_gmsh_files(tmp_path_factory, case, line, value):
    lines = (DATA / case).read_text().splitlines()
    k = line % len(lines)
    words = lines[k].split()
    if words:
        words[line % len(words)] = value
    lines[k] = " ".join(words)
    path = tmp_path_factory.mktemp("gmsh") / "m.msh"
    path.write_text("\n".join(lines) + "\n")
    _build(path, case)
