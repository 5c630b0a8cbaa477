"""Zero contour of psi as closed polygons (scikit-image marching squares).

``skimage.measure.find_contours`` interpolates linearly along grid edges, so
the vertices are sub-cell accurate (second order). This module maps its
``(row, col)`` output to ``(x, y)``, drops the repeated end point and
duplicate vertices, orients every polygon with ``psi < 0`` on its left
(outer boundaries counter-clockwise, holes clockwise) and sorts them by
enclosed area, largest first. :func:`contour_set` also reports the number of
components and holes (a topology change shows up there) and whether a
contour runs into the grid edge (the cell left the grid).

Linear interpolation puts the vertices of a curved contour ``O(h^2 kappa)`` off
it, and on a convex cell all on the same side: a signed distance is convex
along a grid line through a convex cell, so its chord's root lies inside, and
the polygon's area is biased low by a relative ``O((h kappa)^2)``.
:func:`refine_contour` moves each vertex along its grid line to the root of
the cubic through the four nearest nodes there, which is fourth order
(``tests/test_levelset_contour.py``).
"""

from __future__ import annotations

from typing import NamedTuple

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray
from skimage import measure

from .grid import Grid

__all__ = ["ContourSet", "contour_set", "zero_contours", "polygon_signed_area", "refine_contour", "CONTOUR_RULES"]

#: How the vertices of the zero contour are placed on their grid edges: ``"linear"`` (marching
#: squares' root of the linear interpolant) or ``"cubic"`` (:func:`refine_contour`).
CONTOUR_RULES = ("cubic", "linear")


class ContourSet(NamedTuple):
    """The zero contour of psi.

    Attributes
    ----------
    polygons : list of (N, 2) arrays
        Closed polygons (no repeated vertex), ``psi < 0`` on the left, largest first.
    areas : (K,) array
        Signed areas (positive for outer boundaries, negative for holes).
    n_components : int
        Number of outer boundaries (connected pieces of ``psi < 0``).
    n_holes : int
        Number of holes.
    touches_edge : bool
        Whether ``psi < 0`` reaches the grid edge (some contour was open).
    """

    polygons: list
    areas: NDArray[np.float64]
    n_components: int
    n_holes: int
    touches_edge: bool


def polygon_signed_area(p: NDArray[np.float64]) -> float:
    """Shoelace area, positive for counter-clockwise vertices."""
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _clean(p: NDArray[np.float64], tol: float) -> NDArray[np.float64]:
    if len(p) > 1 and np.all(np.abs(p[0] - p[-1]) <= tol):
        p = p[:-1]
    keep = np.ones(len(p), dtype=bool)
    keep[1:] = np.any(np.abs(np.diff(p, axis=0)) > tol, axis=1)
    p = p[keep]
    if len(p) > 1 and np.all(np.abs(p[0] - p[-1]) <= tol):
        p = p[:-1]
    return p


def contour_set(psi: NDArray[np.float64], grid: Grid, *, edge: str = "close") -> ContourSet:
    """All zero contours of ``psi`` with their topology.

    Parameters
    ----------
    psi : (nx, ny) array
        Level set, negative inside.
    grid : Grid
    edge : {"close", "raise"}
        What to do when ``psi < 0`` reaches the grid edge: ``"close"`` closes
        the contour along the edge (the region is clipped to the grid) and
        sets ``touches_edge``; ``"raise"`` raises ``ValueError``.
    """
    grid.check(psi, "psi")
    if edge not in ("close", "raise"):
        raise ValueError(f"edge must be 'close' or 'raise', got {edge!r}")
    psi = np.asarray(psi, dtype=float)
    touches = bool(np.any(psi[0, :] < 0) or np.any(psi[-1, :] < 0) or np.any(psi[:, 0] < 0) or np.any(psi[:, -1] < 0))
    if touches and edge == "raise":
        where = np.argwhere(np.pad(np.zeros((grid.nx - 2, grid.ny - 2), bool), 1, constant_values=True) & (psi < 0))[0]
        x, y = grid.x[where[0]], grid.y[where[1]]
        raise ValueError(f"the zero contour of psi reaches the grid edge near ({x:.4g}, {y:.4g}): "
                         "the cell left the grid (enlarge grid.extent or set grid.follow)")
    # the contours run through the cells with a corner at psi <= 0: marching squares on their bounding
    # box (one node wider) finds the same segments in the same order, without the cells far from the cell
    i0 = j0 = 0
    field = psi
    if touches:
        # a ring of positive ghost nodes closes the contours just outside the edge; clip them back onto it
        field = np.pad(psi, 1, constant_values=max(float(np.abs(psi).max()), grid.h))
        i0 = j0 = -1
    else:
        inside = psi <= 0.0
        rows = np.flatnonzero(inside.any(axis=1))
        cols = np.flatnonzero(inside.any(axis=0))
        if len(rows):
            i0, j0 = max(int(rows[0]) - 1, 0), max(int(cols[0]) - 1, 0)
            field = psi[i0:int(rows[-1]) + 2, j0:int(cols[-1]) + 2]
    tol = 1e-12 * grid.h
    polys, areas = [], []
    # positive_orientation="low": psi < 0 on the left in (i, j), and (i, j) -> (x, y) keeps orientation
    for c in measure.find_contours(field, 0.0, positive_orientation="low"):
        p = np.empty_like(c)
        p[:, 0] = grid.x0 + (c[:, 0] + i0) * grid.h
        p[:, 1] = grid.y0 + (c[:, 1] + j0) * grid.h
        if touches:
            x0, x1, y0, y1 = grid.extent
            p[:, 0] = np.clip(p[:, 0], x0, x1)
            p[:, 1] = np.clip(p[:, 1], y0, y1)
        p = _clean(p, tol)
        if len(p) < 3:
            continue
        a = polygon_signed_area(p)
        polys.append(np.ascontiguousarray(p))
        areas.append(a)
    order = np.argsort(-np.abs(np.asarray(areas)), kind="stable")
    polys = [polys[k] for k in order]
    areas = np.asarray(areas, dtype=float)[order] if areas else np.zeros(0)
    n_holes = int(np.sum(areas < 0))
    return ContourSet(polys, areas, len(polys) - n_holes, n_holes, touches)


