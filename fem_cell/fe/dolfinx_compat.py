"""The one adapter to DOLFINx's changing Python API.

Every DOLFINx call whose name or signature differs between 0.5 (Debian 12)
and 0.9+ lives here, so that a newer DOLFINx is a change in this file only:
function-space creation (``FunctionSpace`` / ``functionspace``), the
coordinate element of a mesh built from arrays (``ufl.VectorElement`` /
``basix.ufl.element``), bounding-box trees and collisions (``BoundingBoxTree``
/ ``bb_tree``), the VTK topology for pyvista (``create_vtk_mesh`` /
``vtk_mesh``), form compilation (``jit_params`` / ``jit_options``) and the
PETSc assembly helpers. The rest of the package imports DOLFINx names that
are stable (``fem.Function``, ``fem.Constant``, ``ufl``) directly, or goes
through here.

Forms are compiled once: :func:`form` passes the project's JIT cache
folder, and ``dolfinx.fem.form`` on a new mesh with the same elements finds
the compiled module by the UFL signature (measured on this machine: about
0.3-1 ms per form on a new mesh, against 170-370 ms for the first
compilation; see ``docs/fe_solver.md``).
"""

from __future__ import annotations

import importlib.util
import logging
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _runtime

__all__ = [
    "import_dolfinx",
    "DOLFINX_VERSION",
    "jit_params",
    "form",
    "rebind",
    "function_space",
    "mesh_from_arrays",
    "gmsh_triangle_perm",
    "exterior_facets",
    "boundary_dofs",
    "dirichletbc",
    "bb_tree",
    "locate_cells",
    "eval_function",
    "vtk_mesh",
    "write_vtk",
    "create_matrix",
    "create_vector",
    "assemble_matrix",
    "assemble_vector",
    "set_bc",
    "nonlinear_problem",
    "newton_solver",
]

log = logging.getLogger(__name__)

_dolfinx = None


def import_dolfinx(pyvista: bool | None = None):
    """Import and return the ``dolfinx`` module, VTK first when wanted.

    Parameters
    ----------
    pyvista : bool, optional
        Import pyvista (and so VTK) before DOLFINx. ``None`` (default): do
        it when pyvista is installed. Importing DOLFINx before VTK made
        every pyvista render abort (``std::bad_alloc`` in ``std::regex``).
    """
    global _dolfinx
    if _dolfinx is None:
        if pyvista is None:
            pyvista = importlib.util.find_spec("pyvista") is not None
        if pyvista:
            try:
                import pyvista as _pv  # noqa: F401
            except ImportError:  # pragma: no cover - optional
                log.debug("pyvista not importable; DOLFINx imported without it")
        import dolfinx
        import dolfinx.fem.petsc  # noqa: F401
        import dolfinx.geometry  # noqa: F401
        import dolfinx.mesh  # noqa: F401

        _dolfinx = dolfinx
    return _dolfinx


dolfinx = import_dolfinx()
import ufl  # noqa: E402
from dolfinx import fem  # noqa: E402
from dolfinx.fem import petsc as _fem_petsc  # noqa: E402
from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402

#: ``(major, minor)`` of the installed DOLFINx.
DOLFINX_VERSION = tuple(int(p) for p in dolfinx.__version__.split(".")[:2])
_NEW = DOLFINX_VERSION >= (0, 7)


def jit_params() -> dict[str, Any]:
    """JIT options with the project's cache folder."""
    return {"cache_dir": str(_runtime.cache_dir())}


#: (name, structure) -> (ufcx form, cffi module, code) of forms compiled in this process.
_COMPILED: dict[str, tuple] = {}


