"""Fuzz Model building: random node vectors, element sets, section parameters, constraints and
loads, then build() and a short static solve. Invariant: every call succeeds or raises an
AncfgenError (ModelError, SingularModelError, ConvergenceError, ...) with a clear message; no
other exception, no crash (the native engine is used wherever it applies)."""
from __future__ import annotations

import math

import numpy as np
from hypothesis import given, strategies as st

from ancfgen.runtime.errors import AncfgenError
from ancfgen.runtime.model import Model
from ancfgen.runtime.static import solve_static
from fuzz_support import FUZZ, assert_clear_message

SPECIAL = [0.0, -0.0, 1.0, -1.0, 1e-300, 1e300, math.nan, math.inf, -math.inf, 0.5, 2.0]
number = st.one_of(st.sampled_from(SPECIAL), st.floats(-1e3, 1e3, allow_nan=False), st.integers(-3, 3))
weird = st.sampled_from([None, "a", "", [], [[1.0]], {"x": 1}, b"\x00", 1j, True, object()])
vector = st.one_of(st.lists(number, min_size=1, max_size=4), st.tuples(number, number), weird,
                   st.builds(lambda a: np.asarray(a, dtype=np.float32), st.lists(number, min_size=2, max_size=2)))
node_index = st.one_of(st.integers(-2, 6), st.sampled_from([np.int64(1), 1.5, "0", None, True]))
vec_name = st.sampled_from(["r", "r_x", "r_y", "d", "r_xx", "bogus", "", 3])

op = st.one_of(
    st.tuples(st.just("add_node"), vector, st.one_of(st.none(), vector)),
    st.tuples(st.just("add_elements"), st.sampled_from(["planar_beam", "spatial_cable", "na_beam", "nope"]),
              st.lists(st.lists(node_index, min_size=1, max_size=3), max_size=3),
              st.dictionaries(st.sampled_from(["EA", "EI", "rhoA", "E", "A", "I", "rho", "L", "GA", "zzz"]),
                              st.one_of(number, st.lists(number, max_size=3), weird), max_size=5)),
    st.tuples(st.just("fix"), node_index, vec_name, st.one_of(st.none(), st.lists(st.integers(-1, 3), max_size=3)),
              st.one_of(st.none(), number, weird)),
    st.tuples(st.just("clamp"), node_index),
    st.tuples(st.just("pin"), node_index),
    st.tuples(st.just("joint"), node_index, node_index, st.sampled_from(["pin", "rigid", "weld"])),
    st.tuples(st.just("gravity"), vector),
    st.tuples(st.just("force"), node_index, vector, vec_name),
    st.tuples(st.just("distributed"), st.integers(0, 2), vector),
)


def apply(m: Model, sets: list, o) -> None:
    kind = o[0]
    if kind == "add_node":
        vecs = {"r": o[1]} if o[2] is None else {"r": o[1], "r_x": o[2]}
        m.add_node(**vecs)
    elif kind == "add_elements":
        sets.append(m.add_elements(o[1], o[2], **o[3]))
    elif kind == "fix":
        m.fix(o[1], o[2], o[3], o[4])
    elif kind == "clamp":
        m.clamp(o[1])
    elif kind == "pin":
        m.pin(o[1])
    elif kind == "joint":
        m.joint(o[1], o[2], o[3])
    elif kind == "gravity":
        m.add_gravity(o[1])
    elif kind == "force":
        m.add_nodal_force(o[1], o[2], o[3])
    elif kind == "distributed" and sets:
        m.add_distributed_load(sets[o[1] % len(sets)], o[2])


def good_beam(m: Model) -> None:
    """Two valid nodes first, so that random operations often reach build() and the solver."""
    a = m.add_node(r=(0.0, 0.0), r_x=(1.0, 0.0))
    b = m.add_node(r=(1.0, 0.0), r_x=(1.0, 0.0))
    m.add_elements("planar_beam", [(a, b)], EA=1e3, EI=1.0, rhoA=1.0)


@FUZZ
@given(ops=st.lists(op, max_size=8), seed_beam=st.booleans(), solve=st.booleans())
def test_random_models(ops, seed_beam, solve):
    m = Model(2)
    sets: list = []
    if seed_beam:
        good_beam(m)
    for o in ops:
        try:
            apply(m, sets, o)
        except AncfgenError as exc:
            assert_clear_message(exc)
    try:
        system = m.build()
        if solve:
            solve_static(system, max_iter=6, min_step=0.25)
    except AncfgenError as exc:
        assert_clear_message(exc)