def zero_contours(psi: NDArray[np.float64], grid: Grid, *, edge: str = "close") -> list[NDArray[np.float64]]:
    """Zero contours of ``psi`` as closed ``(N, 2)`` polygons, largest first.

    Outer boundaries are counter-clockwise, holes clockwise (``psi < 0`` is
    always on the left), so the signed areas add up to the cell area. See
    :func:`contour_set` for the component count and the ``edge`` option.
    """
    return contour_set(psi, grid, edge=edge).polygons


def refine_contour(poly: NDArray[np.float64], psi: NDArray[np.float64], grid: Grid) -> NDArray[np.float64]:
    """The vertices of a marching-squares polygon moved to the root of the cubic along their grid edge.

    Each vertex of :func:`contour_set` lies on a grid edge between two nodes of opposite sign. Along
    that grid line the cubic through the nodes ``k-1, k, k+1, k+2`` (``k, k+1`` the edge's ends) has
    one root in the edge for smooth psi; three Newton steps from the linear root find it. A vertex
    whose Newton iterate leaves the edge, or whose cubic does not change sign there (psi not smooth
    at the grid scale), keeps its linear root.

    Parameters
    ----------
    poly : (N, 2) array
        Vertices from :func:`contour_set` (on grid edges, off the grid's border).
    psi : (nx, ny) array
    grid : Grid

    Returns
    -------
    (N, 2) ndarray
        The moved vertices, in the same order.
    """
    grid.check(psi, "psi")
    poly = np.ascontiguousarray(poly, dtype=float)
    out = poly.copy()
    if len(poly):
        _refine(poly, np.ascontiguousarray(psi, dtype=float), grid.x0, grid.y0, grid.h, out)
    return out


@njit(cache=True, error_model="numpy")
def _refine(poly, psi, x0, y0, h, out):  # pragma: no cover - compiled
    """:func:`refine_contour` vertex by vertex (``error_model="numpy"``: a zero divisor gives inf/nan, which
    keeps the linear root as the vectorised form did)."""
    nx, ny = psi.shape
    for m in range(poly.shape[0]):
        u = (poly[m, 0] - x0) / h
        v = (poly[m, 1] - y0) / h
        vertical = abs(u - np.rint(u)) <= abs(v - np.rint(v))  # on a line x = const: y moves
        if vertical:
            fixed, free, n_free = u, v, ny
        else:
            fixed, free, n_free = v, u, nx
        line = int(np.rint(fixed))
        k = min(max(int(math.floor(free)), 1), n_free - 3)
        if vertical:
            f0, f1, f2, f3 = psi[line, k - 1], psi[line, k], psi[line, k + 1], psi[line, k + 2]
        else:
            f0, f1, f2, f3 = psi[k - 1, line], psi[k, line], psi[k + 1, line], psi[k + 2, line]
        # the Lagrange cubic through (-1, f0), (0, f1), (1, f2), (2, f3), as c0 + c1 x + c2 x^2 + c3 x^3
        c1 = -f0 / 3.0 - f1 / 2.0 + f2 - f3 / 6.0
        c2 = 0.5 * (f0 + f2) - f1
        c3 = (f3 - f0) / 6.0 + 0.5 * (f1 - f2)
        x = free - k
        for _ in range(3):
            x = x - (f1 + x * (c1 + x * (c2 + x * c3))) / (c1 + x * (2.0 * c2 + 3.0 * c3 * x))
        if np.isfinite(x) and x >= 0.0 and x <= 1.0 and f1 * f2 <= 0.0:
            if vertical:
                out[m, 1] = y0 + (k + x) * h
            else:
                out[m, 0] = x0 + (k + x) * h
