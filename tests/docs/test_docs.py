"""Every code block of README.md and docs/*.md runs as written (docs/custom_prototype.md has its own,
deeper test in test_custom_prototype.py), and the docs point only at files that ship with the
repository.

Python blocks run in order, one namespace per document, in a scratch folder holding a copy of
docs/examples/. Shell blocks: each command is either run here (``ancfgen …``, through this
interpreter's CLI, no shell) or listed in ELSEWHERE with the file that runs it; an unclassified
command fails the test, so a new block cannot slip through unexecuted.
"""
from __future__ import annotations

import math
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FENCE = re.compile(r"^```([^\n]*)\n(.*?)^```[ \t]*$", re.S | re.M)
CLI = [sys.executable, "-m", "ancfgen.generator.cli"]
DOCS = [ROOT / "README.md"] + sorted(p for p in (ROOT / "docs").glob("*.md"))
OWN_TEST = {"custom_prototype.md"}  # executed block by block by tests/docs/test_custom_prototype.py

# command (as written, after splitting at &&) → (file that runs it, text that file must contain)
ELSEWHERE = {
    'pip install ".[all]"': (".ci/run", 'pip install -q -c .ci/constraints.txt ".[all]"'),
    "ancfgen demo": ("tests/examples/test_examples.py", '"demo", "--quick"'),
    "python -m pytest tests -n auto": (".ci/run", "python -m pytest tests -n auto"),
    "ancfgen generate --all": (".ci/run", "ancfgen generate --all --out generated"),
    "apt-get install libsuitesparse-dev libopenblas0-pthread": (".ci/run", "libsuitesparse-dev libopenblas0-pthread"),
    'pip install numpy "cython<3" setuptools wheel': (".ci/run", 'numpy "cython<3" setuptools wheel'),
    "mpiexec -n 2 python my_model.py": ("tests/runtime/engines/test_petsc.py", '[MPIEXEC, "-n", str(ranks), sys.executable'),
    "apt-get install petsc-dev slepc-dev pkg-config": (".ci/run", "petsc-dev slepc-dev pkg-config"),
    "export PETSC_DIR=$(pkg-config --variable=prefix PETSc) SLEPC_DIR=$(pkg-config --variable=prefix SLEPc)":
        (".ci/run", "export PETSC_DIR=$(pkg-config --variable=prefix PETSc) SLEPC_DIR=$(pkg-config --variable=prefix SLEPc)"),
    # petsc4py before slepc4py (its setup.py imports petsc4py); CI runs both with pip's cache off
    "pip install --no-build-isolation petsc4py==3.18.5 mpi4py":
        (".ci/run", 'PIP_NO_CACHE_DIR=1 pip install -q -c .ci/constraints.txt --no-build-isolation "petsc4py==3.18.5" mpi4py'),
    'pip install --no-build-isolation ".[mpi]"':
        (".ci/run", 'PIP_NO_CACHE_DIR=1 pip install -q -c .ci/constraints.txt --no-build-isolation ".[mpi]"'),
    "mpiexec -n 2 python docs/examples/parallel_plate.py":
        ("tests/runtime/engines/test_petsc.py", '"docs" / "examples" / "parallel_plate.py"'),
    "mpiexec -n 2 python docs/examples/parallel_grid.py":
        ("tests/runtime/engines/test_petsc_distributed.py", '"docs" / "examples" / "parallel_grid.py"'),
    "sbatch docs/parallel.sbatch my_model.py": ("tests/docs/test_docs.py", '["bash", "-n", str(ROOT / "docs" / "parallel.sbatch")]'),
}
# Not run: they need several hosts or a Slurm cluster (the batch script's syntax is checked below).
NEEDS_CLUSTER = ("mpiexec --hostfile",)
# Not run by the tests, on purpose: timing tables that take minutes (benchmarks/README.md explains
# them; compare_exudyn.py has a smoke test in tests/integration/test_bench_smoke.py).
NOT_RUN = ("python benchmarks/bench_kernels.py", "python benchmarks/bench_runtime.py",
           "python benchmarks/compare_exudyn.py", "python benchmarks/plates_at_scale.py")


def blocks(doc: Path) -> list[tuple[str, str]]:
    return [(info.strip(), body) for info, body in FENCE.findall(doc.read_text(encoding="utf-8"))]


