"""Fuzz the files ancfgen reads back: an element folder's manifest.json and sources, and kernel
cache entries, with random byte flips, truncations and JSON value changes.

Element folders: loading and one kernel call either work (the damage hit only free text such as
a description) or raise an AncfgenError (ElementNotFoundError / ElementIntegrityError / ...).
Cache entries: the loader's check (cache._try_load) either refuses the entry with a reason, or
the damage did not touch what it verifies; it never maps a damaged .so (which could kill the
process). The cache fuzz calls the check directly, so that a refused entry is not rebuilt 2000
times (rebuilding is tested in test_cache.py / test_cache_trust.py)."""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, strategies as st

from ancfgen.runtime.kernels import cache
from ancfgen.runtime.element import Element
from ancfgen.runtime.errors import AncfgenError
from fuzz_support import FUZZ, assert_clear_message
from test_cache import run_child

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "generated" / "planar_beam"
FILES = ["manifest.json", "planar_beam.c", "planar_beam.h"]
JSON_VALUES = [None, 0, -1, 8, 9, 10**12, 1.5, "8", "", [], {}, [0], True, "planar_beam", "x" * 300]

damage = st.one_of(
    st.tuples(st.just("flip"), st.sampled_from(FILES), st.integers(0, 10**7), st.integers(1, 255)),
    st.tuples(st.just("truncate"), st.sampled_from(FILES), st.integers(0, 10**7)),
    st.tuples(st.just("delete"), st.sampled_from(FILES)),
    st.tuples(st.just("json"), st.sampled_from(["ndof", "m", "n_measures", "params", "terms", "coordinates", "files",
                                                "kernels", "prototype", "node_dofs", "name", "shapes", "density"]),
              st.sampled_from(JSON_VALUES)),
    st.tuples(st.just("json-deep"), st.integers(0, 60), st.sampled_from(JSON_VALUES)),
)


def leaves(obj, path=()):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from leaves(v, path + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from leaves(v, path + (i,))
    else:
        yield path


def apply(folder: Path, d) -> None:
    kind = d[0]
    if kind in ("flip", "truncate", "delete"):
        p = folder / d[1]
        if not p.exists():
            return
        data = bytearray(p.read_bytes())
        if kind == "delete":
            p.unlink()
            return
        if kind == "flip" and data:
            data[d[2] % len(data)] ^= d[3]
        elif kind == "truncate":
            del data[d[2] % (len(data) + 1):]
        p.write_bytes(bytes(data))
        return
    p = folder / "manifest.json"
    try:
        man = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return
    if kind == "json" and isinstance(man, dict):
        man[d[1]] = d[2]
    elif kind == "json-deep":
        paths = list(leaves(man))
        if not paths or not paths[d[1] % len(paths)]:
            return
        *head, last = paths[d[1] % len(paths)]
        obj = man
        for k in head:
            obj = obj[k]
        obj[last] = d[2]
    p.write_text(json.dumps(man), encoding="utf-8")


@FUZZ
@given(damages=st.lists(damage, min_size=1, max_size=3))
def test_damaged_element_folders(tmp_path_factory, damages):
    folder = tmp_path_factory.mktemp("fuzzel") / "planar_beam"
    shutil.copytree(SRC, folder)
    for d in damages:
        apply(folder, d)
    try:
        el = Element(folder)
        M = el.mass(np.array([1.0, 2.0, 3.0, 4.0]))
        f = el.force(np.zeros(el.ndof), np.zeros(el.n_measures), np.ones(len(el.params)))
    except AncfgenError as exc:
        assert_clear_message(exc)
        return
    # accepted: then it is the original element (the damage was only in free text)
    assert el.ndof == 8 and M.shape == (1, 8, 8) and f.shape == (1, 8)


@pytest.fixture(scope="module")
def cache_template(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("fuzzcache")
    assert run_child(root)["hit"] is False
    return root


def _entry(root: Path) -> Path:
    (entry,) = [p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".") and p.name != "failed"]
    return entry


@FUZZ
@given(target=st.sampled_from(["COMPLETE", "so", ".signing-key"]), kind=st.sampled_from(["flip", "truncate", "append"]),
       where=st.integers(0, 10**6), xor=st.integers(1, 255))
def test_damaged_cache_entries_are_refused(tmp_path_factory, cache_template, target, kind, where, xor):
    root = tmp_path_factory.mktemp("c") / "cache"
    shutil.copytree(cache_template, root)
    entry = _entry(root)
    p = next(entry.glob("*.so")) if target == "so" else (root / target if target == ".signing-key" else entry / target)
    data = bytearray(p.read_bytes())
    original = bytes(data)
    if kind == "flip":
        data[where % len(data)] ^= xor
    elif kind == "truncate":
        del data[where % len(data):]
    else:
        data += bytes([xor]) * (1 + where % 64)
    p.write_bytes(bytes(data))
    os.chmod(p, 0o600 if target == ".signing-key" else 0o644)
    key = entry.name
    module, problem = cache._try_load(entry, f"_ancfgen_kadd_{key[:16]}", key, cache._trust_secret(root))
    if module is not None:  # only when the damage changed no field the loader verifies:
        assert target == "COMPLETE" and bytes(data).decode("latin-1").split() == original.decode().split(), data
        return
    assert problem
