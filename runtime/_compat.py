"""The module paths of the flat runtime (before the sub-packages), kept working as aliases.

``import ancfgen.runtime.static`` and ``from ancfgen.runtime import native`` give the moved
modules themselves (the same objects, so a monkeypatch on the old name patches the new module).
New code imports the new paths; the table says where each old module went.
"""
from __future__ import annotations

import importlib
import importlib.machinery
import sys

# old module (ancfgen.runtime.<old>) → its module now (ancfgen.runtime.<new>)
MOVED = {
    "element": "kernels.element", "compile": "kernels.compile",
    "mesh": "meshes.beams", "body_beam": "meshes.body_beams", "plate": "meshes.plates",
    "body_plate": "meshes.body_plates", "trimesh": "meshes.triangles",
    "assembly": "system.assembly", "checks": "system.validate", "diagnose": "system.diagnose",
    "linsolve": "linalg.linsolve", "sparse": "linalg.cholmod",
    "static": "solvers.static", "dynamic": "solvers.dynamic", "schemes": "solvers.schemes",
    "eigen": "solvers.eigen", "results": "solvers.results",
    "reference": "engines.python", "native": "engines.native.engine",
    "petsc_engine": "engines.petsc.engine", "petsc_dynamic": "engines.petsc.engine",
    "petsc_eigen": "engines.petsc.eigen",
    "post": "output.sampling", "plot": "output.plot", "vtk": "output.vtk",
}
PACKAGE = __name__.rsplit(".", 1)[0]  # ancfgen.runtime


def target(old: str) -> str:
    return f"{PACKAGE}.{MOVED[old]}"


class _AliasFinder:
    """Finds ``ancfgen.runtime.<old>`` and loads it as the module it moved to (a meta path finder
    and loader by protocol: importlib.abc would cost ~12 ms of imports at start-up)."""

    def find_spec(self, fullname, path=None, target_=None):
        pkg, _, old = fullname.rpartition(".")
        if pkg != PACKAGE or old not in MOVED:
            return None
        return importlib.machinery.ModuleSpec(fullname, self)

    def create_module(self, spec):
        return importlib.import_module(target(spec.name.rpartition(".")[2]))

    def exec_module(self, module) -> None:  # already executed under its new name
        pass


def install() -> None:
    if not any(isinstance(f, _AliasFinder) for f in sys.meta_path):
        sys.meta_path.append(_AliasFinder())