def form(ufl_form: Any, name: str | None = None):
    """Compile (or fetch from the JIT cache) a UFL form into a DOLFINx form.

    Parameters
    ----------
    ufl_form : ufl.Form
    name : str, optional
        A name for forms rebuilt on every new mesh. The first call compiles
        it; later calls with the same name wrap the same compiled kernels
        around the new mesh's spaces and coefficients without hashing the
        UFL form again (``dolfinx.fem.form`` computes the UFL signature and
        looks the module up on disk on every call: about 1 ms per form,
        against 0.1 ms here). The kernels are kept per name and structure
        (coordinate element, elements of the arguments and coefficients,
        number of constants, integral types); a name must always denote the
        same expression.
    """
    if name is None or _NEW:  # pragma: no cover - DOLFINx >= 0.7 has fem.compile_form/create_form
        if _NEW:
            return fem.form(ufl_form, jit_options=jit_params())
        return fem.form(ufl_form, jit_params=jit_params())
    coeffs = ufl_form.coefficients()
    consts = ufl_form.constants()
    args = ufl_form.arguments()
    sd = ufl_form.subdomain_data()
    (domain,) = list(sd.keys())
    key = (str(domain.ufl_coordinate_element()), tuple(str(a.ufl_element()) for a in args),
           tuple(str(c.ufl_element()) for c in coeffs), len(consts),
           tuple(sorted(i.integral_type() for i in ufl_form.integrals())))
    entry = _COMPILED.get((name, key))
    if entry is None:
        mesh = domain.ufl_cargo()
        ufcx_form, module, code = dolfinx.jit.ffcx_jit(mesh.comm, ufl_form,
                                                       form_compiler_params={"scalar_type": "double"},
                                                       jit_params=jit_params())
        entry = _COMPILED[(name, key)] = (ufcx_form, module, code)
        log.debug("compiled form %r for %s", name, key)
    ufcx_form, module, code = entry
    mesh = domain.ufl_cargo()
    V = [a.ufl_function_space()._cpp_object for a in args]
    cpp_coeffs = [coeffs[ufcx_form.original_coefficient_position[i]]._cpp_object
                  for i in range(ufcx_form.num_coefficients)]
    cpp_consts = [c._cpp_object for c in consts]
    (subdomains,) = list(sd.values())
    IT = dolfinx.cpp.fem.IntegralType
    subs = {IT.cell: subdomains.get("cell"), IT.exterior_facet: subdomains.get("exterior_facet"),
            IT.interior_facet: subdomains.get("interior_facet"), IT.vertex: subdomains.get("vertex")}
    out = _FormClass(ufcx_form, V, cpp_coeffs, cpp_consts, subs, mesh, module.ffi, code)
    # what rebind() needs: the kernels and the order in which they take coefficients and constants
    out._rebind = (ufcx_form, module.ffi, code, all(v is None for v in subs.values()),
                   tuple(coeffs[ufcx_form.original_coefficient_position[i]] for i in range(ufcx_form.num_coefficients)),
                   tuple(consts))
    return out


#: Whether :func:`rebind` is available (DOLFINx 0.5/0.6).
CAN_REBIND = not _NEW


def rebind(template: Any, spaces: list, coefficients: list, constants: list, mesh: Any):
    """The compiled form ``template`` (from :func:`form`) on other spaces, coefficients and constants.

    No UFL at all: the coefficients and constants are given in the order of ``template``'s own
    (``template._rebind[4]`` and ``[5]`` list the objects it was built with), the argument spaces in
    argument order. For forms without subdomain data (plain ``dx``, ``ds``).
    """
    ufcx_form, ffi, code, plain = template._rebind[:4]
    if not plain:
        raise ValueError("rebind: the form has subdomain data")
    IT = dolfinx.cpp.fem.IntegralType
    subs = {IT.cell: None, IT.exterior_facet: None, IT.interior_facet: None, IT.vertex: None}
    return _FormClass(ufcx_form, [V._cpp_object for V in spaces], [c._cpp_object for c in coefficients],
                      [c._cpp_object for c in constants], subs, getattr(mesh, "_mesh", mesh), ffi, code)


_FormClass = type("Form", (fem.forms.FormMetaClass, dolfinx.cpp.fem.Form_float64), {}) if not _NEW else None


#: (family, degree, cell) -> (ufl element, ufcx element, ufcx dofmap, cffi module)
_ELEMENTS: dict[tuple, tuple] = {}


