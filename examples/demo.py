"""``ancfgen demo``: generate, check and simulate — the project's main job.

For each built-in element, in one worker process per core:

1. generate: re-derive it from its prototype and compare the files with the shipped kernels in
   generated/ (byte for byte with the sympy they came from, numerically under another: ``generator.sync``,
   the comparison of ``ancfgen generate --check``);
2. build/load: compile (or load from the cache) its kernels;
3. check: the paper's invariants (``ancfgen check``), reusing the derivation of step 1;

and 4. simulate: run the examples, writing the plots into the output folder.

Rows are printed as their job finishes, with an estimate of the time left (stderr); the full
table, grouped by step, is written to ``results.txt``, and the rows by job to ``results.json``.
"""
from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import sys
import time
from pathlib import Path

from ancfgen.examples._report import Row, print_table

EXAMPLES = ["cantilever_gravity", "elastica", "pendulum", "cantilever_frequencies", "spatial_cable", "plate",
            "timoshenko", "multibody"]

# CPU seconds per job (generate + build from a warm cache + check; examples), from the CPU time of
# each job run alone in a forked worker (session 6: 178 s for the elements in all). Only used
# for the "time left" estimate and the job order, rescaled by the measured/estimated ratio of the
# jobs already finished, so a slower machine still gets a fair guess.
ESTIMATE_S = {"specht_triangle": 24.8, "clough_felippa_quad": 17.4, "fp_shell_48": 15.8,
              "morley_triangle": 15.5, "bfs_plate": 12.5, "acm_plate": 8.5, "bfs_plate_linear": 8.5,
              "acm_plate_linear": 5.4, "fp_beam3d_27_ecm": 5.4, "fp_beam3d_18_ecm": 4.3,
              "fp_beam3d_24_ecm": 4.1, "fp_beam3d_24": 3.8, "fp_beam3d_24_nh": 3.8, "na_beam": 3.5,
              "spatial_cable": 3.5, "spatial_cable_gi": 3.4, "fp_beam3d_27": 3.3, "fp_beam2d_12_ecm": 3.2,
              "planar_beam": 3, "planar_beam_gi": 3, "fp_beam2d_12": 2.7, "fp_beam3d_18": 2.6,
              "fp_shell_48_eas": 15.9, "fp_beam3d_24_ellipse": 4.4, "fp_shell_48_ans_eas": 30.0,
              "fp_beam3d_24_curved": 8.0}
EXAMPLE_ESTIMATE_S = {"cantilever_gravity": 0.5, "elastica": 1, "pendulum": 1, "cantilever_frequencies": 0.5,
                      "spatial_cable": 1, "plate": 2.5, "timoshenko": 5.5, "multibody": 13}
QUICK_CHECKS = ("planar_beam", "spatial_cable", "acm_plate_linear")  # --quick: one element of each kind


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def shipped_sympy() -> str:
    """The sympy version that generated/ was made with (from a shipped manifest)."""
    from ancfgen.generator.sync import folder_versions
    from ancfgen.runtime.element import find
    return folder_versions(find("planar_beam"))[0]


def generate_row(result, seconds: float, ops: int) -> Row:
    """The demo row of ``sync.compare_generated``'s result (the same comparison as
    ``ancfgen generate --check``): files that match, or under another sympy whose text differs,
    the largest difference of the compiled kernels from this sympy's formulas."""
    if result.mode == "numeric":
        return Row(f"generate {result.name}: kernels equal generated/{result.name}'s numerically", result.value, 0.0,
                   seconds, "rel. difference", f"{result.note}; jacobian ops {ops} after CSE", result.tolerance)
    return Row(f"generate {result.name}: files identical to generated/{result.name}", result.same, result.files,
               seconds, "files", f"{result.note}; jacobian ops {ops} after CSE", 0.0)


