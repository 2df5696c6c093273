"""Why integrate(engine="petsc") does not use PETSc's TS alpha2 (it runs the
runtime's own generalized-α loop, runtime/solvers/dynamic.py, on PETSc's vectors and KSP).

    python benchmarks/petsc_alpha2_check.py

One degree of freedom, m a + k x + c k x³ = F from x0 = 0.1 at rest, four steps of h = 50 ms with
ρ∞ = 0.6, integrated (1) by the runtime's scheme written out here (Chung–Hulbert's force-
interpolated balance, consistent a0 = (F − f(x0))/m, Newton to round-off) and (2) by TS alpha2 with
``-ts_alpha_radius 0.6`` and a tight SNES. It prints the parameters of both conventions (PETSc's
α_m^P = (2 − ρ∞)/(1 + ρ∞), α_f^P = 1/(1 + ρ∞) are 1 − α_m and 1 − α_f of Chung–Hulbert: the same
scheme written for the new state) and the states: with c = 0 (linear) the difference is alpha2's
start-up acceleration (two backward-Euler half steps and a backward difference, TSAlpha_Restart);
with c = 1 (nonlinear) the state interpolation f(x_n + α_f^P Δx) adds to it.
"""
from __future__ import annotations

import sys

import petsc4py

petsc4py.init(sys.argv)
from petsc4py import PETSc  # noqa: E402

from ancfgen.runtime.schemes import generalized_alpha  # noqa: E402

m, k, F, h, rho, steps = 2.0, 50.0, 3.0, 0.05, 0.6, 4


def alpha2_start(f, K, x0: float, v0: float) -> float:
    """a0 as TSAlpha_Restart estimates it: two backward-Euler half steps (α_m = α_f = γ = 1,
    β = ½, so a = 2(x − x_n − dt v_n)/dt², v = v_n + dt a) and a0 = (−3v0 + 4v1 − v2)/dt."""
    dt, x, v, vs = h / 2, x0, v0, [v0]
    for _ in range(2):
        xn, vn, xk = x, v, x
        for _ in range(50):
            ak = 2 * (xk - xn - dt * vn) / dt**2
            xk -= (m * ak + f(xk) - F) / (2 * m / dt**2 + K(xk))
        v, x = vn + dt * 2 * (xk - xn - dt * vn) / dt**2, xk
        vs.append(v)
    return (-3 * vs[0] + 4 * vs[1] - vs[2]) / dt


def runs(c: float, start: str = "consistent") -> tuple[list[float], list[float]]:
    f = lambda x: k * x + c * k * x**3  # noqa: E731
    K = lambda x: k + 3 * c * k * x**2  # noqa: E731
    am, af, g, b = generalized_alpha(rho)
    x, v = 0.1, 0.0
    a = (F - f(x)) / m if start == "consistent" else alpha2_start(f, K, x, v)
    ours = []
    for _ in range(steps):
        xn, vn, an, xk = x, v, a, x
        for _ in range(50):
            ak = (xk - xn - h * vn) / (b * h * h) - (0.5 - b) / b * an
            R = m * ((1 - am) * ak + am * an) + (1 - af) * f(xk) + af * f(xn) - F
            xk -= R / ((1 - am) / (b * h * h) * m + (1 - af) * K(xk))
        a = (xk - xn - h * vn) / (b * h * h) - (0.5 - b) / b * an
        v, x = vn + h * ((1 - g) * an + g * a), xk
        ours.append(x)
    ts = PETSc.TS().create(comm=PETSc.COMM_SELF)
    ts.setType("alpha2")
    X = PETSc.Vec().createSeq(1)
    V = X.duplicate()
    X.set(0.1)
    V.set(0.0)

    def fun(ts, t, U, Ud, Udd, R):
        R[0] = m * Udd[0] + f(U[0]) - F
        R.assemble()

    def jac(ts, t, U, Ud, Udd, sv, sa, J, P):
        P[0, 0] = K(U[0]) + sa * m
        P.assemble()

    A = PETSc.Mat().createDense((1, 1), comm=PETSc.COMM_SELF)
    A.setUp()
    ts.setI2Function(fun, X.duplicate())
    ts.setI2Jacobian(jac, A, A)
    PETSc.Options().setValue("ts_alpha_radius", rho)
    ts.setTimeStep(h)
    ts.setMaxSteps(steps)
    ts.setExactFinalTime(PETSc.TS.ExactFinalTime.MATCHSTEP)
    ts.setFromOptions()
    ts.getSNES().setTolerances(rtol=1e-14, atol=1e-14)
    xs: list[float] = []
    ts.setMonitor(lambda ts, i, t, U: xs.append(float(U[0])))
    ts.setSolution2(X, V)
    ts.solve(X)
    return ours, xs[1:]


def main() -> None:
    am, af, g, b = generalized_alpha(rho)
    print(f"rho_inf = {rho}: Chung–Hulbert alpha_m = {am:.6f}, alpha_f = {af:.6f}, gamma = {g:.6f}, beta = {b:.6f}")
    print(f"  PETSc's for the same radius: alpha_m = (2 - rho)/(1 + rho) = {(2 - rho) / (1 + rho):.6f} "
          f"(1 - alpha_m = {1 - am:.6f}), alpha_f = 1/(1 + rho) = {1 / (1 + rho):.6f} (1 - alpha_f = {1 - af:.6f})")
    print("x_n: the runtime's scheme (consistent a0), TS alpha2, and the runtime's scheme started from alpha2's a0")
    print(f"{'case':<10} {'step':>4} {'runtime':>14} {'TS alpha2':>14} {'rel. diff':>10} {'runtime, a0 of alpha2':>22}"
          f" {'rel. diff to alpha2':>20}")
    for c, name in ((0.0, "linear"), (1.0, "nonlinear")):
        ours, ts = runs(c)
        same_start, _ = runs(c, "alpha2")
        for i, (a, t, a2) in enumerate(zip(ours, ts, same_start), 1):
            print(f"{name:<10} {i:>4} {a:>14.10f} {t:>14.10f} {abs(t - a) / abs(a):>10.2e} {a2:>22.10f}"
                  f" {abs(t - a2) / abs(t):>20.2e}")
    print("linear: alpha2 is the runtime's scheme started from another a0 (the last column at round-off);")
    print("nonlinear: the state interpolation differs as well (the last column is not).")


if __name__ == "__main__":
    main()
