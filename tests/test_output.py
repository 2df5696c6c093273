"""Post-processing: sampled positions interpolate the nodes, VTK files read back, plots are written."""
from __future__ import annotations

import numpy as np
import pytest

from ancfgen.runtime.mesh import add_beam_arc, add_beam_line
from ancfgen.runtime.model import Model
from ancfgen.runtime.post import beam_polyline, sample_positions


def arc_system(n=6, m=2):
    model = Model(m)
    center = (0.0,) * m
    add_beam_arc(model, "planar_beam" if m == 2 else "spatial_cable", n, center, 2.0, 0.0, np.pi / 2,
                 EA=1e6, EI=1.0, rhoA=1.0)
    return model.build()


@pytest.mark.parametrize("m", [2, 3])
def test_sampled_positions_hit_the_nodes_and_stay_near_the_circle(m):
    s = arc_system(8, m)
    r = sample_positions(s, s.q0, 5)
    nodes = s.node_positions(s.q0)
    np.testing.assert_allclose(r[:, 0], nodes[:-1], atol=1e-14)
    np.testing.assert_allclose(r[:, -1], nodes[1:], atol=1e-14)
    # cubic Hermite interpolation of a circle with exact end slopes: radial error ∝ (Δφ)⁴
    radius = np.linalg.norm(r, axis=-1)
    assert np.max(np.abs(radius - 2.0)) < 2.0 * (np.pi / 2 / 8) ** 4
    assert beam_polyline(s, s.q0, 5).shape == (8 * 4 + 1, m)


def test_vtu_round_trip(tmp_path):
    meshio = pytest.importorskip("meshio")
    from ancfgen.runtime.vtk import write_vtu
    s = arc_system(4)
    q = s.q0.copy()
    q[s.index(4, "r", 1)] += 0.1
    path = write_vtu(s, q, tmp_path / "arc.vtu", points=5)
    mesh = meshio.read(path)
    assert mesh.points.shape == (4 * 5, 3)
    assert mesh.cells_dict["line"].shape == (4 * 4, 2)
    disp = mesh.point_data["displacement"]
    assert disp[-1, 1] == pytest.approx(0.1) and np.allclose(disp[0], 0.0)


def test_plots_are_written(tmp_path):
    pytest.importorskip("matplotlib")
    from ancfgen.runtime import plot
    from ancfgen.runtime.eigen import natural_frequencies
    model = Model(2)
    beam = add_beam_line(model, "planar_beam", 4, (0, 0), (1, 0), EA=1e6, EI=1.0, rhoA=1.0)
    model.clamp(beam.first)
    s = model.build()
    modes = natural_frequencies(s, 3)
    files = [plot.deformed_shapes(s, [s.q0 + 0.1 * modes.shapes[:, 0]], ["mode 1"], tmp_path / "a.png"),
             plot.mode_shapes(s, modes, tmp_path / "b.png", 3),
             plot.time_history(np.arange(3.0), {"x": np.arange(3.0)}, tmp_path / "c.png")]
    for f in files:
        assert f.stat().st_size > 1000
