"""The generator pipeline, top to bottom: prototype → transform → derive → optimise → emit."""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from .derive import Derivation, derive
from .emit import RenderedElement, publish, render
from .optimize import optimize
from .transform import ElementSpec, transform


@dataclass
class Generated:
    spec: ElementSpec
    derivation: Derivation
    rendered: RenderedElement
    timings: dict[str, float]


def generate(spec: ElementSpec, source: str, progress: Callable[[str], None] | None = None,
             cse: str = "sympy") -> Generated:
    """Run every stage for one element, in memory (nothing is written)."""
    say = progress or (lambda msg: None)
    t: dict[str, float] = {}
    t0 = time.perf_counter()
    say(f"{spec.name}: transform {spec.prototype.name} (m = {spec.m})")
    element = transform(spec)
    t["transform"] = time.perf_counter() - t0
    say(f"{spec.name}: derive M, Q, K and ∂W/∂u, ∂²W/∂u²")
    d = derive(element)
    t["derive"] = time.perf_counter() - t0 - sum(t.values())
    say(f"{spec.name}: optimise (CSE, {cse})")
    opt = optimize(d, cse)
    t["optimize"] = time.perf_counter() - t0 - sum(t.values())
    say(f"{spec.name}: emit C, header, manifest, formulas")
    r = render(d, opt, source, cse)
    t["emit"] = time.perf_counter() - t0 - sum(t.values())
    return Generated(spec, d, r, t)


def write(gen: Generated, out_root: str | Path) -> Path:
    return publish(gen.rendered, out_root)


_JOBS: list = []  # the parent's (spec, source) list, inherited by forked workers (specs are not pickled)


def _generate_job(k: int, cse: str, progress: Callable[[str], None] | None) -> tuple[RenderedElement, float]:
    spec, src = _JOBS[k]
    t0 = time.perf_counter()
    g = generate(spec, src, progress, cse=cse)
    return g.rendered, time.perf_counter() - t0


def generate_many(jobs: list[tuple[ElementSpec, str]], workers: int | None = None,
                  progress: Callable[[str], None] | None = None, cse: str = "sympy") -> list[tuple[RenderedElement, float]]:
    """(rendered element, seconds) for each (spec, source), in the order given; nothing is written.
    Elements are independent, so several are generated in forked worker processes (default: one per
    core; ``workers=1``: in this process). The files do not depend on the number of workers."""
    import multiprocessing
    import os
    n = min(len(jobs), workers or os.cpu_count() or 1)
    _JOBS[:] = jobs
    if n <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        return [_generate_job(k, cse, progress) for k in range(len(jobs))]
    from concurrent.futures import ProcessPoolExecutor
    # the most expensive first (the plates), so the last job to finish is a short one
    order = sorted(range(len(jobs)), key=lambda k: -jobs[k][0].prototype.n * jobs[k][0].m)
    with ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("fork")) as pool:
        futures = {k: pool.submit(_generate_job, k, cse, progress) for k in order}
        try:
            return [futures[k].result() for k in range(len(jobs))]
        except BaseException:
            for f in futures.values():
                f.cancel()
            raise
