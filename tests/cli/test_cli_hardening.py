"""Smaller CLI defects of issue 13: names validated before deriving, --out into the package,
built-ins shadowed by files in the working directory, non-UTF-8 prototype paths."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from ancfgen.generator import pipeline
from ancfgen.generator.cli import main
from ancfgen.generator.prototype import PrototypeError
from ancfgen.runtime.errors import AncfgenError
from test_custom_prototype import definition

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def no_derivation(monkeypatch):
    """Fail the test if anything is derived: these errors must come before the (slow) derivation."""
    def boom(*a, **k):
        raise AssertionError("derivation started")
    monkeypatch.setattr(pipeline, "generate_many", boom)


@pytest.mark.parametrize("length", [65, 220, 300])
def test_long_name_is_refused_before_deriving(tmp_path, capsys, no_derivation, length):
    # before: 220 characters generated but could never compile (and saving the failure log raised
    # "File name too long"); 300 failed only after the whole derivation
    name = "b" * length
    f = tmp_path / "long.py"
    f.write_text(definition(f"NAME = {name!r}"), encoding="utf-8")
    assert main(["generate", str(f), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"ancfgen: error: {f}: element name 'bbbb") and f"has {length} characters; at most 64" in err
    assert not (tmp_path / "out").exists()


def test_kernel_name_length_is_checked_in_the_loader(tmp_path):
    from ancfgen.runtime.compile import load_module
    with pytest.raises(ValueError, match="is 200 characters long; at most 128"):
        load_module("k" * 200, "int f(void) { return 1; }\n", "int f(void);", cache_dir=tmp_path)


def _installed(sub: str) -> Path:
    """A folder of the installed package (the source tree in an editable install, site-packages in
    CI's): 'runtime', 'generator/x', … relative to the ancfgen.<first part> package."""
    import importlib
    first, _, rest = sub.partition("/")
    d = Path(importlib.import_module(f"ancfgen.{first}").__file__).resolve().parent
    return d / rest if rest else d


@pytest.mark.parametrize("out", ["runtime", "generator/x", "generated/sub", "templates"])
def test_out_into_the_package_is_refused(tmp_path, capsys, no_derivation, out):
    f = tmp_path / "my_beam.py"
    f.write_text(definition(), encoding="utf-8")
    target = _installed(out)
    assert main(["generate", str(f), "--out", str(target), "--quiet"]) == 2
    assert "is inside the installed ancfgen package" in capsys.readouterr().err
    assert not _installed("generator/x").exists() and not _installed("generated/sub").exists()


def test_user_prototype_never_into_generated(tmp_path, capsys, no_derivation):
    f = tmp_path / "my_beam.py"
    f.write_text(definition(), encoding="utf-8")
    assert main(["generate", str(f), "--out", str(_installed("generated")), "--quiet"]) == 2
    assert "inside the installed ancfgen package" in capsys.readouterr().err


def test_file_named_like_a_builtin_does_not_shadow_it(tmp_path, monkeypatch, capsys):
    # before: `ancfgen generate planar_beam --out o` with a file ./planar_beam → "not a Python file"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "planar_beam").write_text("not python")
    seen = []
    monkeypatch.setattr(pipeline, "generate_many", lambda jobs, *a, **k: seen.extend(jobs) or [])
    assert main(["generate", "planar_beam", "--out", "o", "--quiet"]) == 0
    assert [s.name for s, _ in seen] == ["planar_beam"] and seen[0][1] == "ancfgen.generator.library.hermite_beam"
    # ./planar_beam explicitly is the file (and it is not Python)
    assert main(["generate", "./planar_beam", "--out", "o", "--quiet"]) == 2
    assert "planar_beam" in capsys.readouterr().err


def test_non_utf8_prototype_path(tmp_path):
    # before: UnicodeEncodeError traceback (the module name hashed str(path).encode())
    f = tmp_path / os.fsdecode(b"b\xffeam.py")
    f.write_text(definition('DOFS[1] = Dof(0, "theta")'), encoding="utf-8")
    r = subprocess.run([sys.executable, "-m", "ancfgen.generator.cli", "generate", os.fsencode(f), "--out",
                        str(tmp_path / "out")], capture_output=True, timeout=120)
    err = r.stderr.decode("utf-8", errors="replace")
    assert r.returncode == 2 and "Traceback" not in err, err
    assert "b\\xffeam.py" in err and "DOF 1 has kind 'theta'" in err
    from ancfgen.generator.registry import load_file
    f.write_text(definition(), encoding="utf-8")
    assert [s.name for s in load_file(f)] == ["my_beam"]


def test_prototype_error_is_an_ancfgen_error():
    assert issubclass(PrototypeError, AncfgenError)
