"""The models the tests share: a clamped cantilever, the flexible pendulum, a rectangular plate.

Plain functions with parameters (the tests call them with different n, elements and sections);
each returns the unbuilt Model and its beam or mesh, so a test can add loads and supports before
``build()``. Imported by name (``from builders import cantilever``): tests/ is on sys.path
(pyproject's ``pythonpath``, and the conftest's folder in pytest's default import mode).
"""
from __future__ import annotations

from ancfgen.runtime.mesh import add_beam_line
from ancfgen.runtime.model import Model
from ancfgen.runtime.plate import add_plate_rectangle, clamp_edge, support_edge

# steel strip 10 × 10 mm (E, A, I, ρ); the same section as EA, EI, ρA
STRIP = dict(E=2.1e11, A=1e-4, I=1e-4 / 12 * 1e-4, rho=7850.0)
# the flexible pendulum of the benchmarks (examples/pendulum.py): L = 1.2 m
PEND = dict(E=0.7e6, A=0.0018, I=1.215e-8, rho=5540.0)
# a steel plate 10 mm thick
PLATE = dict(E=2.1e11, nu=0.3, h=0.01, rhoh=78.5)
EDGES = ("left", "right", "bottom", "top")


def _line(m_dim: int, L: float):
    return (0.0,) * m_dim, (L,) + (0.0,) * (m_dim - 1)


def cantilever(n: int = 8, *, L: float = 1.0, m: int = 2, element: str = "planar_beam", clamp: str = "full",
               gravity: bool = False, tip_force=None, **section):
    """A straight beam of n elements along x from the origin, clamped at its first node.

    ``clamp='exudyn'``: r and the y-slope fixed, the x-slope (root stretch) free (the benchmarks).
    ``gravity``: g = 9.81 along −y. ``tip_force``: a nodal force at the last node. ``section``:
    the element's section data (default STRIP). Returns (model, beam)."""
    model = Model(m)
    beam = add_beam_line(model, element, n, *_line(m, L), **(section or STRIP))
    if clamp == "exudyn":
        model.fix(beam.first, "r")
        model.fix(beam.first, "r_x", (1,))
    else:
        model.clamp(beam.first)
    if gravity:
        model.add_gravity((0.0, -9.81) + (0.0,) * (m - 2))
    if tip_force is not None:
        model.add_nodal_force(beam.last, tip_force)
    return model, beam


def pendulum(n: int = 8, *, L: float = 1.2, m: int = 2, element: str = "planar_beam", **section):
    """The flexible pendulum: a beam of n elements along x, pinned at its first node, under
    gravity along −y; section default PEND. Returns (model, beam)."""
    model = Model(m)
    beam = add_beam_line(model, element, n, *_line(m, L), **(section or PEND))
    model.pin(beam.first)
    model.add_gravity((0.0, -9.81) + (0.0,) * (m - 2))
    return model, beam


def plate(element: str = "acm_plate", nx: int = 4, ny: int | None = None, *, size=(1.0, 1.0), edges: str = "ffff",
          gravity: float | None = None, **material):
    """A rectangular plate of nx × ny elements (ny default nx) of ``size``, with the edges
    (left, right, bottom, top) given one letter each: 'c' clamped, 's' simply supported, anything
    else free. ``gravity``: g along −z. ``material`` default PLATE. Returns (model, mesh)."""
    m = Model(3)
    mesh = add_plate_rectangle(m, element, nx, ny or nx, *size, **(material or PLATE))
    for e, kind in zip(EDGES, edges):
        if kind == "c":
            clamp_edge(m, mesh, e)
        elif kind == "s":
            support_edge(m, mesh, e)
    if gravity is not None:
        m.add_gravity((0.0, 0.0, -gravity))
    return m, mesh
