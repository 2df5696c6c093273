"""How ``ancfgen check`` shows its results: one line per check, the element's header, a Markdown
report, and a status line on a terminal that is erased before any output."""
from __future__ import annotations

import math
import shutil

from .check_framework import Check, Subject


def _fmt(v) -> str:
    if v is None:
        return "—"
    v = float(v)
    if not math.isfinite(v):
        return str(v)
    if v == int(v) and abs(v) < 1e6:
        return str(int(v))
    return f"{v:.2e}"


class TerminalStatus:
    """A one-line status on a terminal (stderr), overwritten in place and erased before output."""

    def __init__(self, stream) -> None:
        self.stream = stream
        self.shown = False

    def show(self, msg: str) -> None:
        width = shutil.get_terminal_size((100, 20)).columns - 1
        self.stream.write("\r\033[K" + msg[:width])
        self.stream.flush()
        self.shown = True

    def clear(self) -> None:
        if self.shown:
            self.stream.write("\r\033[K")
            self.stream.flush()
            self.shown = False


def format_line(c: Check) -> str:
    """``STATUS  name  measured  tolerance  (what is measured; details)``."""
    tol = f"{c.relation} {_fmt(c.tolerance)}" if c.tolerance is not None else ""
    notes = "; ".join(x for x in (c.measure, c.detail) if x)
    return f"  {c.status.upper():<4}  {c.name:<68} {_fmt(c.value) if c.value is not None else '':>9}  {tol:<10}  {notes}".rstrip()


def header(s: Subject) -> list[str]:
    pars = ", ".join(f"{p.name} = {v:g}" for p, v in zip(s.deriv.params, s.par)) if s.par is not None else ""
    lines = [f"{s.name}: {s.element.ndof} DOF (prototype {s.proto.name}, {s.proto.n} FEM DOF, m = {s.m}) at {s.folder}",
             f"  definition: {s.definition}"]
    if pars:
        lines.append(f"  parameters: {pars}")
    lines += [f"  note: {n}" for n in s.notes]
    return lines


def markdown(reports: list[tuple[Subject, list[Check]]], seed: int) -> str:
    out = ["# ancfgen check report", "", f"Seed {seed}. One row per invariant; only FAIL fails.", ""]
    for s, checks in reports:
        ok = all(c.passed for c in checks)
        out += [f"## {s.name} — {'all checks pass' if ok else 'FAILED'}", ""]
        out += [f"- {ln.strip()}" for ln in header(s)]
        out += ["", "| check | result | measured | tolerance | details |", "|---|---|---|---|---|"]
        for c in checks:
            meas = f"{c.measure} = {_fmt(c.value)}" if c.value is not None else ""
            tol = f"{c.relation} {_fmt(c.tolerance)}" if c.tolerance is not None else ""
            cells = [c.name, c.status.upper(), meas, tol, c.detail]
            out.append("| " + " | ".join(x.replace("|", "\\|") for x in cells) + " |")
        out.append("")
    return "\n".join(out)
