"""ancfgen: conventional finite elements → ANCF elements → compiled kernels → simulations.

``import ancfgen`` gives what a simulation needs, by its plain name::

    import ancfgen

    m = ancfgen.Model(2)
    beam = ancfgen.add_beam_line(m, "planar_beam", 16, (0, 0), (1.0, 0), E=2.1e11, A=1e-4, I=1e-4**2 / 12, rho=7850)
    m.clamp(beam.first)
    res = ancfgen.solve_static(m.build())

The model (``Model``), the mesh helpers (``add_beam_line``, ``add_plate_rectangle``,
``add_triangle_mesh`` …), the solvers (``solve_static``, ``integrate``, ``natural_frequencies``)
and their result types, the elements (``load_element``), output (``plot``, ``vtk``, ``states`` …)
and the error classes. Each name is imported on first use (``_NAMES`` says from where), so
``import ancfgen`` and ``import ancfgen.generator`` stay cheap: no numpy, scipy, cffi or sympy
until a name needs them. The full API is ``ancfgen.runtime`` (simulation) and
``ancfgen.generator`` (deriving elements).
"""
__version__ = "0.1.0"

# public name → "module:attribute", or "module" for a module. Adding a name is one line here and
# one in the TYPE_CHECKING block below (tests/runtime/test_namespace.py checks that the two agree).
_NAMES = {
    # the model and its elements
    "Model": "ancfgen.runtime.model.model:Model",
    "load_element": "ancfgen.runtime.kernels.element:load_element",
    "Element": "ancfgen.runtime.kernels.element:Element",
    # mesh helpers
    "add_beam_line": "ancfgen.runtime.meshes.beams:add_beam_line",
    "add_beam_arc": "ancfgen.runtime.meshes.beams:add_beam_arc",
    "add_body_beam_line": "ancfgen.runtime.meshes.body_beams:add_body_beam_line",
    "add_body_beam_arc": "ancfgen.runtime.meshes.body_beams:add_body_beam_arc",
    "add_tip_torque": "ancfgen.runtime.meshes.body_beams:add_tip_torque",
    "add_distributed_torque": "ancfgen.runtime.meshes.body_beams:add_distributed_torque",
    "add_plate_rectangle": "ancfgen.runtime.meshes.plates:add_plate_rectangle",
    "clamp_edge": "ancfgen.runtime.meshes.plates:clamp_edge",
    "support_edge": "ancfgen.runtime.meshes.plates:support_edge",
    "add_body_plate_grid": "ancfgen.runtime.meshes.body_plates:add_body_plate_grid",
    "add_body_shell_cylinder": "ancfgen.runtime.meshes.body_plates:add_body_shell_cylinder",
    "add_triangle_mesh": "ancfgen.runtime.meshes.triangles:add_triangle_mesh",
    "structured_triangulation": "ancfgen.runtime.meshes.triangles:structured_triangulation",
    "read_mesh": "ancfgen.runtime.meshes.triangles:read_mesh",
    "read_gmsh": "ancfgen.runtime.meshes.gmsh:read_gmsh",
    "add_mesh": "ancfgen.runtime.meshes.gmsh:add_mesh",
    "clamp_edges": "ancfgen.runtime.meshes.triangles:clamp_edges",
    "support_edges": "ancfgen.runtime.meshes.triangles:support_edges",
    # boundary conditions and loads on any mesh (one meaning of clamp: r and every slope the boundary determines)
    "clamp": "ancfgen.runtime.meshes.conditions:clamp",
    "support": "ancfgen.runtime.meshes.conditions:support",
    "add_edge_load": "ancfgen.runtime.meshes.conditions:add_edge_load",
    "add_line_load": "ancfgen.runtime.meshes.conditions:add_line_load",
    "add_surface_load": "ancfgen.runtime.meshes.conditions:add_surface_load",
    "add_torque": "ancfgen.runtime.meshes.conditions:add_torque",
    # multibody: rigid bodies, joints and drivers (generated constraints with multipliers), loads in time
    "add_rigid_body": "ancfgen.runtime.multibody.bodies:add_rigid_body",
    "add_body_torque": "ancfgen.runtime.multibody.bodies:add_body_torque",
    "add_time_load": "ancfgen.runtime.multibody.bodies:add_time_load",
    "add_constraint": "ancfgen.runtime.multibody.bodies:add_constraint",
    "revolute": "ancfgen.runtime.multibody.joints:revolute",
    "slide_along": "ancfgen.runtime.multibody.joints:slide_along",
    "spherical": "ancfgen.runtime.multibody.joints:spherical",
    "prismatic": "ancfgen.runtime.multibody.joints:prismatic",
    "distance": "ancfgen.runtime.multibody.joints:distance",
    "weld": "ancfgen.runtime.multibody.joints:weld",
    "drive_angle": "ancfgen.runtime.multibody.joints:drive_angle",
    "drive_position": "ancfgen.runtime.multibody.joints:drive_position",
    # solvers and their results
    "solve_static": "ancfgen.runtime.solvers.static:solve_static",
    "solve_continuation": "ancfgen.runtime.solvers.continuation:solve_continuation",
    "ContinuationResult": "ancfgen.runtime.solvers.continuation:ContinuationResult",
    "integrate": "ancfgen.runtime.solvers.dynamic:integrate",
    "natural_frequencies": "ancfgen.runtime.solvers.eigen:natural_frequencies",
    "StaticResult": "ancfgen.runtime.solvers.results:StaticResult",
    "DynamicResult": "ancfgen.runtime.solvers.results:DynamicResult",
    "Modes": "ancfgen.runtime.solvers.eigen:Modes",
    # output
    "states": "ancfgen.runtime.output.sampling:states",
    "beam_polyline": "ancfgen.runtime.output.sampling:beam_polyline",
    "sample_positions": "ancfgen.runtime.output.sampling:sample_positions",
    "stress_fields": "ancfgen.runtime.output.fields:stress_fields",
    "section_forces": "ancfgen.runtime.output.fields:section_forces",
    "beam_fields": "ancfgen.runtime.output.fields:beam_fields",
    "plot": "ancfgen.runtime.output.plot",
    "vtk": "ancfgen.runtime.output.vtk",
    # errors (every one an AncfgenError, but the warning)
    "AncfgenError": "ancfgen.runtime.errors:AncfgenError",
    "ModelError": "ancfgen.runtime.errors:ModelError",
    "ConvergenceError": "ancfgen.runtime.errors:ConvergenceError",
    "SingularModelError": "ancfgen.runtime.errors:SingularModelError",
    "ElementNotFoundError": "ancfgen.runtime.errors:ElementNotFoundError",
    "ElementIntegrityError": "ancfgen.runtime.errors:ElementIntegrityError",
    "KernelArgumentError": "ancfgen.runtime.errors:KernelArgumentError",
    "KernelBuildError": "ancfgen.runtime.kernels.cache:KernelBuildError",
    "EnergyBalanceWarning": "ancfgen.runtime.errors:EnergyBalanceWarning",
}