def commands(body: str) -> list[str]:
    """The commands of a shell block: comments dropped, ``$ `` prompts and ``&&`` chains split."""
    out = []
    for line in body.splitlines():
        line = re.sub(r"\s+#.*$", "", line.strip())
        if line.startswith("$ "):
            line = line[2:]
        if not line or line.startswith("#"):
            continue
        out += [c.strip() for c in line.split("&&")]
    return out


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_block_is_seen_and_of_a_known_kind(doc):
    text = doc.read_text(encoding="utf-8")
    # an indented fence would be invisible to FENCE, i.e. never executed
    assert not re.search(r"^[ \t]+```", text, re.M), f"{doc.name}: indented code fence"
    assert text.count("```") == 2 * len(blocks(doc)), f"{doc.name}: unbalanced code fences"
    for info, _ in blocks(doc):
        assert info.split(" ")[0] in ("python", "bash", "console", "text"), (doc.name, info)


@pytest.mark.parametrize("doc", [d for d in DOCS if d.name not in OWN_TEST], ids=lambda p: p.name)
def test_listings_are_the_files_they_name(doc):
    """A ``python file=PATH`` block (or the blocks naming one file, in order) is that file as it ships."""
    named: dict[str, list[str]] = {}
    for info, body in blocks(doc):
        if " file=" in info:
            named.setdefault(info.split(" file=", 1)[1].strip(), []).append(body)
    for path, pieces in named.items():
        assert "\n".join(pieces) == (ROOT / path).read_text(encoding="utf-8"), (doc.name, path)


def test_the_readme_has_its_runnable_blocks():
    kinds = [info for info, _ in blocks(ROOT / "README.md")]
    assert kinds.count("python") >= 2 and kinds.count("bash") >= 3


@pytest.mark.parametrize("doc", [d for d in DOCS if d.name not in OWN_TEST], ids=lambda p: p.name)
def test_blocks_run_as_written(doc, tmp_path, monkeypatch):
    shutil.copytree(ROOT / "docs" / "examples", tmp_path / "docs" / "examples")
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("ANCFGEN_ELEMENT_PATH", raising=False)
    ns: dict = {"__name__": f"doc_{doc.stem}"}
    ran = 0
    for info, body in blocks(doc):
        kind = info.split(" ")[0]
        if kind == "python":
            exec(compile(body, str(doc), "exec"), ns)
            ran += 1
        elif kind in ("bash", "console"):
            for cmd in commands(body):
                ran += run_command(cmd, tmp_path)
    if doc.name == "README.md":
        check_readme_results(ns)
    assert ran or all(info == "text" for info, _ in blocks(doc))  # text blocks are output listings


