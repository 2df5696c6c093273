"""Fuzz the command line: random argument lists for list, generate, show and check.

Element derivation and the invariant checks of a valid target are replaced by recorders (this
boundary is argument handling; both have their own tests). Invariant: the exit code is 0, 1 or 2
(argparse's usage errors and the CLI's SystemExit messages count), stderr never shows a
traceback, and nothing is written outside the folder given as --out."""
from __future__ import annotations

import io
import sys
from pathlib import Path

from hypothesis import given, strategies as st

from ancfgen.generator import check_cli, pipeline
from ancfgen.generator.cli import main
from fuzz_support import FUZZ

TOKENS = ["--json", "--all", "--out", "--jobs", "--quiet", "--cse", "sympy", "symengine", "--c", "--latex",
          "planar_beam", "spatial_cable", "bfs_plate", "no_such", "x.py", "o", "./planar_beam", "-1", "0", "2",
          "1e9", "", " ", "--", "-", "--help", "-h", "--markdown", "--prototype", "--unknown", "ü", "a\udcffb",
          "../escape", "/dev/null", "generated", "--json=1", "--out=o2", "list", "show", "generate"]


def snapshot(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


@FUZZ
@given(cmd=st.sampled_from(["list", "generate", "show", "check", "bogus", ""]),
       rest=st.lists(st.one_of(st.sampled_from(TOKENS), st.text(max_size=12)), max_size=6))
def test_random_command_lines(tmp_path_factory, monkeypatch, cmd, rest):
    work = tmp_path_factory.mktemp("fuzzcli")
    (work / "cwd").mkdir()
    monkeypatch.chdir(work / "cwd")
    monkeypatch.setattr(pipeline, "generate_many", lambda jobs, *a, **k: [])
    monkeypatch.setattr(check_cli, "run_checks", lambda *a, **k: [])  # where the command line looks it up
    # the interpreter's own stream error handlers: stdout strict, stderr backslashreplace
    out = io.TextIOWrapper(io.BytesIO(), encoding="utf-8", errors="strict")
    errs = io.TextIOWrapper(io.BytesIO(), encoding="utf-8", errors="backslashreplace")
    monkeypatch.setattr(sys, "stdout", out)
    monkeypatch.setattr(sys, "stderr", errs)
    argv = [cmd, *rest] if cmd else rest
    if cmd == "check" and any(t in ("planar_beam", "spatial_cable", "bfs_plate", "./planar_beam") for t in rest):
        argv = [cmd] + [t for t in rest if t not in ("planar_beam", "spatial_cable", "bfs_plate", "./planar_beam")]
    if "--help" in argv or "-h" in argv:
        argv = [t for t in argv if t not in ("--help", "-h")]
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse usage errors and the CLI's own messages
        rc = exc.code if isinstance(exc.code, int) else 1
        if not isinstance(exc.code, int) and exc.code is not None:
            assert str(exc.code).startswith("ancfgen"), exc.code
    errs.flush()
    err = errs.buffer.getvalue().decode("utf-8")
    assert rc in (0, 1, 2), (argv, rc, err)
    assert "Traceback" not in err, (argv, err)
    written = snapshot(work) - {"cwd"}
    assert all(p.startswith(("cwd/o", "cwd/o2")) for p in written), (argv, written)
