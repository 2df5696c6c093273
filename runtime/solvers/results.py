"""Result types of the solvers: plain data, made by the solver loops (runtime/solvers/)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Iteration:
    load_factor: float
    iteration: int
    increment: float  # ‖Δq‖ / (atol + rtol‖q‖): ≤ 1 means converged
    residual: float  # ‖R‖ before the update


@dataclass
class StaticResult:
    q: np.ndarray  # all coordinates
    load_factor: float
    converged: bool
    steps: list[float] = field(default_factory=list)  # converged load factors
    history: list[Iteration] = field(default_factory=list)
    multipliers: np.ndarray | None = None  # λ of the converged state (models with joints)

    @property
    def iterations(self) -> int:
        return len(self.history)

    def __repr__(self) -> str:  # a summary, not the coordinate vector (Jupyter, the REPL)
        last = self.history[-1] if self.history else None
        tail = f", last increment {last.increment:.2g} (≤ 1: converged), residual {last.residual:.2g}" if last else ""
        return (f"<StaticResult {'converged' if self.converged else 'NOT converged'} at load factor "
                f"{self.load_factor:g}: {len(self.steps)} load step(s), {self.iterations} Newton iterations, "
                f"{self.q.size} coordinates{tail}>")

    def plot(self, system, path=None, **kw):
        """The deformed state: beam centre lines (``plot.deformed_shapes``) or a plate surface
        (``plot.plate_surface``); a matplotlib figure when ``path`` is None, else the file written."""
        from ..output import plot
        return plot.static_result(system, self, path, **kw)


@dataclass
class State:
    t: float
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray


@dataclass
class DynamicResult:
    """A time integration's saved states. Every load of a Model is dead (constant), hence
    conservative: ``total_energy`` = kinetic + strain + the potential of gravity + that of the other
    dead loads is what the scheme conserves (to its accuracy; generalized-α with ρ∞ < 1 dissipates),
    and the summary, ``plot()`` and the EnergyBalanceWarning all use that one balance,
    ``energy_balance()``. ``work``: the work done by non-conservative forces since t = 0 (None: there
    are none), which the balance subtracts."""
    t: np.ndarray
    outputs: np.ndarray  # (n_saved, n_outputs): the requested coordinates
    output_labels: list[str]
    kinetic: np.ndarray
    strain: np.ndarray
    gravity: np.ndarray  # potential of gravity, −q·Q_g
    final: State
    steps: int
    newton_iterations: int
    factorizations: int
    step_reductions: int
    wall_time: float
    loads: np.ndarray | None = None  # potential of the other dead loads, −q·(F_ext − Q_g); None: zero
    work: np.ndarray | None = None  # work of non-conservative forces since t = 0; None: there are none

    @property
    def load_potential(self) -> np.ndarray:
        """The potential of every dead load (gravity included), −q·F_ext."""
        return self.gravity + (self.loads if self.loads is not None else 0.0)
    multibody: "MultibodyOutput | None" = None  # joint reactions, rigid bodies (models with joints)

    @property
    def total_energy(self) -> np.ndarray:
        """Kinetic + strain + the potential of every dead load."""
        return self.kinetic + self.strain + self.load_potential

    def energy_balance(self) -> np.ndarray:
        """E(t) − E(0) − W_nc(t): zero for an exact solution (E = ``total_energy``, W_nc = ``work``)."""
        E = self.total_energy
        if not E.size:
            return E
        return E - E[0] - (self.work if self.work is not None else 0.0)

    def energy_drift(self) -> float:
        """max |E(t) − E(0) − W_nc(t)| over the run (``energy_balance``)."""
        b = self.energy_balance()
        return float(np.max(np.abs(b))) if b.size else 0.0

    def energy_scale(self) -> float:
        """The run's largest energy (kinetic, strain, a potential or the work): what a drift is relative to."""
        parts = [self.kinetic, self.strain, self.gravity] + [a for a in (self.loads, self.work) if a is not None]
        return max((float(np.max(np.abs(a))) for a in parts if a.size), default=0.0)

    def __repr__(self) -> str:  # a summary, not the arrays (Jupyter, the REPL)
        span = f"t = {self.t[0]:g} … {self.t[-1]:g} s, {self.t.size} saved states" if self.t.size else "no saved states"
        outs = f"; outputs {', '.join(self.output_labels[:4])}{' …' if len(self.output_labels) > 4 else ''}" \
            if self.output_labels else ""
        drift = ""
        if self.t.size:
            scale = self.energy_scale()
            rel = f" ({100 * self.energy_drift() / scale:.2g} % of the largest energy {scale:.3g} J)" if scale > 0 else ""
            drift = f"; energy drift {self.energy_drift():.3g} J{rel}"
        return (f"<DynamicResult {span}: {self.steps} steps, {self.newton_iterations} Newton iterations, "
                f"{self.factorizations} factorizations, {self.step_reductions} step reductions{outs}{drift}; "
                f"{self.wall_time:.2f} s>")

    def plot(self, path=None, title: str = "", outputs=None):
        """The requested outputs and the energies against time (``plot.dynamic_result``); a
        matplotlib figure when ``path`` is None, else the file written. ``outputs``: which outputs
        to draw (indices into ``output_labels``, or labels); default the first
        ``plot.MAX_CURVES``, and the title says how many were left out."""
        from ..output import plot
        return plot.dynamic_result(self, path, title, outputs=outputs)