__all__ = list(_NAMES)

# typing.TYPE_CHECKING without importing typing (~8 ms); mypy and pyright honour the name
TYPE_CHECKING = False
if TYPE_CHECKING:  # what _NAMES resolves to, for type checkers and IDEs; never executed
    from ancfgen.runtime.errors import (AncfgenError, ConvergenceError, ElementIntegrityError,
                                        ElementNotFoundError, EnergyBalanceWarning, KernelArgumentError,
                                        ModelError, SingularModelError)
    from ancfgen.runtime.kernels.cache import KernelBuildError
    from ancfgen.runtime.kernels.element import Element, load_element
    from ancfgen.runtime.meshes.beams import add_beam_arc, add_beam_line
    from ancfgen.runtime.meshes.body_beams import (add_body_beam_arc, add_body_beam_line, add_distributed_torque,
                                                   add_tip_torque)
    from ancfgen.runtime.meshes.body_plates import add_body_plate_grid, add_body_shell_cylinder
    from ancfgen.runtime.meshes.gmsh import add_mesh, read_gmsh
    from ancfgen.runtime.meshes.conditions import (add_edge_load, add_line_load, add_surface_load, add_torque,
                                                   clamp, support)
    from ancfgen.runtime.meshes.plates import add_plate_rectangle, clamp_edge, support_edge
    from ancfgen.runtime.meshes.triangles import (add_triangle_mesh, clamp_edges, read_mesh,
                                                  structured_triangulation, support_edges)
    from ancfgen.runtime.model.model import Model
    from ancfgen.runtime.multibody.bodies import add_body_torque, add_constraint, add_rigid_body, add_time_load
    from ancfgen.runtime.multibody.joints import (distance, drive_angle, drive_position, prismatic, revolute,
                                                  slide_along, spherical, weld)
    from ancfgen.runtime.output import plot, vtk
    from ancfgen.runtime.output.fields import beam_fields, section_forces, stress_fields
    from ancfgen.runtime.output.sampling import beam_polyline, sample_positions, states
    from ancfgen.runtime.solvers.continuation import ContinuationResult, solve_continuation
    from ancfgen.runtime.solvers.dynamic import integrate
    from ancfgen.runtime.solvers.eigen import Modes, natural_frequencies
    from ancfgen.runtime.solvers.results import DynamicResult, StaticResult
    from ancfgen.runtime.solvers.static import solve_static


def __getattr__(name: str):
    """A public name, imported on first use and then kept (PEP 562)."""
    target = _NAMES.get(name)
    if target is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    module, _, attr = target.partition(":")
    value = importlib.import_module(module)
    if attr:
        value = getattr(value, attr)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted((set(globals()) - {"TYPE_CHECKING"}) | set(__all__))
