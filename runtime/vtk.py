"""VTK output for ParaView through meshio (optional dependency: ``pip install ancfgen[vtk]``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import AncfgenError
from .post import sample_positions


def _meshio():
    try:
        import meshio
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise AncfgenError("VTK output needs meshio: pip install 'ancfgen[vtk]'") from exc
    return meshio


def write_vtu(system, q: np.ndarray, path: str | Path, points: int = 9) -> Path:
    """The deformed structure as a .vtu file: beams as polylines, plates as quad grids per element,
    with the displacement from the reference as point data."""
    meshio = _meshio()
    pts, disp, cells = [], [], []
    offset = 0
    for k, s in enumerate(system.sets):
        r = sample_positions(system, q, points, k)
        r0 = sample_positions(system, system.q0, points, k)
        ne, npt, m = r.shape
        pad = (lambda a: np.concatenate([a, np.zeros(a.shape[:-1] + (3 - m,))], axis=-1)) if m < 3 else (lambda a: a)
        pts.append(pad(r).reshape(-1, 3))
        disp.append(pad(r - r0).reshape(-1, 3))
        idx = offset + np.arange(ne * npt).reshape(ne, npt)
        if s.el.dim == 1:
            cells.append(("line", np.column_stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()])))
        else:
            g = idx.reshape(ne, points, points)
            quads = np.stack([g[:, :-1, :-1], g[:, :-1, 1:], g[:, 1:, 1:], g[:, 1:, :-1]], axis=-1).reshape(-1, 4)
            cells.append(("quad", quads))
        offset += ne * npt
    mesh = meshio.Mesh(np.concatenate(pts), cells, point_data={"displacement": np.concatenate(disp)})
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mesh.write(path)
    return path
