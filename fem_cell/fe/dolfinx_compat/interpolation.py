"""Point location and evaluation, and interpolation between non-matching meshes (fem_cell's rule: points
outside the old mesh take a given value)."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from dolfinx import fem
from numpy.typing import NDArray

from .version import DOLFINX_VERSION, V052, dolfinx

__all__ = ["bb_tree", "locate_cells", "eval_function", "interpolate_nonmatching"]


def bb_tree(mesh: Any):
    """Bounding-box tree of the cells of ``mesh``."""
    tdim = mesh.topology.dim
    if V052:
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
    if V052:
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
    if V052:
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
