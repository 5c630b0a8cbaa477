"""Signed distance to closed polygons on the grid (initialisation of psi).

``psi`` is the exact Euclidean distance from each node to the nearest polygon
segment, negative inside. Inside/outside comes from the winding number
(Sunday's crossing rule), summed over the polygons, so that a hole (a
clockwise polygon inside a counter-clockwise one) is outside. Both are
computed in one compiled pass over the nodes; runs of consecutive segments
are skipped by a bounding-box test (exact: only boxes that cannot hold the
nearest point or cross the winding ray are skipped).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .grid import Grid

__all__ = ["signed_distance", "polygon_signed_distance"]


_CHUNK = 16  # consecutive segments per bounding box


@njit(cache=True)
def _sdist_kernel(px, py, ax, ay, bx, by):  # pragma: no cover - compiled
    """Signed distance of points to segments, negative where the winding number is non-zero.

    Segments come in polygon order, so runs of ``_CHUNK`` of them are compact; a run is skipped when its
    bounding box is farther than the best distance so far (seeded by the previous point's distance plus the
    step between the points) and, for the winding number, when the ray to +x cannot cross it.
    """
    n = px.shape[0]
    m = ax.shape[0]
    nc = (m + _CHUNK - 1) // _CHUNK
    cx0 = np.empty(nc)
    cx1 = np.empty(nc)
    cy0 = np.empty(nc)
    cy1 = np.empty(nc)
    for c in range(nc):
        s0 = c * _CHUNK
        s1 = min(s0 + _CHUNK, m)
        cx0[c] = min(ax[s0:s1].min(), bx[s0:s1].min())
        cx1[c] = max(ax[s0:s1].max(), bx[s0:s1].max())
        cy0[c] = min(ay[s0:s1].min(), by[s0:s1].min())
        cy1[c] = max(ay[s0:s1].max(), by[s0:s1].max())
    out = np.empty(n)
    prev = np.inf
    for k in range(n):
        x = px[k]
        y = py[k]
        if k > 0 and prev < np.inf:
            ub = prev + math.hypot(x - px[k - 1], y - py[k - 1])
            d2 = ub * ub
        else:
            d2 = np.inf
        wn = 0
        for c in range(nc):
            ddx = max(cx0[c] - x, 0.0, x - cx1[c])
            ddy = max(cy0[c] - y, 0.0, y - cy1[c])
            near = ddx * ddx + ddy * ddy <= d2
            ray = cy0[c] <= y and y <= cy1[c] and cx1[c] >= x
            if not (near or ray):
                continue
            for s in range(c * _CHUNK, min(c * _CHUNK + _CHUNK, m)):
                ex = bx[s] - ax[s]
                ey = by[s] - ay[s]
                wx = x - ax[s]
                wy = y - ay[s]
                if near:
                    ll = ex * ex + ey * ey
                    t = 0.0
                    if ll > 0.0:
                        t = (wx * ex + wy * ey) / ll
                        if t < 0.0:
                            t = 0.0
                        elif t > 1.0:
                            t = 1.0
                    dx = wx - t * ex
                    dy = wy - t * ey
                    dd = dx * dx + dy * dy
                    if dd < d2:
                        d2 = dd
                if ray:
                    # winding number (Sunday): upward crossing with the point left of the edge, downward right
                    cross = ex * wy - ey * wx
                    if ay[s] <= y:
                        if by[s] > y and cross > 0.0:
                            wn += 1
                    elif by[s] <= y and cross < 0.0:
                        wn -= 1
        d = math.sqrt(d2)
        prev = d
        out[k] = -d if wn != 0 else d
    return out


def _segments(polygons: Sequence[NDArray[np.float64]]) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    a = []
    for k, p in enumerate(polygons):
        p = np.asarray(p, dtype=float)
        if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3:
            raise ValueError(f"polygon {k} must be an (N, 2) array with N >= 3, got shape {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError(f"polygon {k} has non-finite vertices")
        if np.allclose(p[0], p[-1]):
            p = p[:-1]  # tolerate a repeated first vertex
        a.append(np.stack([p, np.roll(p, -1, axis=0)], axis=1))
    seg = np.concatenate(a)
    return (np.ascontiguousarray(seg[:, 0, 0]), np.ascontiguousarray(seg[:, 0, 1]),
            np.ascontiguousarray(seg[:, 1, 0]), np.ascontiguousarray(seg[:, 1, 1]))


def polygon_signed_distance(points: NDArray[np.float64], polygon) -> NDArray[np.float64]:
    """Signed distance of arbitrary ``(M, 2)`` points to a polygon (or a list of polygons)."""
    polys = [polygon] if isinstance(polygon, np.ndarray) and np.ndim(polygon) == 2 else list(polygon)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    return _sdist_kernel(np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1]), *_segments(polys))


def signed_distance(grid: Grid, polygon) -> NDArray[np.float64]:
    """Signed distance ``psi`` (negative inside) from the grid nodes to a closed curve.

    Parameters
    ----------
    grid : Grid
        The background grid.
    polygon : (N, 2) array or list of (N, 2) arrays
        Closed polygon(s) without the repeated first vertex (a repeated one is
        tolerated). Several polygons are combined by the winding number: a
        node is inside when its total winding number is non-zero, so give
        holes the opposite orientation of their outer boundary.

    Returns
    -------
    numpy.ndarray
        ``psi`` of shape ``(nx, ny)``; ``|psi|`` is the exact distance to the
        polygon's segments.
    """
    return polygon_signed_distance(grid.points(), polygon).reshape(grid.shape)
