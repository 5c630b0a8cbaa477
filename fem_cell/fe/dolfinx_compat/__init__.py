"""The one adapter to DOLFINx's Python API: 0.5.2 (Debian 12), 0.9 (Debian 13), 0.10 and 0.11.

Every DOLFINx call whose name or signature differs between those versions
lives in this package, so that the rest of fem_cell reads the same on all of
them (``from fem_cell.fe import dolfinx_compat as compat``). The differences
handled (``../shared/spec/dolfinx_versions.md`` has the list), by module:

* :mod:`.version` -- the import itself: the PyPI wheel ``dolfinx-solver-real``
  needs ``import dolfinx_solver`` first; VTK (pyvista) must be loaded before
  DOLFINx; a version outside 0.5.2-0.11 is refused in one line;
* :mod:`.mesh` -- mesh from arrays (``create_mesh``'s arguments, the coordinate
  element: ``ufl.VectorElement`` / ``basix.ufl.element``), geometry degree and
  dofmap, boundary facets, gmsh's node order;
* :mod:`.spaces` -- function spaces, element degree, dofmaps, Dirichlet conditions;
* :mod:`.forms` -- forms, compiled once per process and found again by the UFL
  signature of the form (0.9+: ``fem.compile_form`` / ``fem.create_form``);
* :mod:`.interpolation` -- point location and evaluation, and interpolation
  between non-matching meshes (0.9+: ``fem.create_interpolation_data`` /
  ``Function.interpolate_nonmatching``; 0.5.2: point location and
  ``Function.eval``), with fem_cell's rule that points outside the old mesh
  take a given value;
* :mod:`.assembly` -- PETSc matrices, vectors and assembly;
* :mod:`.writers` -- the VTK topology for pyvista, and the file writers;
* :mod:`.jit` -- the JIT cache folder and a quiet first build.

Private DOLFINx names appear only in the branch of the one version that has
no public route, with that version in a comment.
"""

from __future__ import annotations

# first: DOLFINx imported in the order its installation needs (the other modules import from it)
from .version import DOLFINX_VERSION, SUPPORTED, check_version, dolfinx, import_dolfinx  # noqa: F401, I001

from mpi4py import MPI  # noqa: F401  (the adapter's communicator type, for callers)
from petsc4py import PETSc  # noqa: F401  (PETSc.ScalarType, for callers)

from .assembly import assemble_matrix, assemble_vector, create_matrix, create_vector, set_bc
from .forms import _COMPILED, CAN_REBIND, form, form_coefficients, form_constants, rebind  # noqa: F401
from .interpolation import bb_tree, eval_function, interpolate_nonmatching, locate_cells
from .jit import jit_options
from .mesh import exterior_facets, geometry_degree, geometry_dofmap, gmsh_triangle_perm, mesh_from_arrays
from .spaces import boundary_dofs, cell_dofs, dirichletbc, element_degree, function_space
from .writers import HAS_VTX, vtk_file, vtk_mesh, vtx_writer, write_vtk, xdmf_file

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