def _element_job(name: str, generate: bool, check: bool, seed: int) -> list[Row]:
    """generate (optional) → build/load → check (optional) for one built-in element, in a worker."""
    from ancfgen.generator.check import Subject, run_checks
    from ancfgen.generator.derive import derive
    from ancfgen.generator.pipeline import generate as generate_element
    from ancfgen.generator.registry import builtin_specs
    from ancfgen.generator.sync import compare_generated
    from ancfgen.generator.transform import transform
    from ancfgen.runtime.element import Element, find
    rows = []
    spec, source = builtin_specs()[name]
    folder = find(name)
    deriv = None
    if generate:
        t0 = time.perf_counter()
        g = generate_element(spec, source)
        deriv = g.derivation
        rows.append(generate_row(compare_generated(g, folder), time.perf_counter() - t0,
                                 g.rendered.manifest["op_counts"]["jacobian"]["after_cse"]))
    el = Element(folder)
    t0 = time.perf_counter()
    mod = el.module
    rows.append(Row(f"build {name}: {'cache hit' if mod.cache_hit else 'compiled'}", 1.0, 1.0,
                    time.perf_counter() - t0, "", str(mod.path.parent)))
    if check:
        t0 = time.perf_counter()
        if deriv is None:
            deriv = derive(transform(spec))
        checks = run_checks(Subject(deriv.spec, deriv, el, folder, source), seed)
        failed = [c.id for c in checks if not c.passed]
        rows.append(Row(f"check {name}: invariants that hold (ancfgen check {name})", len(checks) - len(failed),
                        len(checks), time.perf_counter() - t0, "checks",
                        "failed: " + ", ".join(failed) if failed else "all pass", 0.0))
    return rows


def _job_estimate(fn, args: tuple) -> float:
    """The CPU seconds a job is expected to take (ESTIMATE_S, EXAMPLE_ESTIMATE_S); an element that is
    only built (not generated or checked) costs a fifth of its full job."""
    if fn is _example_job:
        return float(EXAMPLE_ESTIMATE_S.get(args[0], 5))
    return float(ESTIMATE_S.get(args[0], 10)) * (1.0 if args[1] or args[2] else 0.2)


def estimate_s(quick: bool, workers: int = 2, generate: bool = True) -> float:
    """The header's time estimate of ``ancfgen demo`` [--quick] on ``workers`` quiet cores with a warm
    kernel cache: the jobs' CPU estimates over the workers (the README quotes it for 2)."""
    from ancfgen.runtime.element import available
    names = [d.name for d in available()]
    est = [_job_estimate(_element_job, (n, generate and (not quick or n in QUICK_CHECKS),
                                        not quick or n in QUICK_CHECKS, 1)) for n in names]
    est += [_job_estimate(_example_job, (n, None, quick)) for n in EXAMPLES]
    return sum(est) / min(len(est), max(1, workers))


def _example_job(name: str, out: str | None, quick: bool) -> list[Row]:
    mod = importlib.import_module(f"ancfgen.examples.{name}")
    return mod.run(Path(out) if out else None, quick=quick)


