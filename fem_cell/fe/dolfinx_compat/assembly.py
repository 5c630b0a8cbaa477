"""PETSc matrices and vectors of forms, and their assembly (the linear algebra of fem_cell's own Newton)."""

from __future__ import annotations

from typing import Any

from dolfinx.fem import petsc as _fem_petsc
from petsc4py import PETSc

from .version import DOLFINX_VERSION

__all__ = ["create_matrix", "create_vector", "assemble_matrix", "assemble_vector", "set_bc"]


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
