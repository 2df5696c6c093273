"""VTK output for ParaView through meshio (optional dependency: ``pip install ancfgen[vtk]``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import AncfgenError
from .post import sample_mesh


def _meshio():
    try:
        import meshio
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise AncfgenError("VTK output needs meshio: pip install 'ancfgen[vtk]'") from exc
    return meshio


def write_vtu(system, q: np.ndarray, path: str | Path, points: int = 9) -> Path:
    """The deformed structure as a .vtu file, with the displacement from the reference as point data:
    beams as polylines, rectangular plates as quad grids and triangles as subdivided triangles per
    element (``post.reference_points`` / ``post.reference_cells``: ``points`` samples per element
    edge). Each element has its own points, so element edges are duplicated, not merged."""
    meshio = _meshio()
    pts, disp, cells = [], [], []
    offset = 0
    m = system.model.m
    # padded to 3 components: VTK points are 3D
    pad = (lambda a: np.concatenate([a, np.zeros(a.shape[:-1] + (3 - m,))], axis=-1)) if m < 3 else (lambda a: a)
    for k in range(len(system.sets)):
        r, kind, conn = sample_mesh(system, q, points, k)
        r0 = sample_mesh(system, system.q0, points, k)[0]
        pts.append(pad(r))
        disp.append(pad(r - r0))
        cells.append((kind, offset + conn))
        offset += len(r)
    mesh = meshio.Mesh(np.concatenate(pts), cells, point_data={"displacement": np.concatenate(disp)})
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mesh.write(path)
    return path
