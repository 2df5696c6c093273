"""Fuzz the kernel wrappers (runtime/kernels/element.py): arrays of random shapes, dtypes, strides and
memory orders, with NaN/inf. Invariant: a result of the documented shape, equal to the result
for a C-contiguous float64 copy of the same input (strides never change what C reads), or a
KernelArgumentError naming the argument; never a crash. NaN/inf are IEEE values to the kernels
(they come out as NaN/inf; the solvers refuse them at their start, runtime/system/validate.py)."""
from __future__ import annotations

import numpy as np
from hypothesis import given, strategies as st

from ancfgen.runtime.element import load_element
from ancfgen.runtime.errors import KernelArgumentError
from fuzz_support import FUZZ, assert_clear_message

EL = {name: load_element(name) for name in ("planar_beam", "spatial_cable", "acm_plate")}
DTYPES = [np.float64, np.float32, np.int64, np.int8, np.uint16, np.complex128, np.bool_, object, "U3"]
VALUES = [0.0, 1.0, -1.0, 0.5, 1e300, np.nan, np.inf, -np.inf]


@st.composite
def array(draw, base_shape):
    """An array that is often of the right shape, sometimes not, in some dtype and memory layout."""
    shape = list(base_shape)
    r = draw(st.integers(0, 9))
    if r == 0:
        shape = draw(st.lists(st.integers(0, 4), max_size=3))
    elif r == 1 and shape:
        shape[draw(st.integers(0, len(shape) - 1))] += draw(st.sampled_from([-1, 1]))
        shape = [max(s, 0) for s in shape]
    dtype = draw(st.sampled_from(DTYPES)) if draw(st.integers(0, 3)) == 0 else np.float64
    layout = draw(st.sampled_from(["C", "F", "strided", "reversed", "readonly", "list", "scalar", "ragged"]))
    n = int(np.prod(shape)) if shape else 1
    vals = draw(st.lists(st.sampled_from(VALUES) | st.floats(-2, 2), min_size=n, max_size=n))
    if layout == "scalar":
        return vals[0] if vals else 0.0
    if layout == "ragged":
        return [vals[:1], vals[:2]]
    a = np.array(vals, dtype=np.float64).reshape(shape)
    try:
        a = a.astype(dtype)
    except (ValueError, TypeError, OverflowError):
        pass
    if layout == "F":
        a = np.asfortranarray(a)
    elif layout == "strided":
        big = np.zeros(tuple(2 * s for s in a.shape) or (2,), dtype=a.dtype)
        big[tuple(slice(None, None, 2) for _ in a.shape)] = a
        a = big[tuple(slice(None, None, 2) for _ in a.shape)] if a.shape else a
    elif layout == "reversed" and a.ndim:
        a = np.flip(np.flip(a, 0).copy(), 0)  # the same values, through a negative stride
    elif layout == "readonly":
        a.setflags(write=False)
    elif layout == "list":
        return a.tolist()
    return a


def canonical(x):
    try:
        return np.ascontiguousarray(np.asarray(x), dtype=np.float64)
    except Exception:
        return None


@FUZZ
@given(data=st.data(), name=st.sampled_from(sorted(EL)),
       kind=st.sampled_from(["measures", "energy", "force", "force_jacobian", "mass", "distributed_load", "shape"]),
       n=st.integers(1, 3))
def test_kernel_wrappers(data, name, kind, n):
    el = EL[name]
    npar = len(el.params)
    q = data.draw(array((n, el.ndof)))
    e0 = data.draw(array((n, el.n_measures)))
    par = data.draw(array((n, npar) if data.draw(st.booleans()) else (npar,)))
    args = {"measures": (q, par), "energy": (q, e0, par), "force": (q, e0, par), "force_jacobian": (q, e0, par),
            "mass": (par,), "distributed_load": (par, data.draw(array((el.m,)))),
            "shape": (data.draw(array((n, el.dim))), data.draw(array((npar,))))}[kind]
    fn = getattr(el, kind)
    try:
        out = fn(*args)
    except KernelArgumentError as exc:
        assert_clear_message(exc)
        assert el.name in str(exc)
        return
    outs = out if isinstance(out, tuple) else (out,)
    again = fn(*[canonical(a) for a in args])
    again = again if isinstance(again, tuple) else (again,)
    for a, b in zip(outs, again):
        assert a.dtype == np.float64 and a.flags.c_contiguous
        np.testing.assert_array_equal(a, b)  # NaN-aware: equal where NaN in both
