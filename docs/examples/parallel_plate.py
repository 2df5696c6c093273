"""A clamped square plate on PETSc over MPI: statics, eigenfrequencies and dynamics (docs/parallel.md).

    mpiexec -n 2 python docs/examples/parallel_plate.py [n]

Every rank runs this same script: it builds the same Model, each solver distributes the work over
the ranks (``engine="petsc"``), and every rank gets the same results; only rank 0 prints.
"""
import sys

from mpi4py import MPI

from ancfgen import Model, ModelError, add_plate_rectangle, clamp_edge, integrate, natural_frequencies, solve_static

n = int(sys.argv[1]) if len(sys.argv) > 1 else 16
a, E, nu, h, rho, g = 1.0, 2.1e11, 0.3, 0.01, 7850.0, 9.81
rank = MPI.COMM_WORLD.Get_rank()


def plate(edges):
    m = Model(3)
    mesh = add_plate_rectangle(m, "bfs_plate", n, n, a, a, E=E, nu=nu, h=h, rhoh=rho * h)
    for e in edges:
        clamp_edge(m, mesh, e)
    m.add_gravity((0.0, 0.0, -g))
    return m.build(), mesh


# Statics: the plate clamped on all edges, under its weight
s, mesh = plate(("left", "right", "bottom", "top"))
r = solve_static(s, engine="petsc")
iz = s.index(mesh.node_at(0.5, 0.5), "r", 2)
w = r.q[iz] - s.q0[iz]
D = E * h**3 / (12 * (1 - nu**2))
w_kirchhoff = -0.00126532 * rho * h * g * a**4 / D  # Timoshenko & Woinowsky-Krieger, Table 35
if rank == 0:
    print(f"{MPI.COMM_WORLD.Get_size()} rank(s), {s.free.size} free coordinates")
    print(f"centre deflection {w:.6e} m (Kirchhoff series {w_kirchhoff:.6e} m)")

# Eigenfrequencies (SLEPc): the clamped plate's lowest four
try:
    modes = natural_frequencies(s, 4, engine="petsc")
    f11 = 35.985 / (2 * 3.141592653589793) * (D / (rho * h)) ** 0.5 / a**2  # λ² = 35.985 (Leissa)
    if rank == 0:
        print("frequencies", ", ".join(f"{f:.3f}" for f in modes.frequencies_hz), f"Hz (Leissa f11 {f11:.3f} Hz)")
except ModelError as exc:  # slepc4py not installed: the message says what to install
    if rank == 0:
        print("no eigenfrequencies:", exc)

# Dynamics: a plate clamped along one edge, released under its weight, 20 steps of 1 ms
s, mesh = plate(("left",))
tip = s.index(mesh.node_at(a, 0.5), "r", 2)
res = integrate(s, 0.02, 1e-3, engine="petsc", outputs=[tip])
if rank == 0:
    print(f"free edge after {res.t[-1]:.3f} s: w = {res.outputs[-1, 0] - s.q0[tip]:.6e} m, "
          f"{res.steps} steps, {res.newton_iterations} Newton iterations")