class MultibodyOutput:
    """What a run of a model with joints records per saved step: the multipliers λ (the joint
    reactions, in the units of each constraint equation's conjugate: N for point equations, N m for
    the unit-direction ones), all coordinates (rigid-body positions and frames) and the largest
    position-level violation max |Φ| after a converged step."""

    def __init__(self, system, lam: np.ndarray, q: np.ndarray, violation: float, t: np.ndarray | None = None,
                 power: np.ndarray | None = None):
        self.labels: list[str] = list(system.multibody.labels)
        self.multipliers = lam  # (n_saved, n_equations)
        self.q = q  # (n_saved, n)
        self.violation = violation
        self._system = system
        # the work of the drivers and the loads in time since t = 0 (trapezoidal rule over the saved
        # steps: exact to O(h²) with save_every = 1)
        self.power = np.zeros(lam.shape[0]) if power is None else power
        tt = np.zeros(lam.shape[0]) if t is None else t
        self.work = np.concatenate([[0.0], np.cumsum(0.5 * (self.power[1:] + self.power[:-1]) * np.diff(tt))]) \
            if tt.size else np.zeros(0)

    def reaction(self, joint) -> np.ndarray:
        """(n_saved, k) multipliers of one joint (its ConstraintInstance or name)."""
        name = getattr(joint, "name", joint)
        cols = [i for i, lab in enumerate(self.labels) if lab.split(": ", 1)[0] == name]
        if not cols:
            from ..errors import ModelError
            raise ModelError(f"no joint named {name!r}; the joints are "
                             f"{sorted({lab.split(': ', 1)[0] for lab in self.labels})}")
        return self.multipliers[:, cols]

    def body_position(self, body) -> np.ndarray:
        """(n_saved, m) centre of mass of a rigid body."""
        idx = self._system.multibody.body_coordinates(body)
        return self.q[:, idx[0]]

    def body_frame(self, body) -> np.ndarray:
        """(n_saved, m, m) body axes (columns) of a rigid body."""
        idx = self._system.multibody.body_coordinates(body)
        return np.stack([self.q[:, idx[1 + i]] for i in range(idx.shape[0] - 1)], axis=-1)

    def body_angle(self, body) -> np.ndarray:
        """(n_saved,) rotation angle of a planar rigid body (unwrapped, radians)."""
        F = self.body_frame(body)
        return np.unwrap(np.arctan2(F[:, 1, 0], F[:, 0, 0]))

    def slide_coordinate(self, joint) -> np.ndarray:
        """(n_saved,) arc coordinate s of a sliding joint (``slide_along``'s ConstraintInstance)."""
        if getattr(joint, "slide", None) is None:
            from ..errors import ModelError
            raise ModelError(f"{getattr(joint, 'name', joint)!r} is not a sliding joint (ancfgen.slide_along)")
        return self.q[:, self._system.slot_of[(joint.slide.node, "r", 0)]]

    def joint_names(self) -> list[str]:
        """The joints, in the order of their multipliers."""
        return list(dict.fromkeys(lab.split(": ", 1)[0] for lab in self.labels))

    def plot_reactions(self, t: np.ndarray, path=None, joints=None):
        """The multipliers of each joint (or of the ``joints`` given) against time
        (``plot.reactions``); a matplotlib figure when ``path`` is None, else the file written."""
        from ..output import plot
        names = self.joint_names() if joints is None else [getattr(j, "name", j) for j in joints]
        series = {n: {self.labels[c].split(": ", 1)[1]: self.reaction(n)[:, k]
                      for k, c in enumerate(i for i, lab in enumerate(self.labels) if lab.split(": ", 1)[0] == n)}
                  for n in names if not n.endswith(" frame")}  # the rigid frames' multipliers say little
        return plot.reactions(t, series, path)

    def __repr__(self) -> str:
        return (f"<MultibodyOutput {self.multipliers.shape[0]} saved steps, {len(self.labels)} constraint equations, "
                f"max |Φ| = {self.violation:.2g}>")