def function_space(mesh: Any, family: str = "Lagrange", degree: int = 1):
    """Scalar Lagrange (or ``family``) space of ``degree`` on ``mesh``.

    The element is compiled once per process; a space on a new mesh then
    only builds the dofmap (``FunctionSpace`` would look the element up in
    the JIT cache again, about 2.5 ms).
    """
    if _NEW:  # pragma: no cover
        return fem.functionspace(mesh, (family, degree))
    cell = mesh.ufl_cell()
    key = (family, int(degree), str(cell))
    entry = _ELEMENTS.get(key)
    if entry is None:
        ufl_element = ufl.FiniteElement(family, cell, degree)
        (ufcx_element, ufcx_dofmap), module, _ = dolfinx.jit.ffcx_jit(mesh.comm, ufl_element,
                                                                      jit_params=jit_params())
        entry = _ELEMENTS[key] = (ufl_element, ufcx_element, ufcx_dofmap, module)
    ufl_element, ufcx_element, ufcx_dofmap, module = entry
    ffi, cpp = module.ffi, dolfinx.cpp
    cpp_element = cpp.fem.FiniteElement(ffi.cast("uintptr_t", ffi.addressof(ufcx_element)))
    cpp_mesh = getattr(mesh, "_mesh", mesh)
    dofmap = cpp.fem.create_dofmap(mesh.comm, ffi.cast("uintptr_t", ffi.addressof(ufcx_dofmap)), mesh.topology,
                                   cpp_element)
    cppV = cpp.fem.FunctionSpace(cpp_mesh, cpp_element, dofmap)
    return fem.FunctionSpace(mesh, ufl_element, cppV=cppV)


def _coordinate_domain(degree: int):
    if _NEW:  # pragma: no cover
        import basix.ufl

        return ufl.Mesh(basix.ufl.element("Lagrange", "triangle", degree, shape=(2,)))
    return ufl.Mesh(ufl.VectorElement("Lagrange", ufl.triangle, degree))


def mesh_from_arrays(cells: NDArray[np.int64], x: NDArray[np.float64], degree: int = 1, comm=MPI.COMM_SELF):
    """A triangle mesh from DOLFINx-ordered cell-node arrays.

    Parameters
    ----------
    cells : (M, 3) or (M, 6) int array
        Node indices per triangle in DOLFINx's local ordering.
    x : (N, 2) float array
        Node coordinates.
    degree : int
        Geometry degree (1 straight, 2 curved).
    comm : MPI communicator
        ``COMM_SELF`` by default: each cell mesh is serial.
    """
    domain = _coordinate_domain(degree)
    x = np.ascontiguousarray(x[:, :2], dtype=np.float64)
    cells = np.ascontiguousarray(cells, dtype=np.int64)
    if _NEW:  # pragma: no cover
        return dolfinx.mesh.create_mesh(comm, cells, x, domain)
    # 0.5.2's create_mesh first tries the bare array, and its TypeError (whose
    # message prints both arrays) cost more than the mesh; pass the adjacency list.
    if comm.size == 1:  # a serial mesh: no dual graph, no graph partitioner, no ghosts
        return dolfinx.mesh.create_mesh(comm, dolfinx.cpp.graph.AdjacencyList_int64(cells), x, domain,
                                        ghost_mode=dolfinx.mesh.GhostMode.none, partitioner=_serial_partitioner)
    return dolfinx.mesh.create_mesh(comm, dolfinx.cpp.graph.AdjacencyList_int64(cells), x, domain)


def _serial_partitioner(comm, nparts, tdim, cells, ghost_mode):
    """Every cell to rank 0 (0.5.2's default builds the dual graph and calls the graph partitioner first)."""
    return dolfinx.cpp.graph.AdjacencyList_int32(np.zeros(cells.num_nodes, dtype=np.int32))


def gmsh_triangle_perm(num_nodes: int) -> NDArray[np.int64]:
    """Permutation from gmsh's triangle node order to DOLFINx's (3 or 6 nodes)."""
    import dolfinx.io.gmshio

    return np.asarray(dolfinx.io.gmshio.cell_perm_array(dolfinx.mesh.CellType.triangle, num_nodes))


def exterior_facets(mesh: Any) -> NDArray[np.int32]:
    """Indices of the boundary facets (creates facet-cell connectivity)."""
    tdim = mesh.topology.dim
    mesh.topology.create_connectivity(tdim - 1, tdim)
    return dolfinx.mesh.exterior_facet_indices(mesh.topology)


def boundary_dofs(V: Any, facets: NDArray[np.int32]) -> NDArray[np.int32]:
    """Degrees of freedom of ``V`` on the given facets."""
    return fem.locate_dofs_topological(V, V.mesh.topology.dim - 1, facets)


def dirichletbc(value: Any, dofs: NDArray[np.int32], V: Any = None):
    """A Dirichlet condition ``u = value`` at ``dofs``."""
    if V is None:
        return fem.dirichletbc(value, dofs)
    if not _NEW:  # the C++ space directly: 0.5.2 tries the Python one first and catches a (slow) TypeError
        return fem.dirichletbc(value, dofs, V._cpp_object)
    return fem.dirichletbc(value, dofs, V)  # pragma: no cover


