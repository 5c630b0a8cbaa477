r"""Moving the cell mesh with the boundary between remeshes (arbitrary Lagrangian-Eulerian).

Remeshing every step moves b between unrelated meshes every step (:mod:`fem_cell.fe.transfer`); between
two steps the boundary moves by ``V dt``, a fraction of a triangle. :class:`MovingMesh` instead keeps the
mesh's topology and moves its nodes:

* **boundary nodes** onto the new boundary spline, at uniform arc length ``s_i = s_0 + i L / M`` (M nodes,
  L the new length), with the phase ``s_0`` the circular mean of ``sigma_i - i L / M`` over the nodes'
  closest points ``sigma_i`` on the new spline: a translating or slowly deforming boundary carries its
  nodes along instead of letting them slide towards its rear;
* **interior nodes** by the discrete harmonic extension of the boundary displacement from the mesh as
  gmsh made it (``K_II d_I = -K_IB d_B``, K the P1 stiffness on that mesh, factorised once): a
  translation moves the mesh rigidly, since linear functions are discrete harmonic.

b keeps its nodal values; the time derivative along the moving nodes is
``db/dt|_x = (a0 b + a1 b^n + a2 b^{n-1}) / dt - w . grad b``, with the node velocity ``w`` from the same
BDF weights (:class:`fem_cell.fe.actin.ActinSolver`). A remesh (gmsh and the transfer) happens when the
moved mesh would leave the bounds of :class:`MeshBounds`: a triangle's area or shape too far from the
generated mesh's, or the boundary spacing too far from the mesh size.

Straight-sided (order-1) meshes only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from numba import njit
from numpy.typing import NDArray
from scipy.sparse.linalg import splu
from scipy.spatial import cKDTree

from . import dolfinx_compat as compat
from .locate import nearest_index
from .meshing import CellMesh, ResampledBoundary

__all__ = ["MovingMesh", "MeshBounds", "Placed", "closest_arclength", "p1_stiffness"]


@dataclass(frozen=True)
class MeshBounds:
    """When a moved mesh is given up for a new one.

    Attributes
    ----------
    area_ratio : float
        Each triangle's area stays within ``[1 / area_ratio, area_ratio]`` of its generated area.
    quality_ratio : float
        Each triangle's shape quality ``4 sqrt(3) A / sum l^2`` (1 equilateral) stays above
        ``quality_ratio`` times its generated value.
    spacing : float
        The boundary spacing ``L / M`` stays within ``[1 / spacing, spacing]`` of the generated one.
    """

    area_ratio: float = 1.5
    quality_ratio: float = 0.7
    spacing: float = 1.25


class Placed(NamedTuple):
    """A moved mesh: geometry node positions and the boundary they put on the new spline."""

    x: NDArray[np.float64]
    cell_mesh: CellMesh


def p1_stiffness(x: NDArray[np.float64], tri: NDArray[np.int64]) -> sp.csr_matrix:
    """The P1 Laplacian stiffness matrix of the triangles ``tri`` on nodes ``x``."""
    p = x[tri]  # (m, 3, 2)
    e = np.stack([p[:, 2] - p[:, 1], p[:, 0] - p[:, 2], p[:, 1] - p[:, 0]], axis=1)  # edge opposite each vertex
    area = 0.5 * np.abs(e[:, 1, 0] * e[:, 2, 1] - e[:, 1, 1] * e[:, 2, 0])
    local = np.einsum("mid,mjd->mij", e, e) / (4.0 * area)[:, None, None]
    rows = np.repeat(tri, 3, axis=1).ravel()
    cols = np.tile(tri, (1, 3)).ravel()
    n = len(x)
    return sp.csr_matrix((local.ravel(), (rows, cols)), shape=(n, n))


@njit(cache=True)
def _areas_quality(x, tri):  # pragma: no cover - compiled
    """Signed area and shape quality ``4 sqrt(3) A / sum l^2`` of each triangle ``tri`` on nodes ``x``."""
    m = tri.shape[0]
    area = np.empty(m)
    quality = np.empty(m)
    q0 = 4.0 * math.sqrt(3.0)
    for t in range(m):
        i, j, k = tri[t, 0], tri[t, 1], tri[t, 2]
        ax, ay = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1]
        bx, by = x[k, 0] - x[j, 0], x[k, 1] - x[j, 1]
        cx, cy = x[i, 0] - x[k, 0], x[i, 1] - x[k, 1]
        a = 0.5 * (ax * (-cy) - ay * (-cx))
        l2 = (ax * ax + ay * ay) + (bx * bx + by * by) + (cx * cx + cy * cy)
        area[t] = a
        quality[t] = q0 * a / l2
    return area, quality


def closest_arclength(rb: ResampledBoundary, points: NDArray[np.float64], iterations: int = 3
                      ) -> NDArray[np.float64]:
    """Arc length on the spline of ``rb`` of the closest point to each of ``points``.

    The nearest of ``8 M`` samples, then Newton on ``(S(s) - x) . S'(s) = 0``.
    """
    L = rb.length
    nf = 8 * max(len(rb.points), 16)
    sf = np.arange(nf) * (L / nf)
    s = sf[nearest_index(rb.spline(sf), np.ascontiguousarray(points, dtype=float))[0]]
    for _ in range(iterations):
        v = rb.spline.derivatives(s, 2)
        d, d1, d2 = v[0] - points, v[1], v[2]
        g = (d * d1).sum(1)
        gp = (d1 * d1).sum(1) + (d * d2).sum(1)
        s = s - g / np.where(gp > 0, gp, 1.0)
    return np.mod(s, L)


class MovingMesh:
    """A gmsh cell mesh whose nodes follow the boundary (module docstring).

    Parameters
    ----------
    cell_mesh : CellMesh
        As :func:`fem_cell.fe.meshing.mesh_polygon` made it (order 1).
    bounds : MeshBounds
        When :meth:`place` gives up.
    """

    def __init__(self, cell_mesh: CellMesh, bounds: MeshBounds = MeshBounds()):
        if cell_mesh.order != 1:
            raise ValueError("MovingMesh: straight-sided (order-1) meshes only")
        msh = cell_mesh.mesh
        self.cell_mesh, self.bounds = cell_mesh, bounds
        self.x0 = msh.geometry.x[:, :2].copy()
        self.tri = np.asarray(compat.geometry_dofmap(msh), dtype=np.int64)
        dist, self.bnodes = cKDTree(self.x0).query(cell_mesh.boundary)
        if dist.max() > 1e-10 or len(np.unique(self.bnodes)) != len(self.bnodes):
            raise RuntimeError("MovingMesh: the boundary polygon's vertices are not the mesh's boundary nodes")
        inner = np.ones(len(self.x0), dtype=bool)
        inner[self.bnodes] = False
        self.inner = np.flatnonzero(inner)
        K = p1_stiffness(self.x0, self.tri).tocsc()
        self._KIB = K[self.inner][:, self.bnodes]
        self._lu = splu(K[self.inner][:, self.inner].tocsc())
        self.area0, self.quality0 = _areas_quality(self.x0, self.tri)
        self.spacing0 = cell_mesh.resampled.length / len(self.bnodes)

    def place(self, rb: ResampledBoundary, start: NDArray[np.float64] | None = None) -> Placed | None:
        """The mesh moved onto the boundary ``rb``; ``None`` out of bounds.

        ``start``: the node positions it moves from (those of the last accepted step, i.e. the solver's
        ``level_positions()[0]``); default the generated mesh's.
        """
        M, L = len(self.bnodes), rb.length
        bo = self.bounds
        if not (1.0 / bo.spacing <= (L / M) / self.spacing0 <= bo.spacing):
            return None
        sigma = closest_arclength(rb, (self.x0 if start is None else start)[self.bnodes])
        step = L / M
        phase = 2.0 * math.pi * (sigma - np.arange(M) * step) / L
        s0 = L / (2.0 * math.pi) * math.atan2(np.sin(phase).mean(), np.cos(phase).mean())
        s = np.mod(s0 + np.arange(M) * step, L)
        xb = rb.spline(s)
        dB = xb - self.x0[self.bnodes]
        x = self.x0.copy()
        x[self.bnodes] = xb
        x[self.inner] += self._lu.solve(-(self._KIB @ dB))
        area, quality = _areas_quality(x, self.tri)
        ratio = area / self.area0
        if ratio.min() < 1.0 / bo.area_ratio or ratio.max() > bo.area_ratio or (
                (quality / self.quality0).min() < bo.quality_ratio):
            return None
        s_mid = np.mod(s + 0.5 * step, L)
        arclength = np.empty(2 * M)
        arclength[0::2], arclength[1::2] = s, s_mid
        moved = ResampledBoundary(xb, rb.spline(s_mid), L, rb.spline, arclength)
        cm = self.cell_mesh
        return Placed(x, CellMesh(cm.mesh, cm.facets, xb, 0.5 * (xb + np.roll(xb, -1, axis=0)), 1, cm.size, moved))
