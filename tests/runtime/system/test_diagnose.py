"""runtime/system/diagnose.py: an under-constrained model's error names its free rigid-body motions (from
the null space of the reduced tangent), not only where elimination met the zero pivots."""
from __future__ import annotations

import pytest

from ancfgen.runtime.diagnose import describe_free_motion
from ancfgen.runtime.errors import SingularModelError
from ancfgen.runtime.mesh import add_beam_line
from ancfgen.runtime.model import Model
from ancfgen.runtime.static import solve_static


def beam(supports, start=(0.0, 0.0), m_dim=2, element="planar_beam", n=4):
    m = Model(m_dim)
    end = (start[0] + 1.0,) + tuple(start[1:])
    b = add_beam_line(m, element, n, start, end, EA=1e3, EI=1.0, rhoA=1.0)
    supports(m, b)
    return m, b


def describe(m):
    s = m.build()
    return describe_free_motion(s, s.reduce(s.stiffness_matrix(s.q0)))


def test_free_free_beam_has_all_three_planar_rigid_motions():
    text = describe(beam(lambda m, b: None)[0])
    assert text.startswith("The model is free to move: nodes 0–4 can translate in x, translate in y and rotate as a rigid body"), text
    assert "nodes 0–4" in text


def test_missing_x_support_is_named_not_the_far_end():
    m, b = beam(lambda m, b: m.fix(b.first, "r", [1]))
    text = describe(m)
    assert "translate in x" in text and "rotate" in text and "translate in y" not in text, text


def test_pin_away_from_the_origin_leaves_a_rotation_about_a_point():
    m, b = beam(lambda m, b: m.pin(b.first), start=(2.0, 1.0))
    text = describe(m)
    assert "rotate about a point of the structure" in text and "translate" not in text, text


def test_spatial_cable_pinned_at_one_end_rotates_about_the_two_transverse_axes():
    # a cable has no torsion coordinate: the rotation about its own axis moves nothing
    m, b = beam(lambda m, b: m.pin(b.first), start=(0.0, 0.0, 0.0), m_dim=3, element="spatial_cable")
    text = describe(m)
    assert "rotate about y and rotate about z" in text and "about x" not in text and "translate" not in text, text


def test_only_the_unsupported_body_is_named():
    m = Model(2)
    a = add_beam_line(m, "planar_beam", 3, (0, 0), (1, 0), EA=1e3, EI=1.0, rhoA=1.0)
    b = add_beam_line(m, "planar_beam", 3, (0, 1), (1, 1), EA=1e3, EI=1.0, rhoA=1.0)
    m.clamp(a.first)
    text = describe(m)
    first, last = min(b.nodes), max(b.nodes)
    assert f"nodes {first}–{last}" in text and "translate in x, translate in y and rotate" in text, text


def test_a_supported_model_has_nothing_to_say():
    assert describe(beam(lambda m, b: m.clamp(b.first))[0]) == ""


@pytest.mark.parametrize("engine", ["python", "native"])
def test_the_solvers_error_names_the_free_motion(engine):
    m, b = beam(lambda m, b: m.fix(b.first, "r", [1]))
    m.add_gravity((0, -9.81))
    with pytest.raises(SingularModelError, match=r"The model is free to move: nodes 0–4 can translate in x and rotate as a rigid body") as info:
        solve_static(m.build(), engine=engine)
    assert "under-constrained" in str(info.value)
