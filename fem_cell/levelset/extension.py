"""Extension of a boundary speed to the grid nodes near the interface.

The FE solver knows V_n at boundary points (the vertices of the polygon it
meshed); the level set needs it at grid nodes. Each node in the band takes
the value at its closest point on the boundary polygon: the nearest boundary
vertex is found, the node is projected onto the two polygon edges at that
vertex, and the value is read at the foot point along the nearer edge. The
result is constant along the normals of the boundary (``grad V . n = 0``, the
natural extension).

How the value is read along the edge matters for a moving cell. Linear
interpolation between the edge's vertices (``interpolation="linear"``) is
second order in the vertex spacing ``ds``, and its error has a sign: a value
that varies along the boundary like ``cos(phi)`` (the protrusion term, which
translates the cell) loses ``(kappa ds)^2 / 12`` of its amplitude on average,
so the cell crawls slower by that fraction (at ``ds = h = 1/30`` on the paper's
cell, 5e-4 of its speed: the flux-free circle's settled speed error, and most of
the FE run's). The default, ``"cubic"``, is the Lagrange cubic through the edge's
two vertices and their outer neighbours in chord length: the foot point on the
chord is the curve's to ``O(ds^3)`` in arc length, and the value's error is
third order on the boundary with no bias of that kind (``tests/test_levelset_extension.py``).

The nearest vertex is found by a compiled sweep (numba) over the vertices
sorted by x: from the query's x position outwards in both directions until
``dx^2`` exceeds the best squared distance so far. It is exact (the same
vertex as a ``scipy.spatial.cKDTree`` query, up to exact ties) and, fused
with the edge projection, cheaper than the tree query plus a numpy
projection (measured in docs/performance.md). Where the boundary runs across
the query's column (the previous nearest vertex lies more above or below the
query than beside it) a sweep over the vertices sorted by y meets fewer of
them; it returns the x sweep's vertex, ties included, so the values do not
depend on which sweep ran. :func:`closest_on_nodes` runs the search over the
nodes of a grid mask without a query array (the narrow band's extension).

Why not ``skfmm.extension_velocities``: it extends values given at grid
nodes next to the interface, so the boundary values would first have to be
interpolated to those nodes (an extra first-order step), and it marches
over the whole grid; the closest-point query uses the boundary data
directly.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .grid import Grid

__all__ = ["extend_from_boundary", "closest_point_values", "closest_on_nodes", "INTERPOLATIONS"]

#: How the value is read along the boundary at the closest point: by the cubic through the nearer edge's
#: two vertices and their outer neighbours, or linearly between the two.
INTERPOLATIONS = ("cubic", "linear")


def _check_interpolation(interpolation: str) -> None:
    if interpolation not in INTERPOLATIONS:
        raise ValueError(f"interpolation must be one of {INTERPOLATIONS}, got {interpolation!r}")


def _as_polygons(points, values) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Concatenate polygon(s) and value(s); return pts, vals, prev and next vertex indices."""
    if isinstance(points, np.ndarray) and points.ndim == 2:
        points, values = [points], [values]
    points, values = list(points), list(values)
    if len(points) != len(values):
        raise ValueError(f"got {len(points)} polygons but {len(values)} value arrays")
    pts, vals, prv, nxt = [], [], [], []
    off = 0
    for k, (p, v) in enumerate(zip(points, values)):
        p = np.asarray(p, dtype=float)
        v = np.asarray(v, dtype=float)
        if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
            raise ValueError(f"points[{k}] must be an (N, 2) array with N >= 2, got shape {p.shape}")
        if v.shape != (len(p),):
            raise ValueError(f"values[{k}] must have shape ({len(p)},) like its points, got {v.shape}")
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(v))):
            raise ValueError(f"points[{k}] or values[{k}] has non-finite entries")
        n = len(p)
        idx = np.arange(n)
        pts.append(p)
        vals.append(v)
        prv.append(off + (idx - 1) % n)
        nxt.append(off + (idx + 1) % n)
        off += n
    return np.concatenate(pts), np.concatenate(vals), np.concatenate(prv), np.concatenate(nxt)


@njit(cache=True)
def _advance(sorted_, v, j):  # pragma: no cover - compiled
    """``np.searchsorted(sorted_, v)`` (side left) by a walk from ``j``: cheap when ``v`` moved little."""
    n = sorted_.shape[0]
    while j < n and sorted_[j] < v:
        j += 1
    while j > 0 and sorted_[j - 1] >= v:
        j -= 1
    return j


