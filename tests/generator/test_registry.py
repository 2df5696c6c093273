"""A user's definition file is read from its text every time (generator/registry.py: load_file)."""
from __future__ import annotations

import os
import sys

from ancfgen.generator.registry import load_file

SPEC = '''from ancfgen.generator.energy import beam_energy
from ancfgen.generator.library.hermite_beam import PROTOTYPE
from ancfgen.generator.transform import ElementSpec
ELEMENTS = [ElementSpec("{name}", PROTOTYPE, beam_energy(2))]
'''


def test_an_edited_definition_is_read_again_even_within_the_same_second(tmp_path, monkeypatch):
    """With bytecode caching on (a user's default), an edit that keeps the file's size and mtime
    must not be hidden by a cached .pyc, and no __pycache__ appears beside the file."""
    monkeypatch.setattr(sys, "dont_write_bytecode", False)
    f = tmp_path / "mine.py"
    f.write_text(SPEC.format(name="mine_a"), encoding="utf-8")
    st = f.stat()
    assert [s.name for s in load_file(f)] == ["mine_a"]
    f.write_text(SPEC.format(name="mine_b"), encoding="utf-8")  # same size
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns))  # and the same timestamp
    assert [s.name for s in load_file(f)] == ["mine_b"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.py"]
