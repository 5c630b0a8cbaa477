"""The one adapter to DOLFINx's Python API: 0.5.2 (Debian 12), 0.9 (Debian 13), 0.10 and 0.11.

Every DOLFINx call whose name or signature differs between those versions
lives here, so that the rest of fem_cell reads the same on all of them. The
differences handled (``../shared/spec/dolfinx_versions.md`` has the list):

* the import itself: the PyPI wheel ``dolfinx-solver-real`` needs
  ``import dolfinx_solver`` first; VTK (pyvista) must be loaded before
  DOLFINx; a version outside 0.5.2-0.11 is refused in one line;
* mesh from arrays (``create_mesh``'s arguments, the coordinate element:
  ``ufl.VectorElement`` / ``basix.ufl.element``), function spaces,
  element degree, geometry and space dofmaps;
* forms, compiled once per process and found again by the UFL signature
  of the form (0.9+: ``fem.compile_form`` / ``fem.create_form``);
* interpolation between non-matching meshes (0.9+:
  ``fem.create_interpolation_data`` / ``Function.interpolate_nonmatching``;
  0.5.2: point location and ``Function.eval``), with fem_cell's rule that
  points outside the old mesh take a given value;
* point location and evaluation, PETSc vectors and assembly, the VTK
  topology for pyvista, and the file writers.

Private DOLFINx names appear only in the branch of the one version that has
no public route, with that version in a comment.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import logging
import re
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from .. import _runtime
from ..errors import DependencyError

__all__ = [
    "SUPPORTED",
    "DOLFINX_VERSION",
    "check_version",
    "import_dolfinx",
    "jit_options",
    "form",
    "form_coefficients",
    "form_constants",
    "rebind",
    "CAN_REBIND",
    "function_space",
    "element_degree",
    "cell_dofs",
    "geometry_degree",
    "geometry_dofmap",
    "mesh_from_arrays",
    "gmsh_triangle_perm",
    "exterior_facets",
    "boundary_dofs",
    "dirichletbc",
    "bb_tree",
    "locate_cells",
    "eval_function",
    "interpolate_nonmatching",
    "vtk_mesh",
    "write_vtk",
    "create_matrix",
    "create_vector",
    "assemble_matrix",
    "assemble_vector",
    "set_bc",
    "xdmf_file",
    "vtk_file",
    "vtx_writer",
    "HAS_VTX",
]

log = logging.getLogger(__name__)

#: The DOLFINx releases fem_cell runs on, ``(major, minor)``; 0.5 means 0.5.2 or later 0.5.x.
SUPPORTED = ((0, 5), (0, 9), (0, 10), (0, 11))
_SUPPORTED_TEXT = "0.5.2-0.11"


def _parse_version(version: str) -> tuple[int, int, int]:
    m = re.match(r"(\d+)\.(\d+)(?:\.(\d+))?", version)
    if m is None:
        raise DependencyError(f"DOLFINx {version!r} found (not a version number); fem_cell supports "
                              f"{_SUPPORTED_TEXT}")
    return int(m[1]), int(m[2]), int(m[3] or 0)


def check_version(version: str) -> tuple[int, int]:
    """``(major, minor)`` of a supported DOLFINx version string, else :class:`DependencyError`.

    Raises
    ------
    DependencyError
        ``"DOLFINx X found; fem_cell supports 0.5.2-0.11"`` (exit code 2 in the CLI).
    """
    v = _parse_version(version)
    if v < (0, 5, 2) or v[:2] > SUPPORTED[-1]:
        raise DependencyError(f"DOLFINx {version} found; fem_cell supports {_SUPPORTED_TEXT}")
    if v[:2] not in SUPPORTED:
        raise DependencyError(f"DOLFINx {version} found; fem_cell supports {_SUPPORTED_TEXT} "
                              "(0.5.2, 0.9, 0.10 and 0.11; not 0.6-0.8)")
    return v[:2]


_dolfinx = None


def import_dolfinx(pyvista: bool | None = None):
    """Import and return the ``dolfinx`` module, in the order the installations need.

    * ``dolfinx_solver`` first when it is installed (the PyPI wheel: it loads
      ``mpi4py.MPI`` before any binding and refuses a second petsc4py);
    * pyvista (VTK) before DOLFINx: the other order made every pyvista render
      abort (``std::bad_alloc`` in ``std::regex``);
    * the version is checked before any submodule is imported.

    Parameters
    ----------
    pyvista : bool, optional
        Import pyvista first. ``None`` (default): when pyvista is installed.

    Raises
    ------
    DependencyError
        DOLFINx is missing, or its version is not supported.
    """
    global _dolfinx
    if _dolfinx is not None:
        return _dolfinx
    if importlib.util.find_spec("dolfinx_solver") is not None:
        importlib.import_module("dolfinx_solver")
    if pyvista is None:
        pyvista = importlib.util.find_spec("pyvista") is not None
    if pyvista:
        try:
            import pyvista as _pv  # noqa: F401
        except ImportError:  # pragma: no cover - a broken optional install
            log.debug("pyvista not importable; DOLFINx imported without it")
    try:
        import dolfinx
    except ImportError as exc:
        raise DependencyError(f"DOLFINx not found ({exc}); fem_cell supports {_SUPPORTED_TEXT}") from exc
    check_version(dolfinx.__version__)
    for sub in ("dolfinx.fem", "dolfinx.fem.petsc", "dolfinx.geometry", "dolfinx.mesh", "dolfinx.io",
                "dolfinx.plot"):
        importlib.import_module(sub)
    _dolfinx = dolfinx
    return _dolfinx


dolfinx = import_dolfinx()
import ufl  # noqa: E402
from dolfinx import fem  # noqa: E402
from dolfinx.fem import petsc as _fem_petsc  # noqa: E402
from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402

#: ``(major, minor)`` of the installed DOLFINx.
DOLFINX_VERSION = check_version(dolfinx.__version__)
_V052 = DOLFINX_VERSION == (0, 5)  # the old API: no basix.ufl, no compile_form/create_form

if not _V052:
    import basix.ufl


# -- quiet JIT ---------------------------------------------------------------
class _BuildLogFilter(logging.Filter):
    """Turns the C compiler's log lines (distutils, on the root logger) into DEBUG records of ``log``."""

    def __init__(self, show: bool):
        super().__init__()
        self.show = show

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno >= logging.WARNING:
            return True
        if self.show:
            log.debug("build: %s", record.getMessage())
        return False