def bb_tree(mesh: Any):
    """Bounding-box tree of the cells of ``mesh``."""
    tdim = mesh.topology.dim
    if _NEW:  # pragma: no cover
        return dolfinx.geometry.bb_tree(mesh, tdim)
    return dolfinx.geometry.BoundingBoxTree(mesh, tdim)


def locate_cells(mesh: Any, tree: Any, points: NDArray[np.float64]) -> NDArray[np.int32]:
    """For each point the index of one cell containing it, or -1.

    Parameters
    ----------
    points : (N, 2) or (N, 3) float array
    """
    pts = np.zeros((len(points), 3))
    pts[:, : points.shape[1]] = points
    if _NEW:  # pragma: no cover
        cand = dolfinx.geometry.compute_collisions_points(tree, pts)
    else:
        cand = dolfinx.geometry.compute_collisions(tree, pts)
    coll = dolfinx.geometry.compute_colliding_cells(mesh, cand, pts)
    offsets = coll.offsets
    found = offsets[1:] > offsets[:-1]
    cells = np.full(len(pts), -1, dtype=np.int32)
    cells[found] = coll.array[offsets[:-1][found]]
    return cells


def eval_function(u: Any, points: NDArray[np.float64], cells: NDArray[np.int32]) -> NDArray[np.float64]:
    """Values of a scalar function at points inside the given cells (``cells >= 0``)."""
    pts = np.zeros((len(points), 3))
    pts[:, : points.shape[1]] = points
    return u.eval(pts, cells).reshape(-1)


def vtk_mesh(obj: Any):
    """``(topology, cell_types, x)`` for ``pyvista.UnstructuredGrid`` of a mesh or function space."""
    if _NEW:  # pragma: no cover
        return dolfinx.plot.vtk_mesh(obj)
    import dolfinx.plot

    return dolfinx.plot.create_vtk_mesh(obj)


def write_vtk(path: str, u: Any, t: float = 0.0) -> None:
    """Write function ``u`` on its own mesh at time ``t`` with DOLFINx's ``VTKFile`` (a one-step ``.pvd``).

    ``VTKFile`` writes the mesh of the function (any Lagrange degree, on
    straight or curved cells) with every step, so a series on changing
    meshes is one such file per mesh.
    """
    import dolfinx.io

    with dolfinx.io.VTKFile(u.function_space.mesh.comm, str(path), "w") as f:
        f.write_function(u, float(t))


def create_matrix(a: Any):
    """PETSc matrix with the sparsity of bilinear form ``a``."""
    return _fem_petsc.create_matrix(a)


def create_vector(L: Any):
    """PETSc vector for linear form ``L``."""
    return _fem_petsc.create_vector(L)


def assemble_matrix(A: Any, a: Any, bcs: list | None = None) -> Any:
    """Zero ``A`` and assemble ``a`` into it (Dirichlet rows/columns set to identity)."""
    A.zeroEntries()
    _fem_petsc.assemble_matrix(A, a, bcs=bcs or [])
    A.assemble()
    return A


def assemble_vector(b: Any, L: Any) -> Any:
    """Zero ``b`` and assemble ``L`` into it (ghost contributions added)."""
    with b.localForm() as loc:
        loc.set(0.0)
    _fem_petsc.assemble_vector(b, L)
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    return b


def set_bc(b: Any, bcs: list, x0: Any = None, scale: float = 1.0) -> None:
    """Set ``b[dofs] = scale * (g - x0[dofs])`` for the conditions ``bcs``."""
    if x0 is None:
        _fem_petsc.set_bc(b, bcs, scale=scale)
    else:
        _fem_petsc.set_bc(b, bcs, x0, scale)


def nonlinear_problem(F: Any, u: Any, bcs: list, J: Any = None):
    """``dolfinx.fem.petsc.NonlinearProblem`` with the project's JIT cache."""
    if _NEW:  # pragma: no cover
        return _fem_petsc.NonlinearProblem(F, u, bcs=bcs, J=J, jit_options=jit_params())
    return _fem_petsc.NonlinearProblem(F, u, bcs=bcs, J=J, jit_params=jit_params())


def newton_solver(problem: Any, comm=MPI.COMM_SELF):
    """``dolfinx.nls.petsc.NewtonSolver`` for ``problem`` on ``comm``."""
    import dolfinx.nls.petsc

    return dolfinx.nls.petsc.NewtonSolver(comm, problem)
