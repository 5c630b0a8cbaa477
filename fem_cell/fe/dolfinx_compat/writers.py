"""Output: the VTK topology for pyvista, and DOLFINx's file writers (XDMF, VTK, VTX)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from mpi4py import MPI

from .version import V052, dolfinx

__all__ = ["vtk_mesh", "write_vtk", "xdmf_file", "vtk_file", "vtx_writer", "HAS_VTX"]


def vtk_mesh(obj: Any):
    """``(topology, cell_types, x)`` for ``pyvista.UnstructuredGrid`` of a mesh or function space."""
    if V052:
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