@contextlib.contextmanager
def _quiet_build():
    """Keep the form compiler's build log (INFO lines of cffi/distutils on the root logger) at DEBUG.

    cffi sets the root logger's threshold to 0 while it compiles, so every
    ``x86_64-linux-gnu-gcc ...`` line would reach the user's console; the
    filter drops them unless DEBUG was enabled before the build started.
    """
    flt = _BuildLogFilter(log.isEnabledFor(logging.DEBUG))
    root = logging.getLogger()
    root.addFilter(flt)
    try:
        yield
    finally:
        root.removeFilter(flt)


def jit_options() -> dict[str, Any]:
    """JIT options: the project's cache folder."""
    return {"cache_dir": str(_runtime.cache_dir())}


# -- forms -------------------------------------------------------------------
#: UFL signature -> the form compiled once in this process.
_COMPILED: dict[str, Any] = {}


def _form_mesh(ufl_form: Any):
    """The DOLFINx mesh a UFL form integrates over (from its arguments or coefficients)."""
    for obj in list(ufl_form.arguments()) + list(ufl_form.coefficients()):
        V = obj.ufl_function_space()
        if hasattr(V, "mesh"):
            return V.mesh
    domain = ufl_form.ufl_domain()
    if _V052:
        return domain.ufl_cargo()
    # No argument or coefficient (a measure on the mesh only): the domain's cargo is the C++ mesh on 0.9+.
    return dolfinx.mesh.Mesh(domain.ufl_cargo(), domain)


