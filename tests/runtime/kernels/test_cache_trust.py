"""The kernel cache loads only what this user built (runtime/kernels/cache.py, "Trust").

A planted entry (COMPLETE + .so, with a correct SHA-256: the key is predictable) used to be loaded
and run; a truncated .so with a recomputed COMPLETE killed the process with a bus error."""
from __future__ import annotations

import hashlib
import logging
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from ancfgen.runtime.kernels import cache
from ancfgen.runtime.compile import CacheError, load_module
from test_cache import CDEF, SOURCE, check_lib, entries, run_child


@pytest.fixture(autouse=True)
def _fresh_roots(monkeypatch, tmp_path):
    # roots are checked once per process; every test starts unchecked, with its own fallback dir
    monkeypatch.setattr(cache, "_ROOTS", {})
    monkeypatch.setattr(cache, "_fallback_root", lambda: tmp_path / "private-fallback")


@pytest.fixture(scope="module")
def foreign_cache(tmp_path_factory) -> Path:
    """A cache built by another process with its own signing key (as an attacker's would be)."""
    root = tmp_path_factory.mktemp("foreign")
    assert run_child(root)["hit"] is False
    return root


def _recompute_marker(entry: Path) -> None:
    """What an attacker (or a careless repair script) can do: COMPLETE rewritten with the .so's
    real SHA-256 and size, the signature kept."""
    (so,) = entry.glob("*.so")
    fields = (entry / "COMPLETE").read_text().split("  ")
    data = so.read_bytes()
    fields[0], fields[2] = hashlib.sha256(data).hexdigest(), str(len(data))
    (entry / "COMPLETE").write_text("  ".join(fields))


def test_planted_entry_is_not_loaded(foreign_cache, tmp_path, caplog):
    mine = tmp_path / "mine"
    load_module("kother", SOURCE.replace("a + b", "b + a"), CDEF, cache_dir=mine)  # creates my key
    (planted,) = entries(foreign_cache)
    shutil.copytree(planted, mine / planted.name)  # same key: the key is a hash of public inputs
    with caplog.at_level(logging.WARNING, logger="ancfgen"):
        m = load_module("kadd", SOURCE, CDEF, cache_dir=mine)
    assert m.cache_hit is False  # rebuilt, not the planted .so
    assert any("not signed by this cache" in r.getMessage() for r in caplog.records)
    check_lib(m)
    assert load_module("kadd", SOURCE, CDEF, cache_dir=mine).cache_hit is True


