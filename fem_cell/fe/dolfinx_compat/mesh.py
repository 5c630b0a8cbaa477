"""Meshes: a triangle mesh from cell-node arrays, its geometry's degree and dofmap, boundary facets, gmsh's
node order."""

from __future__ import annotations

from typing import Any

import numpy as np
import ufl
from mpi4py import MPI
from numpy.typing import NDArray

from .version import DOLFINX_VERSION, V052, dolfinx

if not V052:
    import basix.ufl

__all__ = ["geometry_degree", "geometry_dofmap", "mesh_from_arrays", "gmsh_triangle_perm", "exterior_facets"]


def geometry_degree(mesh: Any) -> int:
    """Degree of the coordinate element of ``mesh`` (1 straight, 2 curved)."""
    g = mesh.geometry
    return int((g.cmaps[0] if DOLFINX_VERSION >= (0, 11) else g.cmap).degree)


def geometry_dofmap(mesh: Any) -> NDArray[np.int32]:
    """``(num_cells, nodes_per_cell)`` geometry node indices of ``mesh``."""
    g = mesh.geometry
    if V052:
        return g.dofmap.array.reshape(mesh.topology.index_map(mesh.topology.dim).size_local, -1)
    return g.dofmaps[0] if DOLFINX_VERSION >= (0, 11) else g.dofmap


_COORD_ELEMENTS: dict[int, Any] = {}


def _coordinate_domain(degree: int):
    """A new ``ufl.Mesh`` (each DOLFINx mesh keeps its own) with the vector Lagrange coordinate element."""
    el = _COORD_ELEMENTS.get(degree)
    if el is None:
        if V052:
            # "equispaced" is what FFCx 0.5 writes into a coordinate element without a variant, in place, when
            # it compiles a form: given from the start, a form's signature (the JIT cache's key) is the same
            # before and after the first compile in a process, so that forms cached by another process are found
            el = ufl.VectorElement(ufl.FiniteElement("Lagrange", ufl.triangle, degree, variant="equispaced"))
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
    if V052:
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