def form(ufl_form: Any):
    """A DOLFINx form of ``ufl_form``, its kernels compiled once per process.

    The compiled form is kept under the UFL signature of ``ufl_form`` (which
    names its structure, elements and integrals, not its data), so the same
    expression on a new mesh only binds the new spaces, coefficients and
    constants to the kernels: on 0.9+ through ``fem.create_form`` of a
    ``fem.compile_form``; on 0.5.2, which has neither, through the form class
    that 0.5.2's own ``fem.form`` builds. :func:`rebind` does the same without
    UFL (not even the signature) for a form made here.

    Parameters
    ----------
    ufl_form : ufl.Form
        A form on one mesh, without subdomain data (``dx``, ``ds`` over all).
    """
    if any(i.subdomain_data() is not None for i in ufl_form.integrals()):
        raise ValueError("dolfinx_compat.form: forms with subdomain data are not supported")
    key = ufl_form.signature()
    compiled = _COMPILED.get(key)
    if compiled is None:
        with _quiet_build():
            if _V052:
                # 0.5.2: no compile_form; its fem.form compiles through this same call
                compiled = dolfinx.jit.ffcx_jit(MPI.COMM_SELF, ufl_form,
                                                form_compiler_params={"scalar_type": "double"},
                                                jit_params=jit_options())
            else:
                compiled = fem.compile_form(MPI.COMM_SELF, ufl_form,
                                            form_compiler_options={"scalar_type": PETSc.ScalarType},
                                            jit_options=jit_options())
        _COMPILED[key] = compiled
        log.debug("compiled form %s", key[:12])
    coeffs, consts = tuple(ufl_form.coefficients()), tuple(ufl_form.constants())
    spaces = [a.ufl_function_space() for a in ufl_form.arguments()]
    out = _bind(compiled, spaces, coeffs, consts, _form_mesh(ufl_form))
    out._fem_cell_layout = (compiled, coeffs, consts)
    return out


def form_coefficients(fm: Any) -> tuple:
    """The coefficients a form from :func:`form` was made with, in the order :func:`rebind` takes them."""
    return fm._fem_cell_layout[1]


def form_constants(fm: Any) -> tuple:
    """The constants a form from :func:`form` was made with, in the order :func:`rebind` takes them."""
    return fm._fem_cell_layout[2]


def rebind(template: Any, spaces: list, coefficients: Sequence[Any], constants: Sequence[Any], mesh: Any):
    """The compiled kernels of ``template`` (a form from :func:`form`) on other spaces and data.

    No UFL at all: ``coefficients`` and ``constants`` correspond one to one to
    :func:`form_coefficients` / :func:`form_constants` of ``template``, the
    argument ``spaces`` are in argument order, ``mesh`` is the mesh they live on.
    """
    return _bind(template._fem_cell_layout[0], list(spaces), tuple(coefficients), tuple(constants), mesh)


#: :func:`rebind` works on every supported version.
CAN_REBIND = True


def _bind(compiled: Any, spaces: list, coeffs: tuple, consts: tuple, mesh: Any):
    """A form of the compiled kernels on these spaces, coefficients and constants (UFL's canonical order)."""
    if _V052:
        return _bind_052(compiled, spaces, coeffs, consts, mesh)
    # Equal signatures: the coefficients and constants correspond in their canonical (count) order.
    cmap = dict(zip(compiled.ufl_form.coefficients(), coeffs))
    kmap = dict(zip(compiled.ufl_form.constants(), consts))
    return fem.create_form(compiled, spaces, mesh, {}, cmap, kmap)


if _V052:
    # DOLFINx 0.5.2 has no compile_form/create_form, and its public fem.form hashes the UFL form and looks
    # the module up on disk on every call (benchmarks/bench_forms.py measures both). The kernels compiled
    # once are bound to a new mesh's objects with the class 0.5.2's fem.form itself instantiates.
    _Form052 = type("Form", (fem.forms.FormMetaClass, dolfinx.cpp.fem.Form_float64), {})

    def _bind_052(compiled: Any, spaces: list, coeffs: tuple, consts: tuple, mesh: Any):
        ufcx_form, module, code = compiled
        cpp_coeffs = [coeffs[ufcx_form.original_coefficient_position[i]]._cpp_object
                      for i in range(ufcx_form.num_coefficients)]
        IT = dolfinx.cpp.fem.IntegralType
        subs = {IT.cell: None, IT.exterior_facet: None, IT.interior_facet: None, IT.vertex: None}
        return _Form052(ufcx_form, [V._cpp_object for V in spaces], cpp_coeffs, [c._cpp_object for c in consts],
                        subs, getattr(mesh, "_mesh", mesh), module.ffi, code)


# -- spaces and meshes -------------------------------------------------------
#: (family, degree, cell) -> the element: 0.9+ a basix.ufl element; 0.5.2 (ufl element, ufcx element, ufcx
#: dofmap, cffi module).
_ELEMENTS: dict[tuple, tuple] = {}


