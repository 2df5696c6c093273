"""Stage 4 — expression optimisation: common subexpressions, deterministic names, op counts.

sympy's ``cse(order='none')`` keeps the order of first appearance, so temporaries are named and
numbered identically on every run (no dependence on PYTHONHASHSEED). Small integer powers are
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


def optimize_assign(block: Assign, prefix: str) -> OptimizedAssign:
    """CSE of one straight-line block; temporaries are ``{prefix}0, {prefix}1, …``."""
    temps, reduced = sp.cse(block.exprs, symbols=sp.numbered_symbols(prefix), order="none")
    return OptimizedAssign(temps, list(zip(block.targets, reduced)), ops(block.exprs),
                           ops([e for _, e in temps] + list(reduced)))


def optimize_blocks(blocks: list, prefix: str) -> list:
    out = []
    for k, b in enumerate(blocks):
        out.append(optimize_assign(b, f"{prefix}{chr(ord('a') + k)}") if isinstance(b, Assign) else b)
    return out


@dataclass
class OptimizedTerm:
    name: str
    kernels: dict[str, list]  # kernel kind → [OptimizedAssign | Guard]

    def ops(self, kind: str) -> tuple[int, int]:
        blocks = [b for b in self.kernels[kind] if isinstance(b, OptimizedAssign)]
        return sum(b.ops_before for b in blocks), sum(b.ops_after for b in blocks)


def optimize(deriv: Derivation) -> list[OptimizedTerm]:
    return [OptimizedTerm(t.term.name, {kind: optimize_blocks(bl, "t") for kind, bl in t.blocks.items()})
            for t in deriv.terms]


__all__ = ["OptimizedAssign", "OptimizedTerm", "Guard", "optimize", "ops"]
