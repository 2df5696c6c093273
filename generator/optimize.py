"""Stage 4 — expression optimisation: common subexpressions, deterministic names, op counts.

sympy's ``cse(order='none')`` keeps the order of first appearance, so temporaries are named and
numbered identically on every run (no dependence on PYTHONHASHSEED). symengine's CSE is an
optional faster backend (``ancfgen generate --cse symengine``); its temporaries are renamed the same way. Small integer powers are
expanded into products by the C printer, not here, so the CSE sees x² as one node.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .derive import Assign, Derivation, Guard


@dataclass
class OptimizedAssign:
    temps: list[tuple[sp.Symbol, sp.Expr]]
    outputs: list[tuple[str, sp.Expr]]
    ops_before: int
    ops_after: int


def ops(exprs) -> int:
    """Arithmetic operations as sympy counts them (one per +, −, ×, ÷, function call, power)."""
    return int(sum(sp.count_ops(e) for e in exprs))


BACKENDS = ("sympy", "symengine")


def _cse_symengine(exprs: list, prefix: str):
    """symengine's CSE (much faster on large blocks), renamed to ``{prefix}k`` and returned as sympy."""
    try:
        import symengine as se
    except ImportError as exc:
        raise RuntimeError("the symengine CSE backend needs symengine: pip install 'ancfgen[fast]'") from exc
    repl, red = se.cse([se.sympify(e) for e in exprs])
    # symengine drops sympy's assumptions (EA positive, …): map the symbols back by name
    rename: dict = {sp.Symbol(s.name): s for e in exprs for s in sp.sympify(e).free_symbols}
    temps = []
    for k, (sym, e) in enumerate(repl):
        new = sp.Symbol(f"{prefix}{k}")
        temps.append((new, sp.sympify(e).xreplace(rename)))
        rename[sp.sympify(sym)] = new
    return temps, [sp.sympify(e).xreplace(rename) for e in red]


def optimize_assign(block: Assign, prefix: str, backend: str = "sympy") -> OptimizedAssign:
    """CSE of one straight-line block; temporaries are ``{prefix}0, {prefix}1, …``."""
    if backend == "symengine":
        temps, reduced = _cse_symengine(block.exprs, prefix)
    elif backend == "sympy":
        temps, reduced = sp.cse(block.exprs, symbols=sp.numbered_symbols(prefix), order="none")
    else:
        raise ValueError(f"CSE backend {backend!r}: use one of {BACKENDS}")
    return OptimizedAssign(temps, list(zip(block.targets, reduced)), ops(block.exprs),
                           ops([e for _, e in temps] + list(reduced)))


def optimize_blocks(blocks: list, prefix: str, backend: str = "sympy") -> list:
    out = []
    for k, b in enumerate(blocks):
        out.append(optimize_assign(b, f"{prefix}{chr(ord('a') + k)}", backend) if isinstance(b, Assign) else b)
    return out


@dataclass
class OptimizedTerm:
    name: str
    kernels: dict[str, list]  # kernel kind → [OptimizedAssign | Guard]

    def ops(self, kind: str) -> tuple[int, int]:
        blocks = [b for b in self.kernels[kind] if isinstance(b, OptimizedAssign)]
        return sum(b.ops_before for b in blocks), sum(b.ops_after for b in blocks)


def optimize(deriv: Derivation, backend: str = "sympy") -> list[OptimizedTerm]:
    """CSE of every kernel block. 'sympy' (default) is what the shipped generated/ files are made
    with; 'symengine' is faster for large energies (output differs textually, not numerically)."""
    # The stress kernel evaluates the point tables, the measures and the stresses in nested scopes of one
    # function: their temporaries get their own prefixes (tp…, ts…) so that no scope shadows another's.
    prefix = {"point": "tp", "stress": "ts", "damping": "td", "damping_jacobian": "td"}
    return [OptimizedTerm(t.term.name, {kind: optimize_blocks(bl, prefix.get(kind, "t"), backend)
                                        for kind, bl in t.blocks.items()})
            for t in deriv.terms]


__all__ = ["OptimizedAssign", "OptimizedTerm", "Guard", "optimize", "ops"]