def function_space(mesh: Any, family: str = "Lagrange", degree: int = 1):
    """Scalar Lagrange (or ``family``) space of ``degree`` on ``mesh``."""
    if not _V052:
        # the element built once: functionspace(mesh, (family, degree)) makes a new one on every call
        key = (family, int(degree), mesh.topology.cell_name())
        el = _ELEMENTS.get(key)
        if el is None:
            el = _ELEMENTS[key] = basix.ufl.element(family, key[2], int(degree))
        return fem.functionspace(mesh, el)
    # DOLFINx 0.5.2: the element is compiled by FFCx, and fem.FunctionSpace looks it up in the JIT cache on
    # every call (benchmarks/bench_forms.py); the element compiled once builds the dofmap of a new mesh.
    cell = mesh.ufl_cell()
    key = (family, int(degree), str(cell))
    entry = _ELEMENTS.get(key)
    if entry is None:
        ufl_element = ufl.FiniteElement(family, cell, degree)
        with _quiet_build():
            (ufcx_element, ufcx_dofmap), module, _ = dolfinx.jit.ffcx_jit(mesh.comm, ufl_element,
                                                                          jit_params=jit_options())
        entry = _ELEMENTS[key] = (ufl_element, ufcx_element, ufcx_dofmap, module)
    ufl_element, ufcx_element, ufcx_dofmap, module = entry
    ffi, cpp = module.ffi, dolfinx.cpp
    cpp_element = cpp.fem.FiniteElement(ffi.cast("uintptr_t", ffi.addressof(ufcx_element)))
    dofmap = cpp.fem.create_dofmap(mesh.comm, ffi.cast("uintptr_t", ffi.addressof(ufcx_dofmap)), mesh.topology,
                                   cpp_element)
    cppV = cpp.fem.FunctionSpace(getattr(mesh, "_mesh", mesh), cpp_element, dofmap)
    return fem.FunctionSpace(mesh, ufl_element, cppV=cppV)


def element_degree(V: Any) -> int:
    """Polynomial degree of the (scalar) element of ``V``."""
    e = V.ufl_element()
    return int(e.degree() if _V052 else e.degree)


def cell_dofs(V: Any) -> NDArray[np.int32]:
    """``(num_cells, dofs_per_cell)`` dof indices of ``V``."""
    dm = V.dofmap.list
    return np.asarray(dm.array if _V052 else dm).reshape(V.mesh.topology.index_map(V.mesh.topology.dim).size_local,
                                                       -1)


def geometry_degree(mesh: Any) -> int:
    """Degree of the coordinate element of ``mesh`` (1 straight, 2 curved)."""
    g = mesh.geometry
    return int((g.cmaps[0] if DOLFINX_VERSION >= (0, 11) else g.cmap).degree)


def geometry_dofmap(mesh: Any) -> NDArray[np.int32]:
    """``(num_cells, nodes_per_cell)`` geometry node indices of ``mesh``."""
    g = mesh.geometry
    if _V052:
        return g.dofmap.array.reshape(mesh.topology.index_map(mesh.topology.dim).size_local, -1)
    return g.dofmaps[0] if DOLFINX_VERSION >= (0, 11) else g.dofmap


_COORD_ELEMENTS: dict[int, Any] = {}


def _coordinate_domain(degree: int):
    """A new ``ufl.Mesh`` (each DOLFINx mesh keeps its own) with the vector Lagrange coordinate element."""
    el = _COORD_ELEMENTS.get(degree)
    if el is None:
        if _V052:
            el = ufl.VectorElement("Lagrange", ufl.triangle, degree)
        else:
            el = basix.ufl.element("Lagrange", "triangle", degree, shape=(2,))
        _COORD_ELEMENTS[degree] = el
    return ufl.Mesh(el)