def run_command(cmd: str, cwd: Path) -> int:
    if cmd in ELSEWHERE:
        where, evidence = ELSEWHERE[cmd]
        assert evidence in (ROOT / where).read_text(encoding="utf-8"), (cmd, where)
        return 0
    if cmd.startswith(NOT_RUN + NEEDS_CLUSTER):
        return 0
    argv = shlex.split(cmd)
    env = dict(os.environ)
    env.pop("ANCFGEN_ELEMENT_PATH", None)
    while argv and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*=.*", argv[0]):
        k, v = argv.pop(0).split("=", 1)
        env[k] = v
    assert argv and argv[0] == "ancfgen", f"a command the docs test does not know how to run: {cmd!r}"
    r = subprocess.run(CLI + argv[1:], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, (cmd, r.stdout[-3000:], r.stderr[-3000:])
    return 1


def check_readme_results(ns: dict) -> None:
    """The plate snippet (the README's last Python block) computes what its comment says: the
    centre deflection of Navier's series (examples/references.py), to the 8×8 mesh's accuracy."""
    from ancfgen.examples import references as ref
    D = 2.1e11 * 0.01**3 / (12 * (1 - 0.3**2))
    assert ns["w_centre"] == pytest.approx(ref.ss_plate_center_deflection_uniform(1e3, 1.0, D), rel=1e-3)


def test_beam_snippet_matches_euler_bernoulli(tmp_path, monkeypatch):
    """The README's runtime snippet alone: the tip deflection is qL⁴/8EI to the mesh's accuracy and
    the first frequency is the βL = 1.8751 cantilever's."""
    monkeypatch.chdir(tmp_path)
    body = next(b for info, b in blocks(ROOT / "README.md") if info == "python")
    ns: dict = {}
    exec(compile(body, "README.md", "exec"), ns)
    E, A, I, rho, L = 2.1e11, 1e-4, 1e-4**2 / 12, 7850.0, 1.0
    q = rho * A * 9.81
    tip = -ns["res"].q[ns["system"].index(ns["beam"].last, "r", 1)]
    assert tip == pytest.approx(q * L**4 / (8 * E * I), rel=1e-3)
    f1 = ns["natural_frequencies"](ns["system"], 4).frequencies_hz[0]
    assert f1 == pytest.approx(1.8751041**2 / (2 * math.pi * L**2) * math.sqrt(E * I / (rho * A)), rel=1e-4)


# Files a document may name without shipping them: what commands write, element files, placeholders.
WRITTEN = {"formulas.md", "manifest.json", "results.txt", "compare.json", "compare.png", "report.md"}


@pytest.mark.parametrize("doc", DOCS + [ROOT / "CHANGELOG.md"], ids=lambda p: p.name)
def test_docs_name_only_files_that_ship(doc):
    text = doc.read_text(encoding="utf-8")
    assert "../shared" not in text
    for link in re.findall(r"\]\(([^)#\s]+)\)", text):  # Markdown links to local files
        if "://" in link:
            continue
        assert (doc.parent / link).exists(), f"{doc.name} links to {link}, which is not in the repository"
    for name in set(re.findall(r"`([\w./-]+\.md)`", text)):  # `something.md` in code spans
        if Path(name).name in WRITTEN:
            continue
        here = [doc.parent / name, ROOT / name, ROOT / "docs" / name]
        assert any(p.exists() for p in here), f"{doc.name} mentions {name}, which does not ship"


def test_elements_md_beam_energy_claim():
    """docs/elements.md: on the pendulum example (n = 8, h = 1 ms, ρ∞ = 1) planar_beam and
    planar_beam_gi end 0.20 m apart after 1 s; at the straight reference they are the same element."""
    import numpy as np
    from ancfgen.examples.pendulum import pendulum
    from ancfgen.runtime.dynamic import integrate
    text = (ROOT / "docs" / "elements.md").read_text(encoding="utf-8")
    assert "0.20 m apart after 1 s" in text
    tips = []
    for el in ("planar_beam", "planar_beam_gi"):
        s, tip = pendulum(8, element=el)
        r = integrate(s, 1.0, 1e-3, rho_inf=1.0)
        tips.append(r.final.q[[s.index(tip, "r", 0), s.index(tip, "r", 1)]])
    assert float(np.linalg.norm(tips[0] - tips[1])) == pytest.approx(0.20, abs=0.005)


def test_api_reference_builds_without_warnings(tmp_path):
    """The README's pdoc command documents every runtime and generator module and prints no
    warning. CI builds the API reference only here (.ci/run runs the suite, no pdoc step of its own)."""
    pytest.importorskip("pdoc")
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    cmd = re.search(r"`(python -m pdoc [^`]+)`", readme).group(1)
    modules = cmd.split(" -m pdoc ")[1].split(" -o ")[0]
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    # CI builds these pages through this test, once: it runs the suite and no pdoc of its own
    assert "python -m pytest tests -n auto" in ci and "-m pdoc" not in ci
    assert modules == "ancfgen.runtime ancfgen.generator '!ancfgen.runtime._namespace'", modules
    argv = [sys.executable, "-W", "error"] + shlex.split(cmd)[1:]
    r = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "warn" not in (r.stdout + r.stderr).lower(), r.stdout + r.stderr
    api = tmp_path / "api-docs"
    for page in ("ancfgen/runtime.html", "ancfgen/runtime/model.html", "ancfgen/runtime/solvers/static.html",
                 "ancfgen/generator/check.html", "ancfgen/generator/library/bfs_plate.html"):
        assert (api / page).is_file(), page
    assert not (api / "ancfgen" / "runtime" / "_namespace.html").exists()


def test_the_slurm_script_parses():
    """docs/parallel.sbatch (docs/parallel.md's Slurm recipe) is valid bash, and its #SBATCH lines
    come before the first command (sbatch stops reading them there)."""
    r = subprocess.run(["bash", "-n", str(ROOT / "docs" / "parallel.sbatch")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    lines = (ROOT / "docs" / "parallel.sbatch").read_text(encoding="utf-8").splitlines()
    first_cmd = next(i for i, ln in enumerate(lines) if ln.strip() and not ln.startswith("#"))
    assert all(i < first_cmd for i, ln in enumerate(lines) if ln.startswith("#SBATCH"))
    assert sum(ln.startswith("#SBATCH") for ln in lines) >= 4 and "srun" in lines[-1]


def test_the_readme_quotes_the_demos_own_time_estimate():
    """The README's demo timings are what `ancfgen demo` itself estimates in its header on 2 cores
    (examples/demo.py's per-job CPU table over the workers): one source, so that they cannot drift
    apart again (issue 26: the header said 95 s and 29 s, the README 75 s and 17 s)."""
    from ancfgen.examples.demo import estimate_s
    readme = " ".join((ROOT / "README.md").read_text(encoding="utf-8").split())
    m = re.search(r"`ancfgen demo` about (\d+) s with a warm kernel cache.*?`--quick` about (\d+) s", readme)
    assert m, "the README's demo timings sentence changed: keep it quoting the demo's estimate"
    assert (int(m.group(1)), int(m.group(2))) == (round(estimate_s(False)), round(estimate_s(True)))
