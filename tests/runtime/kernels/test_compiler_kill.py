"""The compiler does not outlive the loader (runtime/kernels/compile.py: _run_build_child)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(os.name != "posix" or not Path("/proc").is_dir(), reason="POSIX with /proc")

# The loader first takes Python's own Ctrl-C handler: pytest-xdist's workers run with SIGINT
# ignored (measured: SIG_IGN in a worker until a test that runs asyncio, such as the notebook
# test, happens to restore the default), SIG_IGN survives exec, and a loader started from such a
# worker never saw the signal. A user at a terminal has the default handler.
LOADER = textwrap.dedent("""\
    import signal, sys
    signal.signal(signal.SIGINT, signal.default_int_handler)
    from ancfgen.runtime.compile import load_module
    load_module("kslow", "double slow(double a) { return a; }\\n", "double slow(double a);", cache_dir=sys.argv[1])
""")


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"  # a zombie has stopped running (its reaper may be slow in a container)


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT, signal.SIGTERM])
def test_compiler_is_killed_with_the_loader(tmp_path, sig):
    pidfile = tmp_path / "cc.pid"
    fake_cc = tmp_path / "slowcc"
    fake_cc.write_text(f'#!/bin/sh\nif [ "$1" = --version ]; then echo slowcc 1.0; exit 0; fi\n'
                       f'echo $$ > {pidfile}\nexec sleep 300\n')
    fake_cc.chmod(0o755)
    env = dict(os.environ, CC=str(fake_cc))
    loader = subprocess.Popen([sys.executable, "-c", LOADER, str(tmp_path / "cache")], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while not pidfile.exists() or not pidfile.read_text().strip():
            assert time.monotonic() < deadline, "the fake compiler never started"
            assert loader.poll() is None, "the loader exited early"
            time.sleep(0.05)
        cc_pid = int(pidfile.read_text())
        assert alive(cc_pid)
        loader.send_signal(sig)
        loader.wait(timeout=30)
        deadline = time.monotonic() + 10
        while alive(cc_pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not alive(cc_pid), f"the compiler (pid {cc_pid}) kept running after the loader got signal {sig}"
    finally:
        if loader.poll() is None:
            loader.kill()
        if pidfile.exists() and pidfile.read_text().strip() and alive(int(pidfile.read_text())):
            os.kill(int(pidfile.read_text()), signal.SIGKILL)


def children(pid: int) -> list[int]:
    out = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                ppid = int((p / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            if ppid == pid and alive(int(p.name)):
                out.append(int(p.name))
    return out


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_generation_workers_die_with_the_cli(tmp_path, sig):
    # before: `ancfgen generate` killed during a parallel run left its workers deriving plates
    cmd = [sys.executable, "-m", "ancfgen.generator.cli", "generate", "bfs_plate", "acm_plate", "--out",
           str(tmp_path / "out"), "--quiet", "--jobs", "2"]
    cli = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 60
        while len(workers) < 2:
            assert time.monotonic() < deadline and cli.poll() is None, "the workers never started"
            time.sleep(0.1)
            workers = children(cli.pid)
        cli.send_signal(sig)
        cli.wait(timeout=30)
        deadline = time.monotonic() + 10
        while any(alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(alive(w) for w in workers), f"workers {workers} kept running after signal {sig}"
        assert not (tmp_path / "out" / "bfs_plate").exists()
    finally:
        if cli.poll() is None:
            cli.kill()
        for w in workers:
            if alive(w):
                os.kill(w, signal.SIGKILL)
