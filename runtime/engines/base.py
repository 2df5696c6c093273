"""What a solver asks of an engine, and which engine runs a request.

The loops — load stepping, Newton (full and modified), the generalized-α step with its predictor
and step reduction, recording — are written once, in runtime/solvers/. An engine gives them
primitives on the free coordinates x (q = [x; fixed values]):

- ``forces(x, tangent, c_f, c_m)``: f(q) on the free coordinates; with ``tangent`` also the
  iteration matrix A = c_f K(q) + c_m M, kept for ``factorise``;
- ``factorise()``: the factors of A (SingularModelError when A is singular, NonFiniteMatrix when
  it holds NaN/inf); ``solve(b)``: A⁻¹ b with the last factors;
- ``mass_times(x)``, ``solve_mass(b)``, ``strain_energy(x)``, ``gravity_potential(x)``;
- vectors: ``vector(q)`` (the free part of an all-coordinate array), ``full(x)`` (back, on every
  rank), ``values(x, idx)``, ``norm``, ``dot``. Vectors are the engine's own — numpy arrays on the
  serial engines, PETSc Vecs on the distributed one — and the loops combine them with +, − and
  products by scalars only.

Each engine declares what it supports (``features``) so that ``engine='auto'`` skips one that
lacks a feature and naming one that lacks it raises a clear error. An engine may also run a whole
loop in its own code (``fast_paths``: the native engine's C loops); tests prove that such a
fast path takes the same iterations as the shared loop over the same engine's primitives.

An engine's state (factors, buffers, PETSc objects) lives in the engine object, which the system
keeps in ``system.engines`` (one per engine name, rebuilt when the system's arrays are replaced).
"""
from __future__ import annotations

import contextlib
import importlib
from typing import ClassVar, Iterator

import numpy as np

from ..errors import SettingsError

# name → "module:class", imported on first use (the PETSc engine needs petsc4py)
ENGINES = {
    "python": "ancfgen.runtime.engines.python:PythonEngine",
    "native": "ancfgen.runtime.engines.native.engine:NativeEngine",
    "petsc": "ancfgen.runtime.engines.petsc.engine:PetscEngine",
}
AUTO_ORDER = ("native", "python")  # what 'auto' tries; PETSc runs only when asked (under mpiexec)

class NonFiniteMatrix(ArithmeticError):
    """The iteration matrix holds NaN or inf (a diverging iterate): the Newton iteration fails."""


class Engine:
    """The primitives of one engine on one system (see the module docstring)."""

    name: ClassVar[str] = ""
    title: ClassVar[str] = ""  # for messages: "the Python engine"
    # what it solves ('static', 'dynamic', 'eigen') and the time loop's modified-Newton refresh
    # rules it has ('refresh:reference' is the shared loop's; the others exist in a C loop only)
    features: ClassVar[frozenset[str]] = frozenset()
    fast_paths: ClassVar[frozenset[str]] = frozenset()  # whole loops run in the engine's own code
    use_fast_paths: bool = True  # False: the shared loops run on this engine's primitives (tests, benchmarks)

    def __init__(self, system):
        self.system = system
        # what the kept factors were made for: ('static',), ('step', h) or None (no factors kept);
        # the solvers' refresh rules read and set it
        self.factors_for: tuple | None = None

    # ------------------------------------------------------------------ selection
    @classmethod
    def make(cls, system) -> "Engine":
        """The engine object for ``system`` (a subclass may return a variant, e.g. with multipliers)."""
        return cls(system)

    @classmethod
    def usable(cls, system, explicit: bool) -> bool:
        """Whether this engine can run ``system``; with ``explicit`` (the user named it), raise an
        error saying why not (False then means: nothing for it to do, the Python engine runs it)."""
        return True

    def matches(self, system) -> bool:
        """Whether this engine object still fits ``system`` (its arrays may have been replaced)."""
        return self.system is system

    @contextlib.contextmanager
    def lease(self) -> Iterator["Engine"]:
        """The engine for one solve (the native engine hands a private copy to a second thread)."""
        yield self

    # ------------------------------------------------------------------ vectors (numpy by default)
    def vector(self, q: np.ndarray):
        return np.array(q[self.system.free], dtype=float)

    def full(self, x, fixed: bool = True) -> np.ndarray:
        """All coordinates from the free ones: the prescribed values on the fixed coordinates
        (``fixed``), or zeros there (velocities, accelerations)."""
        s = self.system
        return s.full(x, None if fixed else np.zeros(s.fixed_idx.size))

    def values(self, x, idx: list[int]) -> np.ndarray:
        return self.full(x)[idx]

    def norm(self, x) -> float:
        return float(np.linalg.norm(x))

    def dot(self, x, y) -> float:
        return float(x @ y)

    # ------------------------------------------------------------------ operators
    def external(self):
        """F_ext on the free coordinates."""
        return self.system.F_ext[self.system.free]

    def forces(self, x, tangent: bool, c_f: float = 1.0, c_m: float = 0.0):
        raise NotImplementedError

    def factorise(self) -> None:
        raise NotImplementedError

    def solve(self, b):
        raise NotImplementedError

    def mass_times(self, x):
        raise NotImplementedError

    def solve_mass(self, b):
        raise NotImplementedError

    def kinetic_energy(self, v) -> float:
        """½ vᵀ M v."""
        return 0.5 * self.dot(v, self.mass_times(v))

    def strain_energy(self, x) -> float:
        return self.system.strain_energy(self.full(x))

    def gravity_potential(self, x) -> float:
        """−q·Q_g over all coordinates (the fixed ones included)."""
        return -float(self.full(x) @ self.system.Q_gravity)

    # ------------------------------------------------------------------ time (multibody)
    loads_vary: ClassVar[bool] = False  # True: external() changes with at_time (loads in time)

    def at_time(self, t: float, load_factor: float = 1.0) -> None:
        """Evaluate what depends on time (drivers, load amplitudes) at t: once per step. A static
        load step also gives its load factor, which scales the loads that ``external`` cannot hold
        (those that depend on q: torques on rigid bodies) as it scales the others."""

    def start(self, x, vx, F):
        """(x, a) at the start of a time integration: the consistent accelerations M a = F − f(q)
        (an engine with multipliers also sets λ_0 in x)."""
        return x, self.solve_mass(F - self.forces(x, False))

    def static_start(self, x, lamF):
        """The start of a static Newton solve from x (an engine with multipliers estimates λ)."""
        return x

    def multipliers(self, x) -> np.ndarray | None:
        """The Lagrange multipliers in x (None: the engine has none)."""
        return None

    def on_root(self) -> bool:
        """Whether this process writes files and progress (rank 0; always on a serial engine)."""
        return True


