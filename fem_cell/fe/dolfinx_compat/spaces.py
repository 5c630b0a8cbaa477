"""Function spaces (the element built once per process), element degree, dofmaps, Dirichlet conditions."""

from __future__ import annotations

from typing import Any

import numpy as np
import ufl
from dolfinx import fem
from numpy.typing import NDArray
from petsc4py import PETSc

from .jit import jit_options, quiet_build
from .version import V052, dolfinx

if not V052:
    import basix.ufl

__all__ = ["function_space", "element_degree", "cell_dofs", "boundary_dofs", "dirichletbc"]

#: (family, degree, cell) -> the element: 0.9+ a basix.ufl element; 0.5.2 (ufl element, ufcx element, ufcx
#: dofmap, cffi module).
_ELEMENTS: dict[tuple, tuple] = {}


def function_space(mesh: Any, family: str = "Lagrange", degree: int = 1):
    """Scalar Lagrange (or ``family``) space of ``degree`` on ``mesh``."""
    if not V052:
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
        with quiet_build():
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
    return int(e.degree() if V052 else e.degree)


def cell_dofs(V: Any) -> NDArray[np.int32]:
    """``(num_cells, dofs_per_cell)`` dof indices of ``V``."""
    dm = V.dofmap.list
    return np.asarray(dm.array if V052 else dm).reshape(V.mesh.topology.index_map(V.mesh.topology.dim).size_local,
                                                       -1)


def boundary_dofs(V: Any, facets: NDArray[np.int32]) -> NDArray[np.int32]:
    """Degrees of freedom of ``V`` on the given facets."""
    return fem.locate_dofs_topological(V, V.mesh.topology.dim - 1, facets)


def dirichletbc(value: float, dofs: NDArray[np.int32], V: Any):
    """A Dirichlet condition ``u = value`` at ``dofs`` of ``V``."""
    value = PETSc.ScalarType(value)
    if V052:
        # DOLFINx 0.5.2 tries the Python space first and catches the (slow) TypeError: pass the C++ space.
        return fem.dirichletbc(value, dofs, V._cpp_object)
    return fem.dirichletbc(value, dofs, V)