@njit(cache=True)
def _nearest(qx, qy, k, j0, j1, pts, xs, ys, order, yx, yy, yposx):  # pragma: no cover - compiled
    """The nearest vertex to ``(qx, qy)``: the x-sorted sweep from ``j0 = searchsorted(xs, qx)``, starting
    from the bound of vertex ``k``; on ties the vertex that sweep meets first (``k`` itself if it ties).

    When ``k`` lies more above or below the query than beside it, the vertices in the slab
    ``|y - qy| < distance`` are fewer than in the slab ``|x - qx| < distance`` (the boundary runs across the
    query's column there), so the y-sorted copy (``yx, yy``; ``yposx``: the x-sorted position of each) is swept
    from ``j1 = searchsorted(yy, qy)`` instead, keeping the x sweep's rule on ties: the same vertex.
    """
    n = xs.shape[0]
    best = (pts[k, 0] - qx) ** 2 + (pts[k, 1] - qy) ** 2
    jb = -1
    if abs(pts[k, 0] - qx) >= abs(pts[k, 1] - qy):
        j = j0
        while j < n:
            dx = xs[j] - qx
            if dx * dx > best:
                break
            dy = ys[j] - qy
            d = dx * dx + dy * dy
            if d < best:
                best, jb = d, j
            j += 1
        j = j0 - 1
        while j >= 0:
            dx = xs[j] - qx
            if dx * dx > best:
                break
            dy = ys[j] - qy
            d = dx * dx + dy * dy
            if d < best:
                best, jb = d, j
            j -= 1
    else:
        # rank: the place of an x-sorted position in the x sweep's order (j0, j0 + 1, ..., n - 1, j0 - 1, ..., 0)
        rb = -1
        for side in range(2):
            j, step = (j1, 1) if side == 0 else (j1 - 1, -1)
            while 0 <= j < n:
                dy = yy[j] - qy
                if dy * dy > best:
                    break
                dx = yx[j] - qx
                d = dx * dx + dy * dy
                if d <= best:
                    p = yposx[j]
                    r = p - j0 if p >= j0 else n + j0 - 1 - p
                    if d < best or r < rb:
                        best, jb, rb = d, p, r
                j += step
    return order[jb] if jb >= 0 else k


@njit(cache=True)
def _edge_value(qx, qy, k, pts, vals, prv, nxt, cubic):  # pragma: no cover - compiled
    """The value at the closest point to ``(qx, qy)`` on the nearer of the two edges at vertex ``k``: linear
    along it, or (``cubic``) the Lagrange cubic in chord length through its two vertices and their outer
    neighbours (linear on a polygon of fewer than four vertices)."""
    ax, ay = pts[k, 0], pts[k, 1]
    best_d, best_v = np.inf, vals[k]
    ea, eb, eu = k, k, 0.0  # the nearer edge ea -> eb = nxt[ea] and the foot's fraction along it
    for side in range(2):
        other = prv[k] if side == 0 else nxt[k]
        ex, ey = pts[other, 0] - ax, pts[other, 1] - ay
        ll = ex * ex + ey * ey
        t = ((qx - ax) * ex + (qy - ay) * ey) / ll if ll > 0 else 0.0
        t = min(max(t, 0.0), 1.0)
        rx, ry = ax + t * ex - qx, ay + t * ey - qy
        d = rx * rx + ry * ry
        if d < best_d:
            best_d, best_v = d, (1.0 - t) * vals[k] + t * vals[other]
            if side == 0:
                ea, eb, eu = other, k, 1.0 - t
            else:
                ea, eb, eu = k, other, t
    if cubic:
        ep, en = prv[ea], nxt[eb]
        if ep != eb and en != ea and ep != en:
            l0 = math.hypot(pts[ea, 0] - pts[ep, 0], pts[ea, 1] - pts[ep, 1])
            l1 = math.hypot(pts[eb, 0] - pts[ea, 0], pts[eb, 1] - pts[ea, 1])
            l2 = math.hypot(pts[en, 0] - pts[eb, 0], pts[en, 1] - pts[eb, 1])
            if l0 > 0 and l1 > 0 and l2 > 0:
                tm, t1, t2 = -l0, l1, l1 + l2  # the nodes' chord-length positions, ea at 0
                x = eu * l1
                best_v = (vals[ep] * x * (x - t1) * (x - t2) / (tm * (tm - t1) * (tm - t2))
                          - vals[ea] * (x - tm) * (x - t1) * (x - t2) / (tm * t1 * t2)
                          + vals[eb] * (x - tm) * x * (x - t2) / (t1 * (t1 - tm) * (t1 - t2))
                          + vals[en] * (x - tm) * x * (x - t1) / (t2 * (t2 - tm) * (t2 - t1)))
    return best_v


@njit(cache=True)
def _closest_kernel(q, pts, vals, prv, nxt, xs, ys, order, yx, yy, yposx, cubic):  # pragma: no cover - compiled
    """For each query in turn: :func:`_nearest` (starting from the previous query's vertex: neighbouring
    nodes share it mostly, an early cut-off), then :func:`_edge_value`."""
    m = q.shape[0]
    out = np.empty(m)
    k = 0
    for i in range(m):
        qx, qy = q[i, 0], q[i, 1]
        k = _nearest(qx, qy, k, np.searchsorted(xs, qx), np.searchsorted(yy, qy), pts, xs, ys, order, yx, yy, yposx)
        out[i] = _edge_value(qx, qy, k, pts, vals, prv, nxt, cubic)
    return out


