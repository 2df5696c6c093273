"""The Python engine: the solvers' primitives in numpy and scipy, readable and always available.

f(q) and K(q) come from the generated kernels, one call per element set (runtime/system/
assembly.py); the iteration matrix A = c_f K + c_m M is factorised by the pattern's band LDLᵀ/LU,
CHOLMOD or SuperLU (runtime/linalg/linsolve.py), which names the free coordinates of a singular
matrix. The loops that use these primitives are the solvers' (runtime/solvers/).
"""
from __future__ import annotations

import numpy as np

from ..system import damping
from .base import SerialEngine


class PythonEngine(SerialEngine):
    name = "python"
    title = "Python"
    features = frozenset({"static", "dynamic", "eigen", "refresh:reference", "multipliers", "damping"})

    @classmethod
    def make(cls, system) -> "PythonEngine":
        if getattr(system, "multibody", None) is not None:
            from .multipliers import MultiplierEngine  # rigid bodies, joints: unknowns [x; λ]
            return MultiplierEngine(system)
        return cls(system)

    def __init__(self, system):
        super().__init__(system)
        self._A = None
        self._fact = None

    def forces(self, x, tangent: bool, c_f: float = 1.0, c_m: float = 0.0, v=None, c_v: float = 0.0):
        """f(q), and with velocities ``v`` (free coordinates) also the damping force D(q, v)
        (runtime/system/damping.py); the iteration matrix then takes c_f (∂D/∂q + c_v ∂D/∂v)."""
        s = self.system
        q = self.full(x)
        damp = damping.of(s) if v is not None else None
        if not tangent:
            f = s.internal_force(q)
            if damp is not None:
                f += damp.force(q, self.full(v, False))
            return f[s.free]
        f, Kdata = s.force_and_tangent_data(q)
        if damp is not None:
            D, Dq, Dv = damp.force_and_jacobians(q, self.full(v, False))
            f += D
            Kdata = Kdata + Dq + c_v * Dv
        self._symmetric = damp is None or damp.symmetric
        data = Kdata if c_f == 1.0 else Kdata * c_f
        if c_m != 0.0:
            data += c_m * s.M_data
        self._A = data
        return f[s.free]

    def factorise(self) -> None:
        self._fact = None
        # SingularModelError names the coordinates; a Kelvin–Voigt ∂D/∂q is not symmetric (no CHOLMOD)
        self._fact = self.system.pattern.factor(self._A, getattr(self, "_symmetric", True))

    def solve(self, b):
        return self._fact.solve(b)