def test_truncated_so_with_recomputed_marker_does_not_crash(foreign_cache, tmp_path):
    root = tmp_path / "c"
    shutil.copytree(foreign_cache, root)
    (entry,) = entries(root)
    (so,) = entry.glob("*.so")
    so.write_bytes(so.read_bytes()[: so.stat().st_size // 2])
    _recompute_marker(entry)
    out = run_child(root)  # in a child: a bus error there fails the assertion instead of pytest
    assert out["hit"] is False and out["add"] == 2.5


def test_size_is_checked_before_mapping(foreign_cache, tmp_path, caplog):
    root = tmp_path / "c"
    shutil.copytree(foreign_cache, root)
    (entry,) = entries(root)
    (so,) = entry.glob("*.so")
    with open(so, "ab") as f:
        f.write(b"\0" * 16)
    with caplog.at_level(logging.WARNING, logger="ancfgen"):
        assert load_module("kadd", SOURCE, CDEF, cache_dir=root).cache_hit is False
    assert any("were recorded when it was built" in r.getMessage() for r in caplog.records)


@pytest.mark.parametrize("target", ["entry", "so", "marker"])
def test_group_writable_entry_is_rebuilt(foreign_cache, tmp_path, caplog, target):
    root = tmp_path / "c"
    shutil.copytree(foreign_cache, root)
    (entry,) = entries(root)
    path = {"entry": entry, "so": next(entry.glob("*.so")), "marker": entry / "COMPLETE"}[target]
    os.chmod(path, stat.S_IMODE(path.stat().st_mode) | 0o020)
    with caplog.at_level(logging.WARNING, logger="ancfgen"):
        m = load_module("kadd", SOURCE, CDEF, cache_dir=root)
    assert m.cache_hit is False
    assert any("group- or world-writable" in r.getMessage() for r in caplog.records)
    assert not stat.S_IMODE(m.path.stat().st_mode) & 0o022


@pytest.mark.parametrize("mode", [0o777, 0o775])
def test_shared_writable_root_is_not_used(tmp_path, caplog, mode):
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, mode)
    with caplog.at_level(logging.WARNING, logger="ancfgen"):
        m = load_module("kadd", SOURCE, CDEF, cache_dir=shared)
    check_lib(m)
    assert m.path.parent.parent == tmp_path / "private-fallback"
    assert not list(shared.iterdir())  # nothing built in (or read from) the shared dir
    msg = " ".join(r.getMessage() for r in caplog.records)
    assert "group- or world-writable" in msg and "ANCFGEN_CACHE_DIR" in msg


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="chown needs root")
def test_root_owned_by_someone_else_is_not_used(tmp_path, caplog):
    other = tmp_path / "other"
    other.mkdir()
    os.chown(other, 65534, 65534)
    with caplog.at_level(logging.WARNING, logger="ancfgen"):
        m = load_module("kadd", SOURCE, CDEF, cache_dir=other)
    assert m.path.parent.parent == tmp_path / "private-fallback"
    assert any("owned by uid 65534" in r.getMessage() for r in caplog.records)


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="chown needs root")
def test_entry_owned_by_someone_else_is_rebuilt(foreign_cache, tmp_path, caplog):
    root = tmp_path / "c"
    shutil.copytree(foreign_cache, root)
    (entry,) = entries(root)
    os.chown(next(entry.glob("*.so")), 65534, 65534)
    with caplog.at_level(logging.WARNING, logger="ancfgen"):
        assert load_module("kadd", SOURCE, CDEF, cache_dir=root).cache_hit is False
    assert any("owned by uid 65534" in r.getMessage() for r in caplog.records)


def test_loose_signing_key_is_replaced(foreign_cache, tmp_path, caplog):
    root = tmp_path / "c"
    shutil.copytree(foreign_cache, root)
    os.chmod(root / ".signing-key", 0o644)  # others could read it, so could forge signatures
    with caplog.at_level(logging.WARNING, logger="ancfgen"):
        assert load_module("kadd", SOURCE, CDEF, cache_dir=root).cache_hit is False
    assert stat.S_IMODE((root / ".signing-key").stat().st_mode) == 0o600
    assert any("not a private 32-byte key" in r.getMessage() for r in caplog.records)


def test_cache_path_that_is_a_file(tmp_path, monkeypatch):
    f = tmp_path / "cachefile"
    f.write_text("not a directory")
    monkeypatch.setenv("ANCFGEN_CACHE_DIR", str(f))
    with pytest.raises(CacheError, match=r"cachefile: the path exists and is not a directory; set ANCFGEN_CACHE_DIR"):
        load_module("kadd", SOURCE, CDEF)
    with pytest.raises(CacheError, match=r"cannot be created .*ANCFGEN_CACHE_DIR"):
        load_module("kadd", SOURCE, CDEF, cache_dir=f / "sub")
    assert f.read_text() == "not a directory"


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root may write read-only dirs")
def test_read_only_cache_dir(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(ro, 0o555)
    try:
        with pytest.raises(CacheError, match=r"ro: it is not writable; set ANCFGEN_CACHE_DIR"):
            load_module("kadd", SOURCE, CDEF, cache_dir=ro)
    finally:
        os.chmod(ro, 0o755)


def test_umask_002_still_gives_a_trusted_cache(tmp_path):
    # user-private-group systems default to umask 002: the entries must not come out group-writable
    code = ("import os, sys; os.umask(0o002); from ancfgen.runtime.compile import load_module; "
            f"m = load_module('kadd', {SOURCE!r}, {CDEF!r}, cache_dir=sys.argv[1]); print(m.cache_hit)")
    for expect in ("False", "True"):
        out = subprocess.run([sys.executable, "-c", code, str(tmp_path / "c")], capture_output=True, text=True,
                             timeout=120)
        assert out.returncode == 0, out.stderr
        assert out.stdout.strip() == expect
