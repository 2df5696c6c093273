"""Loading an element trusts neither a copied/edited manifest.json nor an edited source: the
compiled kernels' own sizes (<name>_sizes) and the recorded SHA-256s are compared first."""
from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path

import numpy as np
import pytest

from ancfgen.runtime.element import Element, available
from ancfgen.runtime.errors import ElementIntegrityError, ElementNotFoundError

ROOT = Path(__file__).resolve().parents[3]
SRC = ROOT / "generated" / "planar_beam"


@pytest.fixture
def copy(tmp_path) -> Path:
    dst = tmp_path / "planar_beam"
    shutil.copytree(SRC, dst)
    return dst


def edit_manifest(folder: Path, change) -> None:
    p = folder / "manifest.json"
    man = json.loads(p.read_text(encoding="utf-8"))
    change(man)
    p.write_text(json.dumps(man), encoding="utf-8")


def test_copied_manifest_with_smaller_ndof_is_refused(copy):
    # the reproduction: "ndof": 4 in a copied manifest segfaulted the next call
    def shrink(man):
        man["ndof"] = 4
        man["coordinates"] = [c for c in man["coordinates"] if c["index"] < 4]
    edit_manifest(copy, shrink)
    el = Element(copy)
    with pytest.raises(ElementIntegrityError, match=r"does not match the compiled kernels: ndof = 4 \(compiled: 8\)"):
        el.force(np.zeros(4), np.zeros(el.n_measures), np.ones(len(el.params)))


@pytest.mark.parametrize("field, value, shown", [
    (("prototype", "n_shape"), 3, "n_shape = 3 (compiled: 4)"),
    (("prototype", "dim"), 2, "dim = 2 (compiled: 1)"),
])
def test_other_size_mismatches_are_refused(copy, field, value, shown):
    def change(man):
        man[field[0]][field[1]] = value
    edit_manifest(copy, change)
    with pytest.raises(ElementIntegrityError, match=rf"{shown.replace('(', '[(]').replace(')', '[)]')}"):
        Element(copy).module


def test_fewer_params_is_refused(copy):
    edit_manifest(copy, lambda man: man["params"].pop())
    with pytest.raises(ElementIntegrityError, match=r"n_params = 3 \(compiled: 4\)"):
        Element(copy).module


@pytest.mark.parametrize("fname", ["planar_beam.c", "planar_beam.h"])
def test_edited_source_is_refused(copy, fname, monkeypatch):
    monkeypatch.delenv("ANCFGEN_ALLOW_EDITED", raising=False)
    p = copy / fname
    p.write_text(p.read_text(encoding="utf-8") + "\n/* edited */\n", encoding="utf-8")
    with pytest.raises(ElementIntegrityError, match=rf"{fname} differs from the SHA-256 recorded in manifest.json.*"
                                                    "ANCFGEN_ALLOW_EDITED=1"):
        Element(copy).module


def test_edited_source_with_explicit_opt_in(copy, monkeypatch, caplog):
    p = copy / "planar_beam.c"
    p.write_text(p.read_text(encoding="utf-8").replace("do not edit by hand", "edited by hand"), encoding="utf-8")
    monkeypatch.setenv("ANCFGEN_ALLOW_EDITED", "1")
    with caplog.at_level(logging.WARNING, logger="ancfgen"):
        el = Element(copy)
        M = el.mass(np.array([1.0, 1.0, 1.0, 2.0]))
    assert M.shape == (1, 8, 8)
    assert any("compiling the edited file" in r.getMessage() for r in caplog.records)
    monkeypatch.delenv("ANCFGEN_ALLOW_EDITED")
    assert Element(copy, allow_edited=True).mass(np.array([1.0, 1.0, 1.0, 2.0])).shape == (1, 8, 8)


def test_source_not_utf8(copy):
    (copy / "planar_beam.c").write_bytes(b"\xff\xfe" + (copy / "planar_beam.c").read_bytes())
    with pytest.raises(ElementIntegrityError, match="not UTF-8"):
        Element(copy).module


@pytest.mark.parametrize("change, match", [
    (lambda man: man["coordinates"][0].update(index=99), "do not number 0 … 7 once each"),
    (lambda man: man["coordinates"][0].update(node=5), "does not fit the element's nodes"),
    (lambda man: man["kernels"]["force"].update(symbol="planar_beam_mass"), "kernel force is 'planar_beam_mass'"),
    (lambda man: man.update(ndof="8"), "ndof = '8' is not a valid size"),
    (lambda man: man.update(n_measures=3), "do not add up to n_measures = 3"),
    (lambda man: man.pop("terms"), r"malformed manifest \(KeyError"),
    (lambda man: man.update(params=None), "params must be a list"),
])
def test_malformed_manifest(copy, change, match):
    edit_manifest(copy, change)
    with pytest.raises(ElementIntegrityError, match=match):
        Element(copy)


def test_integrity_error_is_an_element_not_found_error():
    assert issubclass(ElementIntegrityError, ElementNotFoundError)


def test_hidden_leftover_is_not_listed(tmp_path, monkeypatch):
    # an interrupted publication leaves ".planar_beam.XXXXXXXX" with a full manifest
    shutil.copytree(SRC, tmp_path / "planar_beam")
    shutil.copytree(SRC, tmp_path / ".planar_beam.abcd1234")
    monkeypatch.setenv("ANCFGEN_ELEMENT_PATH", str(tmp_path))
    names = [d.name for d in available()]
    assert names.count("planar_beam") == 1 and not any(n.startswith(".") for n in names)
    assert [d for d in available() if d.name == "planar_beam"][0].parent == tmp_path