@njit(cache=True)
def _closest_on_nodes(mask, x0, y0, h, pts, vals, prv, nxt, xs, ys, order, yx, yy, yposx, out, cubic
                      ):  # pragma: no cover - compiled
    """:func:`_closest_kernel` at the nodes ``(x0 + i h, y0 + j h)`` where ``mask``, in C order, into ``out``
    (the queries of ``np.nonzero(mask)``, without building them; the sweeps' start positions walked from
    node to node instead of searched)."""
    nx, ny = mask.shape
    k = j0 = j1 = 0
    for i in range(nx):
        qx = x0 + i * h
        j0 = _advance(xs, qx, j0)
        for j in range(ny):
            if mask[i, j]:
                qy = y0 + j * h
                j1 = _advance(yy, qy, j1)
                k = _nearest(qx, qy, k, j0, j1, pts, xs, ys, order, yx, yy, yposx)
                out[i, j] = _edge_value(qx, qy, k, pts, vals, prv, nxt, cubic)


def _sorted_polygons(points, values):
    """The arguments of the compiled kernels: vertices, values, neighbours, the vertices sorted by x
    (coordinates and order) and those sorted again by y (coordinates, x-sorted position)."""
    pts, vals, prv, nxt = _as_polygons(points, values)
    pts = np.ascontiguousarray(pts)
    order = np.argsort(pts[:, 0], kind="stable")
    xs, ys = np.ascontiguousarray(pts[order, 0]), np.ascontiguousarray(pts[order, 1])
    yposx = np.argsort(ys, kind="stable")
    return pts, vals, prv, nxt, xs, ys, order, np.ascontiguousarray(xs[yposx]), np.ascontiguousarray(ys[yposx]), yposx


def closest_on_nodes(mask: NDArray[np.bool_], x0: float, y0: float, h: float, points, values,
                     out: NDArray[np.float64], interpolation: str = "cubic") -> NDArray[np.float64]:
    """:func:`closest_point_values` at the nodes ``(x0 + i h, y0 + j h)`` of a grid where ``mask`` is set,
    written into ``out`` (the other entries are left as they are); returns ``out``.

    The same values as ``closest_point_values`` of ``np.nonzero(mask)``'s nodes in that order, bitwise: the
    same compiled sweep, without the query array.
    """
    _check_interpolation(interpolation)
    mask = np.ascontiguousarray(mask, dtype=bool)
    if out.shape != mask.shape:
        raise ValueError(f"out has shape {out.shape}, expected the mask's {mask.shape}")
    _closest_on_nodes(mask, float(x0), float(y0), float(h), *_sorted_polygons(points, values), out,
                      interpolation == "cubic")
    return out


def closest_point_values(query: NDArray[np.float64], points, values, interpolation: str = "cubic"
                         ) -> NDArray[np.float64]:
    """Values at the closest points on closed boundary polygon(s) of arbitrary ``(M, 2)`` query points.

    ``points`` is an ordered closed polygon ``(N, 2)`` (or a list of them) with ``values`` ``(N,)`` (or a
    list). ``interpolation`` (:data:`INTERPOLATIONS`): the value at the foot point on the nearer edge is the
    cubic through the edge's vertices and their outer neighbours (``"cubic"``; a polygon of fewer than four
    vertices is read linearly) or the linear interpolant of its two vertices (``"linear"``).
    """
    _check_interpolation(interpolation)
    q = np.ascontiguousarray(np.asarray(query, dtype=float).reshape(-1, 2))
    return _closest_kernel(q, *_sorted_polygons(points, values), interpolation == "cubic")


def extend_from_boundary(
    grid: Grid,
    psi: NDArray[np.float64],
    points,
    values,
    band: float | None = None,
    *,
    fill: float = 0.0,
    interpolation: str = "cubic",
) -> NDArray[np.float64]:
    """Extend boundary values to the grid nodes by the closest-point rule.

    Parameters
    ----------
    grid : Grid
    psi : (nx, ny) array
        Level set; selects the band.
    points : (N, 2) array or list of (N, 2) arrays
        Ordered closed boundary polygon(s) (e.g. the zero contour the FE mesh was built on).
    values : (N,) array or list of (N,) arrays
        The value at each boundary point (e.g. V_n).
    band : float, optional
        Half-width of the band in grid cells: only nodes with ``|psi| <= band h``
        are filled, the others get ``fill``. ``None`` (default) fills every node.
    fill : float
        Value outside the band.
    interpolation : {"cubic", "linear"}
        How the value is read along the boundary (:func:`closest_point_values`).

    Returns
    -------
    numpy.ndarray
        The extended field, shape ``(nx, ny)``.
    """
    grid.check(psi, "psi")
    out = np.full(grid.shape, float(fill))
    if band is None:
        mask = np.ones(grid.shape, dtype=bool)
    else:
        if not band > 0:
            raise ValueError(f"band must be positive (grid cells) or None, got {band!r}")
        mask = np.abs(psi) <= band * grid.h
    X, Y = grid.mesh()
    q = np.column_stack([X[mask], Y[mask]])
    if len(q):
        out[mask] = closest_point_values(q, points, values, interpolation)
    return out
