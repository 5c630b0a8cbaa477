"""Point location and evaluation of Lagrange functions on a straight-sided triangle mesh, built once per mesh.

Moving b from the previous mesh to the new one (every step) means evaluating the old P1/P2 function at
the new dofs. DOLFINx's route builds a bounding-box tree of the old mesh, collides the points with it,
tests the candidate cells (GJK) and evaluates through the element's basis, all from scratch for every
transfer. The meshes of consecutive steps overlap almost everywhere, and all that is needed per point is
its triangle and its barycentric coordinates, so :class:`CellLocator` keeps

* a uniform grid of square bins (side about the mean triangle size) listing the triangles whose
  bounding box meets each bin, and each triangle's inverse affine map, built once per mesh in one
  compiled pass;

and a query is one bin look-up and a few barycentric tests per point (compiled). Values follow from the
barycentric coordinates: P1 ``sum lambda_k u_k``; P2 ``lambda_k (2 lambda_k - 1)`` at the vertices and
``4 lambda_a lambda_b`` at the edge midpoints, in DOLFINx's local order (edge dof 3 + k opposite vertex k).
Curved (order-2 geometry) meshes are not affine per cell: use DOLFINx's point evaluation there.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from . import dolfinx_compat as compat

__all__ = ["CellLocator", "nearest_index"]

#: A point counts as inside a triangle when its barycentric coordinates are >= -EPS (points on shared
#: edges and the boundary, up to round-off).
EPS = 1e-10


@njit(cache=True)
def _affine(tri):  # pragma: no cover - compiled
    """Per triangle: vertex 0 and the inverse of [v1 - v0, v2 - v0] (rows: lambda_1, lambda_2)."""
    m = tri.shape[0]
    out = np.empty((m, 6))
    for c in range(m):
        x0, y0 = tri[c, 0, 0], tri[c, 0, 1]
        a, b = tri[c, 1, 0] - x0, tri[c, 2, 0] - x0
        cc, d = tri[c, 1, 1] - y0, tri[c, 2, 1] - y0
        det = a * d - b * cc
        out[c, 0], out[c, 1] = x0, y0
        out[c, 2], out[c, 3] = d / det, -b / det
        out[c, 4], out[c, 5] = -cc / det, a / det
    return out


@njit(cache=True)
def _bins(tri, x0, y0, inv, nbx, nby):  # pragma: no cover - compiled
    """CSR lists of the triangles whose bounding box meets each bin."""
    m = tri.shape[0]
    lo = np.empty((m, 2), dtype=np.int64)
    hi = np.empty((m, 2), dtype=np.int64)
    count = np.zeros(nbx * nby + 1, dtype=np.int64)
    for c in range(m):
        bx0 = min(tri[c, 0, 0], tri[c, 1, 0], tri[c, 2, 0])
        bx1 = max(tri[c, 0, 0], tri[c, 1, 0], tri[c, 2, 0])
        by0 = min(tri[c, 0, 1], tri[c, 1, 1], tri[c, 2, 1])
        by1 = max(tri[c, 0, 1], tri[c, 1, 1], tri[c, 2, 1])
        lo[c, 0] = max(int((bx0 - x0) * inv), 0)
        hi[c, 0] = min(int((bx1 - x0) * inv), nbx - 1)
        lo[c, 1] = max(int((by0 - y0) * inv), 0)
        hi[c, 1] = min(int((by1 - y0) * inv), nby - 1)
        for i in range(lo[c, 0], hi[c, 0] + 1):
            for j in range(lo[c, 1], hi[c, 1] + 1):
                count[i * nby + j + 1] += 1
    for k in range(nbx * nby):
        count[k + 1] += count[k]
    items = np.empty(count[-1], dtype=np.int64)
    fill = count[:-1].copy()
    for c in range(m):
        for i in range(lo[c, 0], hi[c, 0] + 1):
            for j in range(lo[c, 1], hi[c, 1] + 1):
                k = i * nby + j
                items[fill[k]] = c
                fill[k] += 1
    return count, items


@njit(cache=True)
def _locate(pts, aff, x0, y0, inv, nbx, nby, start, items, eps):  # pragma: no cover - compiled
    """Cell (or -1) and barycentric coordinates of each point; of several candidates, the most inside."""
    n = pts.shape[0]
    cells = np.full(n, -1, dtype=np.int32)
    lam = np.zeros((n, 3))
    for p in range(n):
        px, py = pts[p, 0], pts[p, 1]
        fi, fj = (px - x0) * inv, (py - y0) * inv
        if fi < 0.0 or fj < 0.0 or fi >= nbx or fj >= nby:
            continue
        k = int(fi) * nby + int(fj)
        best = -math.inf
        for q in range(start[k], start[k + 1]):
            c = items[q]
            dx, dy = px - aff[c, 0], py - aff[c, 1]
            l1 = aff[c, 2] * dx + aff[c, 3] * dy
            l2 = aff[c, 4] * dx + aff[c, 5] * dy
            l0 = 1.0 - l1 - l2
            worst = min(l0, l1, l2)
            if worst >= -eps and worst > best:
                best = worst
                cells[p] = c
                lam[p, 0], lam[p, 1], lam[p, 2] = l0, l1, l2
    return cells, lam


@njit(cache=True)
def _evaluate(u, dofs, cells, lam, degree):  # pragma: no cover - compiled
    n = cells.shape[0]
    out = np.empty(n)
    for p in range(n):
        c = cells[p]
        l0, l1, l2 = lam[p, 0], lam[p, 1], lam[p, 2]
        if degree == 1:
            out[p] = l0 * u[dofs[c, 0]] + l1 * u[dofs[c, 1]] + l2 * u[dofs[c, 2]]
        else:
            out[p] = (l0 * (2.0 * l0 - 1.0) * u[dofs[c, 0]] + l1 * (2.0 * l1 - 1.0) * u[dofs[c, 1]]
                      + l2 * (2.0 * l2 - 1.0) * u[dofs[c, 2]] + 4.0 * l1 * l2 * u[dofs[c, 3]]
                      + 4.0 * l0 * l2 * u[dofs[c, 4]] + 4.0 * l0 * l1 * u[dofs[c, 5]])
    return out


@njit(cache=True)
def _nodal_gradients(u, X, tri):  # pragma: no cover - compiled
    """Area-weighted average, at each vertex, of the P1 gradients of the triangles around it."""
    n = X.shape[0]
    G = np.zeros((n, 2))
    W = np.zeros(n)
    for c in range(tri.shape[0]):
        i0, i1, i2 = tri[c, 0], tri[c, 1], tri[c, 2]
        ax, ay = X[i1, 0] - X[i0, 0], X[i1, 1] - X[i0, 1]
        bx, by = X[i2, 0] - X[i0, 0], X[i2, 1] - X[i0, 1]
        det = ax * by - ay * bx
        d1, d2 = u[i1] - u[i0], u[i2] - u[i0]
        # det * gradient, and the weight |det|: the average is sum(|det| g) / sum(|det|)
        gx, gy = d1 * by - d2 * ay, -d1 * bx + d2 * ax
        sgn = 1.0 if det > 0 else -1.0
        for i in (i0, i1, i2):
            G[i, 0] += sgn * gx
            G[i, 1] += sgn * gy
            W[i] += abs(det)
    for i in range(n):
        if W[i] > 0:
            G[i, 0] /= W[i]
            G[i, 1] /= W[i]
    return G


@njit(cache=True)
def _evaluate_recovered(u, G, X, dofs, cells, lam):  # pragma: no cover - compiled
    """``sum_k lambda_k (u_k + G_k . (x - x_k) / 2)`` at ``x = sum_k lambda_k x_k``."""
    n = cells.shape[0]
    out = np.empty(n)
    for p in range(n):
        c = cells[p]
        px = lam[p, 0] * X[dofs[c, 0], 0] + lam[p, 1] * X[dofs[c, 1], 0] + lam[p, 2] * X[dofs[c, 2], 0]
        py = lam[p, 0] * X[dofs[c, 0], 1] + lam[p, 1] * X[dofs[c, 1], 1] + lam[p, 2] * X[dofs[c, 2], 1]
        v = 0.0
        for k in range(3):
            i = dofs[c, k]
            v += lam[p, k] * (u[i] + 0.5 * (G[i, 0] * (px - X[i, 0]) + G[i, 1] * (py - X[i, 1])))
        out[p] = v
    return out


class CellLocator:
    """Triangles and barycentric coordinates of points in a straight-sided P1 or P2 space's mesh.

    Parameters
    ----------
    V : dolfinx.fem.FunctionSpace
        Scalar Lagrange space of degree 1 or 2 on a mesh with straight (affine) triangles; the
        triangles are taken from the vertex dofs (local dofs 0, 1, 2), so the locator and the
        evaluation use one numbering.
    """

    def __init__(self, V: Any):
        degree = compat.element_degree(V)
        if degree not in (1, 2):
            raise ValueError(f"CellLocator: Lagrange degree 1 or 2 expected, got {degree}")
        if compat.geometry_degree(V.mesh) != 1:
            raise ValueError("CellLocator: the mesh has curved (order-2) cells; use DOLFINx's point evaluation")
        self.degree = degree
        nd = 3 if degree == 1 else 6
        self.dofs = np.ascontiguousarray(compat.cell_dofs(V), dtype=np.int64)
        X = self._X = np.ascontiguousarray(V.tabulate_dof_coordinates()[:, :2])
        self._boundary = None
        tri = np.ascontiguousarray(X[self.dofs[:, :3]])
        self.aff = _affine(tri)
        lo, hi = tri.reshape(-1, 2).min(axis=0), tri.reshape(-1, 2).max(axis=0)
        # bins about the size of a triangle: a handful of candidates per point
        side = math.sqrt(max(float(np.prod(hi - lo)), 1e-300) / len(tri)) * 1.5
        self.x0, self.y0, self.inv = float(lo[0]), float(lo[1]), 1.0 / side
        self.nbx = int((hi[0] - lo[0]) * self.inv) + 1
        self.nby = int((hi[1] - lo[1]) * self.inv) + 1
        self.start, self.items = _bins(tri, self.x0, self.y0, self.inv, self.nbx, self.nby)

    def locate(self, points: NDArray[np.float64]) -> tuple[NDArray[np.int32], NDArray[np.float64]]:
        """For each point its cell (``-1`` outside the mesh) and barycentric coordinates ``(N, 3)``."""
        pts = np.ascontiguousarray(np.asarray(points, dtype=float)[:, :2])
        return _locate(pts, self.aff, self.x0, self.y0, self.inv, self.nbx, self.nby, self.start, self.items, EPS)

    def nearest_boundary_cell(self, points: NDArray[np.float64]) -> tuple[NDArray[np.int32], NDArray[np.float64]]:
        """For points outside the mesh: the cell of the nearest boundary edge and the barycentric coordinates
        of the point in it (some negative: :meth:`evaluate` then extends that cell's polynomial outward).

        The boundary edges (those of one triangle only) and a k-d tree of their midpoints are built on the
        first call.
        """
        if self._boundary is None:
            from scipy.spatial import cKDTree

            tri = self.dofs[:, :3]
            edges = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
            owner = np.tile(np.arange(len(tri), dtype=np.int32), 3)
            key = np.sort(edges, axis=1)
            key = key[:, 0] * (int(key.max()) + 1) + key[:, 1]  # one integer per edge: a 1-D unique
            _, first, counts = np.unique(key, return_index=True, return_counts=True)
            once = first[counts == 1]
            mid = 0.5 * (self._X[edges[once, 0]] + self._X[edges[once, 1]])
            self._boundary = (cKDTree(mid), owner[once])
        tree, cell_of = self._boundary
        pts = np.asarray(points, dtype=float)[:, :2]
        cells = cell_of[tree.query(pts)[1]].astype(np.int32)
        a = self.aff[cells]
        dx, dy = pts[:, 0] - a[:, 0], pts[:, 1] - a[:, 1]
        l1 = a[:, 2] * dx + a[:, 3] * dy
        l2 = a[:, 4] * dx + a[:, 5] * dy
        return cells, np.column_stack([1.0 - l1 - l2, l1, l2])

    def evaluate(self, u: NDArray[np.float64], cells: NDArray[np.int32], lam: NDArray[np.float64]
                 ) -> NDArray[np.float64]:
        """Values of the function with dof values ``u`` at located points (all ``cells >= 0``)."""
        return _evaluate(np.ascontiguousarray(u, dtype=float), self.dofs, cells, lam, self.degree)

    def nodal_gradients(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(N, 2)``: at each vertex of a P1 space, the area-weighted mean gradient of its triangles."""
        if self.degree != 1:
            raise ValueError("CellLocator.nodal_gradients: P1 spaces only")
        return _nodal_gradients(np.ascontiguousarray(u, dtype=float), self._X, self.dofs)

    def evaluate_recovered(self, u: NDArray[np.float64], gradients: NDArray[np.float64],
                           cells: NDArray[np.int32], lam: NDArray[np.float64]) -> NDArray[np.float64]:
        r"""P1 values at located points, corrected by nodal gradients ``G`` (:meth:`nodal_gradients`).

        ``sum_k lambda_k (u_k + G_k . (x - x_k) / 2)``: with the exact gradients this is exact for
        quadratics (the interpolant's error ``1/2 sum_k lambda_k d_k^T H d_k``, ``d_k = x_k - x``, is
        cancelled by the gradients' ``-1/2 sum_k lambda_k d_k^T H d_k``), so a recovered gradient's error
        enters multiplied by the cell size.
        """
        if self.degree != 1:
            raise ValueError("CellLocator.evaluate_recovered: P1 spaces only")
        return _evaluate_recovered(np.ascontiguousarray(u, dtype=float), np.ascontiguousarray(gradients),
                                   self._X, self.dofs, cells, lam)


@njit(cache=True)
def nearest_index(candidates, points):  # pragma: no cover - compiled
    """For each point the index of its nearest candidate (squared distance, the first on a tie) and that
    squared distance: a brute-force search, cheaper than building a ``cKDTree`` per call for the few hundred
    candidates of a boundary (the same indices as its query where the nearest is unique)."""
    n, m = candidates.shape[0], points.shape[0]
    idx = np.empty(m, np.int64)
    d2 = np.empty(m)
    for q in range(m):
        px, py = points[q, 0], points[q, 1]
        best, jb = np.inf, 0
        for j in range(n):
            dx, dy = candidates[j, 0] - px, candidates[j, 1] - py
            d = dx * dx + dy * dy
            if d < best:
                best, jb = d, j
        idx[q], d2[q] = jb, best
    return idx, d2