class _Progress:
    """Prints each job's rows as it finishes, with an estimate of the time left."""

    def __init__(self, labels: list[str], estimates: list[float], workers: int, width: int) -> None:
        self.labels, self.est, self.workers, self.width = labels, estimates, max(1, workers), width
        self.done: set[int] = set()
        self.t0 = time.perf_counter()
        self.last = 0.0  # elapsed at the last finished job

    def left(self, elapsed: float) -> float:
        """Seconds left: the unfinished jobs' estimates, rescaled by this machine's speed once a fifth
        of the work is done (before, the start-up of the first short jobs made the estimate jump,
        95 → 258 s), and never below what a heartbeat has already seen pass."""
        est_done = sum(self.est[j] for j in self.done)
        scale = min(max(elapsed * self.workers / est_done, 0.5), 3.0) if est_done >= 0.2 * sum(self.est) else 1.0
        rest = sum(self.est[j] for j in range(len(self.est)) if j not in self.done) * scale / self.workers
        return max(rest - (elapsed - self.last), 1.0)

    def __call__(self, k: int, rows: list[Row]) -> None:
        self.done.add(k)
        elapsed = time.perf_counter() - self.t0
        self.last = elapsed
        for r in rows:
            print_table([r], width=self.width, header=False)
        tail = f"about {self.left(elapsed):.0f} s left" if len(self.done) < len(self.est) else "done"
        _say(f"  [{len(self.done)}/{len(self.est)}] {self.labels[k]} ({elapsed:.0f} s elapsed; {tail})")

    def tick(self) -> None:
        """The heartbeat while no job finishes (the plates and shells take up to a minute each)."""
        elapsed = time.perf_counter() - self.t0
        _say(f"  [{len(self.done)}/{len(self.est)}] … still running ({elapsed:.0f} s elapsed; "
             f"about {self.left(elapsed):.0f} s left)")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="ancfgen demo", description=__doc__.splitlines()[0].replace("``", ""))
    p.add_argument("--out", default="ancfgen-demo", help="folder for plots and the table (default: ./ancfgen-demo)")
    p.add_argument("--quick", action="store_true",
                   help="fewer refinements and shorter runs; generates and checks one element of each kind "
                        f"({', '.join(QUICK_CHECKS)})")
    p.add_argument("--no-generate", action="store_true", help="skip re-deriving the built-in elements")
    p.add_argument("--jobs", type=int, default=None, metavar="N", help="worker processes (default: one per core)")
    args = p.parse_args(argv)
    if args.jobs is not None and args.jobs < 1:
        raise SystemExit(f"ancfgen demo: --jobs {args.jobs}: give a number of worker processes ≥ 1")
    import sympy
    from ancfgen.generator.pipeline import _cpu_count, run_in_workers
    from ancfgen.runtime.element import available
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    try:
        import matplotlib  # noqa: F401
        plots = True
    except ImportError:
        plots = False
        _say("matplotlib is not installed: no plots (pip install 'ancfgen[plot]')")
    names = [d.name for d in available()]
    checked = [n for n in names if not args.quick or n in QUICK_CHECKS]
    # --quick re-derives only what it checks (one element of each kind); every element is still built
    jobs = [(_element_job, (n, not args.no_generate and n in checked, n in checked, 1), f"element {n}") for n in names]
    jobs += [(_example_job, (n, str(out) if plots else None, args.quick), f"example {n}") for n in EXAMPLES]
    est = [_job_estimate(fn, a) for fn, a, _ in jobs]
    workers = min(len(jobs), args.jobs or _cpu_count())
    # The two shortest jobs first (a first result within seconds), then the longest first, so the
    # last job to finish is a short one.
    by_length = sorted(range(len(jobs)), key=lambda k: est[k])
    order = by_length[:2] + sorted(by_length[2:], key=lambda k: -est[k])
    n_gen = 0 if args.no_generate else len(checked)
    _say(f"ancfgen demo: {len(names)} elements (generate {n_gen}, build {len(names)}, "
         f"check {len(checked)}) and {len(EXAMPLES)} examples in {workers} worker process(es); about "
         f"{sum(est) / workers:.0f} s on a quiet machine with a warm kernel cache (first run: +1–3 s per element "
         "to compile)")  # the README quotes this estimate for 2 workers (tests/docs/test_docs.py)
    _say(f"shipped kernels in generated/ were made with sympy {shipped_sympy()}; this is sympy {sympy.__version__}")
    width = 84
    print_table([], width=width)
    t_all = time.perf_counter()
    progress = _Progress([lab for _, _, lab in jobs], est, workers, width)
    results = run_in_workers(_call, [(fn, a) for fn, a, _ in jobs], workers, order, on_done=progress,
                             on_wait=progress.tick, wait_s=15.0)
    # The full table, grouped: generate, build, check rows of the elements, then the examples.
    el_rows = [r for k in range(len(names)) for r in results[k]]
    rows = [r for prefix in ("generate ", "build ", "check ") for r in el_rows if r.case.startswith(prefix)]
    rows += [r for k in range(len(names), len(jobs)) for r in results[k]]
    with open(out / "results.txt", "w", encoding="utf-8") as fh:
        print_table(rows, fh)
    # The same rows by job, for scripts (the tests read each example's rows from it instead of
    # running the examples a second time).
    by_job = {lab: [dataclasses.asdict(r) for r in results[k]] for k, (_, _, lab) in enumerate(jobs)}
    (out / "results.json").write_text(json.dumps(by_job, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    failed = [r for r in rows if not r.ok]
    if failed:
        print("\nrows outside their tolerance:")
        print_table(failed, width=width)
    print(f"\n{len(rows) - len(failed)} of {len(rows)} rows within tolerance; total {time.perf_counter() - t_all:.1f} s")
    print(f"plots, results.txt and results.json written to {out}" if plots else f"results.txt and results.json written to {out}")
    return 1 if failed else 0


def _call(fn, args: tuple) -> list[Row]:
    return fn(*args)


if __name__ == "__main__":
    sys.exit(main())