def mesh_from_arrays(cells: NDArray[np.int64], x: NDArray[np.float64], degree: int = 1, comm=MPI.COMM_SELF,
                     serial: bool = True):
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
    serial : bool
        On one process, skip the partitioning (0.5.2's default builds the dual graph and calls the graph
        partitioner even then; 0.9+ skips it by itself, so there this changes nothing). ``False`` is DOLFINx's
        default path (``benchmarks/bench_meshing.py`` compares the two).
    """
    domain = _coordinate_domain(degree)
    x = np.ascontiguousarray(x[:, :2], dtype=np.float64)
    cells = np.ascontiguousarray(cells, dtype=np.int64)
    if _V052:
        # 0.5.2's create_mesh first tries the bare array, and its TypeError (whose message prints both
        # arrays) cost more than the mesh: pass an adjacency list.
        adj = dolfinx.graph.create_adjacencylist(cells)
        if comm.size == 1 and serial:  # a serial mesh: no dual graph, no graph partitioner, no ghosts
            return dolfinx.mesh.create_mesh(comm, adj, x, domain, ghost_mode=dolfinx.mesh.GhostMode.none,
                                            partitioner=_serial_partitioner_052)
        return dolfinx.mesh.create_mesh(comm, adj, x, domain)
    # 0.9+: create_mesh partitions only when comm.size > 1
    if DOLFINX_VERSION >= (0, 10):
        return dolfinx.mesh.create_mesh(comm, cells, domain, x)
    return dolfinx.mesh.create_mesh(comm, cells, x, domain)


def _serial_partitioner_052(comm, nparts, tdim, cells, ghost_mode):
    """Every cell to rank 0 (DOLFINx 0.5.2's default builds the dual graph and calls the graph partitioner)."""
    return dolfinx.cpp.graph.AdjacencyList_int32(np.zeros(cells.num_nodes, dtype=np.int32))


def gmsh_triangle_perm(num_nodes: int) -> NDArray[np.int64]:
    """Permutation from gmsh's triangle node order to DOLFINx's (3 or 6 nodes)."""
    if DOLFINX_VERSION >= (0, 10):
        from dolfinx.io import gmsh as gmshio
    else:
        from dolfinx.io import gmshio
    return np.asarray(gmshio.cell_perm_array(dolfinx.mesh.CellType.triangle, num_nodes))


def exterior_facets(mesh: Any) -> NDArray[np.int32]:
    """Indices of the boundary facets (creates facet-cell connectivity)."""
    tdim = mesh.topology.dim
    mesh.topology.create_connectivity(tdim - 1, tdim)
    return dolfinx.mesh.exterior_facet_indices(mesh.topology)


def boundary_dofs(V: Any, facets: NDArray[np.int32]) -> NDArray[np.int32]:
    """Degrees of freedom of ``V`` on the given facets."""
    return fem.locate_dofs_topological(V, V.mesh.topology.dim - 1, facets)


def dirichletbc(value: float, dofs: NDArray[np.int32], V: Any):
    """A Dirichlet condition ``u = value`` at ``dofs`` of ``V``."""
    value = PETSc.ScalarType(value)
    if _V052:
        # DOLFINx 0.5.2 tries the Python space first and catches the (slow) TypeError: pass the C++ space.
        return fem.dirichletbc(value, dofs, V._cpp_object)
    return fem.dirichletbc(value, dofs, V)


# -- points and transfer -----------------------------------------------------
def bb_tree(mesh: Any):
    """Bounding-box tree of the cells of ``mesh``."""
    tdim = mesh.topology.dim
    if _V052:
        return dolfinx.geometry.BoundingBoxTree(mesh, tdim)
    return dolfinx.geometry.bb_tree(mesh, tdim)


def _points3(points: NDArray[np.float64]) -> NDArray[np.float64]:
    pts = np.zeros((len(points), 3))
    pts[:, : points.shape[1]] = points
    return pts


def locate_cells(mesh: Any, tree: Any, points: NDArray[np.float64]) -> NDArray[np.int32]:
    """For each point the index of one cell containing it, or -1.

    Parameters
    ----------
    points : (N, 2) or (N, 3) float array
    """
    pts = _points3(points)
    if _V052:
        cand = dolfinx.geometry.compute_collisions(tree, pts)
    else:
        cand = dolfinx.geometry.compute_collisions_points(tree, pts)
    coll = dolfinx.geometry.compute_colliding_cells(mesh, cand, pts)
    offsets = coll.offsets
    found = offsets[1:] > offsets[:-1]
    cells = np.full(len(pts), -1, dtype=np.int32)
    cells[found] = coll.array[offsets[:-1][found]]
    return cells


def eval_function(u: Any, points: NDArray[np.float64], cells: NDArray[np.int32]) -> NDArray[np.float64]:
    """Values of a scalar function at points inside the given cells (``cells >= 0``)."""
    return u.eval(_points3(points), cells).reshape(-1)


def interpolate_nonmatching(targets: Sequence[Any], sources: Sequence[Any], outside: float) -> int:
    """Interpolate functions from one mesh into functions on another; ``outside`` where the old mesh is not.

    Parameters
    ----------
    targets : sequence of dolfinx.fem.Function
        On the new mesh, all in one space.
    sources : sequence of dolfinx.fem.Function
        On the old mesh (one space), ``sources[i]`` into ``targets[i]``.
    outside : float
        The value at the new interpolation points that lie outside the old mesh
        (fem_cell's rule for a growing cell: ``b = b0`` there).

    Returns
    -------
    int
        Number of new dofs outside the old mesh.
    """
    if not targets:
        return 0
    V, V0 = targets[0].function_space, sources[0].function_space
    omesh = V0.mesh
    # Which new dof points lie outside the old mesh: DOLFINx's interpolation extrapolates from the closest
    # cell to points near (in the bounding box of) the old mesh, so fem_cell's rule needs the exact test.
    pts = V.tabulate_dof_coordinates()[:, :2]
    cells = locate_cells(omesh, bb_tree(omesh), pts)
    inside = cells >= 0
    if _V052:
        # DOLFINx 0.5.2 has no interpolation between meshes: evaluate at the new dof points.
        for u, u0 in zip(targets, sources):
            vals = np.full(len(pts), float(outside))
            vals[inside] = eval_function(u0, pts[inside], cells[inside])
            u.x.array[: len(vals)] = vals
        return int((~inside).sum())
    tdim = V.mesh.topology.dim
    new_cells = np.arange(V.mesh.topology.index_map(tdim).size_local, dtype=np.int32)
    data = fem.create_interpolation_data(V, V0, new_cells)
    extra = {"tol": 1e-12, "maxit": 50} if DOLFINX_VERSION >= (0, 11) else {}
    for u, u0 in zip(targets, sources):
        u.interpolate_nonmatching(u0, new_cells, data, **extra)
        u.x.array[: len(pts)][~inside] = outside
    return int((~inside).sum())


# -- PETSc -------------------------------------------------------------------
def create_matrix(a: Any):
    """PETSc matrix with the sparsity of bilinear form ``a``."""
    return _fem_petsc.create_matrix(a)


def create_vector(L: Any):
    """PETSc vector for linear form ``L``."""
    if DOLFINX_VERSION >= (0, 10):
        return _fem_petsc.create_vector(L.function_spaces[0])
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
    _fem_petsc.set_bc(b, bcs, x0, scale)


# -- output ------------------------------------------------------------------
def vtk_mesh(obj: Any):
    """``(topology, cell_types, x)`` for ``pyvista.UnstructuredGrid`` of a mesh or function space."""
    if _V052:
        return dolfinx.plot.create_vtk_mesh(obj)
    return dolfinx.plot.vtk_mesh(obj)


def write_vtk(path: str, u: Any, t: float = 0.0) -> None:
    """Write function ``u`` on its own mesh at time ``t`` with DOLFINx's ``VTKFile`` (a one-step ``.pvd``).

    ``VTKFile`` writes the mesh of the function (any Lagrange degree, on
    straight or curved cells) with every step, so a series on changing
    meshes is one such file per mesh.
    """
    with vtk_file(path, "w", u.function_space.mesh.comm) as f:
        f.write_function(u, float(t))


def xdmf_file(path: str | Path, mode: str = "w", comm=MPI.COMM_SELF):
    """``dolfinx.io.XDMFFile`` (a context manager; a new mesh may be written per time step)."""
    return dolfinx.io.XDMFFile(comm, str(path), mode)


def vtk_file(path: str | Path, mode: str = "w", comm=MPI.COMM_SELF):
    """``dolfinx.io.VTKFile`` (``.pvd`` with one ``.vtu`` per write; takes P2 on a P1 mesh)."""
    return dolfinx.io.VTKFile(comm, str(path), mode)


#: DOLFINx was built with ADIOS2 (VTXWriter); not Debian 12's 0.5.2.
HAS_VTX = hasattr(dolfinx.io, "VTXWriter")


def vtx_writer(path: str | Path, functions: Sequence[Any], comm=MPI.COMM_SELF):
    """``dolfinx.io.VTXWriter`` of ``functions`` (one mesh per writer: make a new one per mesh).

    Raises
    ------
    RuntimeError
        This DOLFINx has no ADIOS2 (check :data:`HAS_VTX` first).
    """
    if not HAS_VTX:
        raise RuntimeError(f"DOLFINx {dolfinx.__version__} was built without ADIOS2: no VTXWriter")
    return dolfinx.io.VTXWriter(comm, str(path), list(functions))
