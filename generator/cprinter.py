"""The C99 printer used for generated kernels.

Doubles print as the shortest round-trip literal (``repr(float)``), rationals fold to doubles,
π prints as a literal (strict C99 has no M_PI), small integer powers become products and
half-integer powers use sqrt, because ``pow(x, 2)`` stays a library call at low optimisation.
"""
from __future__ import annotations

import sympy as sp
from sympy.printing.c import C99CodePrinter


def c_double(value) -> str:
    """Shortest literal that reads back as the same double."""
    s = repr(float(value))
    if s in ("inf", "-inf", "nan"):
        raise ValueError(f"non-finite constant {value} in generated code")
    return s if any(ch in s for ch in ".e") else s + ".0"


class KernelPrinter(C99CodePrinter):
    def _print_Float(self, expr):
        return c_double(expr)

    def _print_Rational(self, expr):
        return c_double(expr.p / expr.q)

    def _print_Integer(self, expr):
        return c_double(int(expr))

    def _print_Pi(self, expr):
        return c_double(sp.pi.evalf(20))

    def _print_Pow(self, expr):
        base, exp = expr.base, expr.exp
        b = self.parenthesize(base, sp.printing.precedence.PRECEDENCE["Mul"])
        if exp.is_Integer:
            n = int(exp)
            if n == 0:
                return "1.0"
            if 1 <= abs(n) <= 4:
                prod = "*".join([b] * abs(n))
                # Parenthesised: the Mul printer places a power as one factor, also after '/'.
                return (f"({prod})" if n > 1 else prod) if n > 0 else f"1.0/({prod})"
            return f"pow({self._print(base)}, {c_double(n)})"
        if exp.is_Rational and exp.q == 2:
            n = int(exp.p)
            root = f"sqrt({self._print(base)})"
            k = (abs(n) - 1) // 2
            prod = "*".join([b] * k + [root])
            return (f"({prod})" if k else prod) if n > 0 else f"1.0/({prod})"
        return f"pow({self._print(base)}, {self._print(exp)})"


_printer = KernelPrinter()


def ccode(expr: sp.Expr) -> str:
    return _printer.doprint(expr)
