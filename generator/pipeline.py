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