class SerialEngine(Engine):
    """The numpy side shared by the Python and the native engine: M on the free coordinates."""

    _Mf = None
    _Mlu = None

    @property
    def Mf(self):
        """M on the free coordinates (scipy sparse), built on first use."""
        if self._Mf is None:
            self._Mf = self.system.reduce(self.system.M)
        return self._Mf

    def mass_times(self, x):
        return self.Mf @ x

    def solve_mass(self, b):
        if self._Mlu is None:
            from scipy.sparse.linalg import splu
            self._Mlu = splu(self.Mf.tocsc())
        return self._Mlu.solve(b)


def engine_class(name: str) -> type[Engine]:
    if name not in ENGINES:
        raise SettingsError(f"engine {name!r}: use 'auto', {', '.join(map(repr, ENGINES))}")
    mod, _, cls = ENGINES[name].partition(":")
    return getattr(importlib.import_module(mod), cls)


def select(system, engine: str, needs: set[str]) -> Engine:
    """The engine that runs a request needing ``needs`` (features): the one named, or for 'auto'
    the first of AUTO_ORDER that has the features and can run the system."""
    if not isinstance(engine, str):
        raise SettingsError(f"engine {engine!r}: use 'auto', {', '.join(map(repr, ENGINES))}")
    if getattr(system, "n_multipliers", 0) or getattr(system, "multibody", None) is not None:
        needs = set(needs) | {"multipliers"}  # rigid bodies, joints, drivers or loads in time
    names = AUTO_ORDER if engine == "auto" else (engine,)
    for name in names:
        cls = engine_class(name)
        missing = sorted(needs - cls.features)
        if missing:
            if engine != "auto":
                raise SettingsError(_lacks(cls, missing, needs))
            continue
        if cls.usable(system, explicit=engine != "auto"):
            return instance(system, cls)
        if engine != "auto":  # usable() raises where it cannot; False: nothing to solve (no free coordinates)
            return instance(system, engine_class("python"))
    raise SettingsError(f"no engine can do this ({', '.join(sorted(needs))}): {_who_has(needs)}")


def _lacks(cls: type[Engine], missing: list[str], needs: set[str]) -> str:
    rules = [f.split(":", 1)[1] for f in missing if f.startswith("refresh:")]
    if rules:
        has = [f"'{f.split(':', 1)[1]}'" for f in sorted(cls.features) if f.startswith("refresh:")]
        return (f"refresh {rules[0]!r}: the {cls.title} engine has only the {' and '.join(has)} policy; "
                f"{_who_has(needs)}")
    return f"engine {cls.name!r} cannot do this: it has no {', '.join(missing)}; {_who_has(needs)}"


def _who_has(needs: set[str]) -> str:
    have = [n for n in ENGINES if needs <= engine_class(n).features]
    return f"engines with it: {', '.join(map(repr, have))}" if have else "no engine has it"


def instance(system, cls: type[Engine]) -> Engine:
    """The system's engine object of class ``cls`` (made once, remade when it no longer fits)."""
    eng = system.engines.get(cls.name)
    if eng is None or not eng.matches(system):
        eng = system.engines[cls.name] = cls.make(system)
    return eng
