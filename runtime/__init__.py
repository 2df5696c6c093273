"""The runtime: built models, assembled systems, solvers and engines, output. It never imports sympy.

Sub-packages by role, bottom to top: ``kernels`` (generated elements, compile and cache),
``linalg`` (sparsity patterns, factorisations), ``system`` (numbering, assembly, input checks),
``model`` (nodes, element sets, constraints, loads), ``meshes`` (mesh helpers), ``engines``
(Python, native C, PETSc), ``solvers`` (static, dynamic, eigen; each loop once), ``output``
(sampling, plots, VTK). The flat module paths of earlier releases (``ancfgen.runtime.static`` …)
still import (``_compat.MOVED``).
"""
from . import _compat

_compat.install()


def __getattr__(name: str):
    # ``from ancfgen.runtime import native``: an old module name, imported on first use
    if name in _compat.MOVED:
        import importlib
        return importlib.import_module(_compat.target(name))
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
