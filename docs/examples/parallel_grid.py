"""A clamped square plate built by partitions: each MPI rank creates only its part (docs/parallel.md).

    mpiexec -n 2 python docs/examples/parallel_grid.py [n] [output.pvtu]

``DistributedPlateGrid`` takes the description a serial script gives ``add_plate_rectangle``,
``clamp_edge`` and ``add_gravity``; ``build()`` partitions the n × n elements (PT-Scotch) before
any node exists, and every rank makes its elements, their nodes and its share of the numbering.
The static state each rank gets back holds its own coordinates; ``gather`` collects the grid on
rank 0, and ``write_pvtu`` writes one piece per rank.
"""
import sys

from mpi4py import MPI

from ancfgen import solve_static, vtk
from ancfgen.runtime.engines.petsc.distributed import DistributedPlateGrid

n = int(sys.argv[1]) if len(sys.argv) > 1 else 16
a, E, nu, h, rho, g = 1.0, 2.1e11, 0.3, 0.01, 7850.0, 9.81
comm = MPI.COMM_WORLD

plate = DistributedPlateGrid("bfs_plate", n, n, a, a, E=E, nu=nu, h=h, rhoh=rho * h)
for edge in ("left", "right", "bottom", "top"):
    plate.clamp_edge(edge)
plate.add_gravity((0.0, 0.0, -g))
s = plate.build()
r = solve_static(s, engine="petsc")

q, q0 = s.gather(r.q), s.gather(s.q0)  # the whole grid on rank 0 only (None elsewhere)
counts = comm.gather((s.elements.size, s.n_own, s.n - s.n_own), root=0)
if comm.Get_rank() == 0:
    w = q[n // 2, n // 2, s.coordinate("r", 2)] - q0[n // 2, n // 2, s.coordinate("r", 2)]
    D = E * h**3 / (12 * (1 - nu**2))
    w_kirchhoff = -0.00126532 * rho * h * g * a**4 / D  # Timoshenko & Woinowsky-Krieger, Table 35
    print(f"{comm.Get_size()} rank(s), {s.n_free} free coordinates; edge cut {s.partition['cut']}, "
          f"balance {s.partition['balance']:.3f}")
    for k, (ne, own, other) in enumerate(counts):
        print(f"  rank {k}: {ne} elements, {own} own free coordinates, {other} more local (fixed or halo)")
    print(f"centre deflection {w:.6e} m (Kirchhoff series {w_kirchhoff:.6e} m)")
if len(sys.argv) > 2:
    vtk.write_pvtu(s, r.q, sys.argv[2])
