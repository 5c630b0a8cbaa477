"""Zero contour of psi as closed polygons (scikit-image's marching squares).

``skimage.measure.find_contours`` interpolates linearly along grid edges, so
the vertices are sub-cell accurate (second order). Its segments are compiled
but their assembly into contours is a Python loop over dictionaries, which the
FE step would pay twice per step; :func:`contour_set` therefore runs the same
algorithm compiled (:func:`_marching_squares`, :func:`_assemble`: the same
contours from the same first points, bitwise, ``tests/test_levelset_contour.py``)
and hands over to find_contours itself where a crossing falls on a grid node
or the contour reaches the grid edge. This module maps the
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


@njit(cache=True)
def _clean(p, tol):  # pragma: no cover - compiled
    """The polygon ``p`` without its repeated end point and its consecutive duplicate vertices (closer than
    ``tol`` in both coordinates), a new array."""
    n = p.shape[0]
    if n > 1 and abs(p[0, 0] - p[n - 1, 0]) <= tol and abs(p[0, 1] - p[n - 1, 1]) <= tol:
        n -= 1
    keep = np.empty(n, np.bool_)
    for m in range(n):
        keep[m] = m == 0 or abs(p[m, 0] - p[m - 1, 0]) > tol or abs(p[m, 1] - p[m - 1, 1]) > tol
    out = np.empty((int(keep.sum()), 2))
    k = 0
    for m in range(n):
        if keep[m]:
            out[k, 0], out[k, 1] = p[m, 0], p[m, 1]
            k += 1
    if k > 1 and abs(out[0, 0] - out[k - 1, 0]) <= tol and abs(out[0, 1] - out[k - 1, 1]) <= tol:
        k -= 1
    return out[:k].copy()


@njit(cache=True)
def _fraction(a, b, level):  # pragma: no cover - compiled
    """Where the linear interpolant from ``a`` to ``b`` crosses ``level`` (0 when ``a == b``)."""
    return 0.0 if b == a else (level - a) / (b - a)


@njit(cache=True)
def _marching_squares(f, level):  # pragma: no cover - compiled
    """The contour segments of ``f`` at ``level`` as ``measure.find_contours`` makes them (its defaults:
    ``fully_connected="low"``, low values on the left of each segment), square by square in C order.

    Returns the segments ``(K, 4)`` (from row, col, to row, col), the grid edge each end lies on ``(K, 2)``
    (edges along a row: ``r (nc - 1) + c``; along a column: ``nr (nc - 1) + r nc + c``), and False
    if an end fell on a grid node (a node exactly at the level, or a crossing rounded onto one), where
    edges and points no longer correspond one to one.
    """
    nr, nc = f.shape
    nh = nr * (nc - 1)
    cap = 2 * (nr - 1) * (nc - 1)
    seg = np.empty((cap, 4))
    eid = np.empty((cap, 2), np.int64)
    pts = np.empty((4, 2))
    ids = np.empty(4, np.int64)
    k = 0
    ok = True
    for r in range(nr - 1):
        for c in range(nc - 1):
            ul, ur, ll, lr = f[r, c], f[r, c + 1], f[r + 1, c], f[r + 1, c + 1]
            if math.isnan(ul) or math.isnan(ur) or math.isnan(ll) or math.isnan(lr):
                continue
            case = (1 if ul > level else 0) + (2 if ur > level else 0) + (4 if ll > level else 0) \
                + (8 if lr > level else 0)
            if case == 0 or case == 15:
                continue
            # the crossings on the square's edges: 0 top (row r), 1 bottom (row r + 1), 2 left (col c),
            # 3 right (col c + 1)
            pts[0, 0], pts[0, 1] = r, c + _fraction(ul, ur, level)
            pts[1, 0], pts[1, 1] = r + 1, c + _fraction(ll, lr, level)
            pts[2, 0], pts[2, 1] = r + _fraction(ul, ll, level), c
            pts[3, 0], pts[3, 1] = r + _fraction(ur, lr, level), c + 1
            ids[0], ids[1] = r * (nc - 1) + c, (r + 1) * (nc - 1) + c
            ids[2], ids[3] = nh + r * nc + c, nh + r * nc + c + 1
            # (from, to) edge pairs of each case, low values on the left; the saddles 6 and 9 with the low
            # corners connected
            if case == 1:
                a0, b0, a1, b1 = 0, 2, -1, -1
            elif case == 2:
                a0, b0, a1, b1 = 3, 0, -1, -1
            elif case == 3:
                a0, b0, a1, b1 = 3, 2, -1, -1
            elif case == 4:
                a0, b0, a1, b1 = 2, 1, -1, -1
            elif case == 5:
                a0, b0, a1, b1 = 0, 1, -1, -1
            elif case == 6:
                a0, b0, a1, b1 = 3, 0, 2, 1
            elif case == 7:
                a0, b0, a1, b1 = 3, 1, -1, -1
            elif case == 8:
                a0, b0, a1, b1 = 1, 3, -1, -1
            elif case == 9:
                a0, b0, a1, b1 = 0, 2, 1, 3
            elif case == 10:
                a0, b0, a1, b1 = 1, 0, -1, -1
            elif case == 11:
                a0, b0, a1, b1 = 1, 2, -1, -1
            elif case == 12:
                a0, b0, a1, b1 = 2, 3, -1, -1
            elif case == 13:
                a0, b0, a1, b1 = 0, 3, -1, -1
            else:
                a0, b0, a1, b1 = 2, 0, -1, -1
            for e in (a0, b0, a1, b1):
                # the crossing's free coordinate on a node: edges no longer name the points
                if e >= 0 and pts[e, 0] == math.floor(pts[e, 0]) and pts[e, 1] == math.floor(pts[e, 1]):
                    ok = False
            for a, b in ((a0, b0), (a1, b1)):
                if a >= 0:
                    seg[k, 0], seg[k, 1], seg[k, 2], seg[k, 3] = pts[a, 0], pts[a, 1], pts[b, 0], pts[b, 1]
                    eid[k, 0], eid[k, 1] = ids[a], ids[b]
                    k += 1
    return seg[:k], eid[:k], ok


@njit(cache=True)
def _assemble(seg, eid, n_edges):  # pragma: no cover - compiled
    """The joins of ``measure.find_contours``' assembly (``_assemble_contours``) of the segments ``seg``.

    Segment by segment: a segment whose end starts a contour and whose start ends one joins the two (the
    contour made first survives) or closes one; otherwise it extends one or starts a new one. The points
    are named by their grid edges ``eid`` (one to one when :func:`_marching_squares` says so), the contours
    are linked lists, so the contours come out in the same order from the same first point. Returns the
    points of the contours one after the other, the offsets where each starts, and False (nothing) if a
    segment names a contour already merged into another.
    """
    k = seg.shape[0]
    cap = 2 * k + 1
    pr = np.empty(cap)
    pc = np.empty(cap)
    pe = np.empty(cap, np.int64)
    nxt = np.full(cap, -1, np.int64)
    head = np.empty(k, np.int64)
    tail = np.empty(k, np.int64)
    alive = np.zeros(k, np.bool_)
    starts = np.full(n_edges, -1, np.int64)  # contour starting at the point on an edge
    ends = np.full(n_edges, -1, np.int64)
    offsets_none = np.zeros(1, np.int64)
    nodes = 0
    ncont = 0
    for s in range(k):
        fe, te = eid[s, 0], eid[s, 1]
        t_c, h_c = starts[te], ends[fe]
        starts[te] = -1
        ends[fe] = -1
        if (t_c >= 0 and not alive[t_c]) or (h_c >= 0 and not alive[h_c]):
            # a merged-away contour named again: its deque would live on in find_contours, not here
            return pr[:0].reshape(0, 1), offsets_none, False
        if t_c >= 0 and h_c >= 0:
            if t_c == h_c:  # close the contour: append the end point
                pr[nodes], pc[nodes], pe[nodes] = seg[s, 2], seg[s, 3], te
                nxt[tail[h_c]] = nodes
                tail[h_c] = nodes
                nodes += 1
            elif t_c > h_c:  # the contour ending here absorbs the one starting at the segment's end
                nxt[tail[h_c]] = head[t_c]
                tail[h_c] = tail[t_c]
                alive[t_c] = False
                starts[pe[head[h_c]]] = h_c
                ends[pe[tail[h_c]]] = h_c
            else:  # the contour starting at the segment's end absorbs the one ending at its start
                nxt[tail[h_c]] = head[t_c]
                head[t_c] = head[h_c]
                alive[h_c] = False
                starts[pe[head[t_c]]] = t_c
                ends[pe[tail[t_c]]] = t_c
        elif t_c < 0 and h_c < 0:  # a new contour
            pr[nodes], pc[nodes], pe[nodes] = seg[s, 0], seg[s, 1], fe
            pr[nodes + 1], pc[nodes + 1], pe[nodes + 1] = seg[s, 2], seg[s, 3], te
            nxt[nodes] = nodes + 1
            head[ncont], tail[ncont] = nodes, nodes + 1
            alive[ncont] = True
            starts[fe] = ncont
            ends[te] = ncont
            nodes += 2
            ncont += 1
        elif h_c < 0:  # prepend the segment's start to the contour starting at its end
            pr[nodes], pc[nodes], pe[nodes] = seg[s, 0], seg[s, 1], fe
            nxt[nodes] = head[t_c]
            head[t_c] = nodes
            starts[fe] = t_c
            nodes += 1
        else:  # append the segment's end to the contour ending at its start
            pr[nodes], pc[nodes], pe[nodes] = seg[s, 2], seg[s, 3], te
            nxt[tail[h_c]] = nodes
            tail[h_c] = nodes
            ends[te] = h_c
            nodes += 1
    out = np.empty((nodes, 2))
    offsets = np.zeros(ncont + 1, np.int64)
    m = 0
    n_out = 0
    for c in range(ncont):
        if not alive[c]:
            continue
        q = head[c]
        while True:
            out[m, 0], out[m, 1] = pr[q], pc[q]
            m += 1
            if q == tail[c]:
                break
            q = nxt[q]
        n_out += 1
        offsets[n_out] = m
    return out[:m], offsets[:n_out + 1], True


@njit(cache=True)
def _inside_box(psi):  # pragma: no cover - compiled
    """Whether ``psi < 0`` on the grid's edge, and the rows and columns spanned by ``psi <= 0`` (first, last;
    -1 when there is none): the reductions of :func:`contour_set` in one pass."""
    nx, ny = psi.shape
    touches = False
    for j in range(ny):
        touches = touches or psi[0, j] < 0 or psi[nx - 1, j] < 0
    for i in range(nx):
        touches = touches or psi[i, 0] < 0 or psi[i, ny - 1] < 0
    r0 = r1 = c0 = c1 = -1
    for i in range(nx):
        for j in range(ny):
            if psi[i, j] <= 0.0:
                if r0 < 0:
                    r0 = i
                r1 = i
                if c0 < 0 or j < c0:
                    c0 = j
                if j > c1:
                    c1 = j
    return touches, r0, r1, c0, c1


@njit(cache=True)
def _to_xy_clean(c, i0, j0, x0, y0, h, tol):  # pragma: no cover - compiled
    """The contour ``c`` (rows, cols of the field at ``i0, j0``) in ``(x, y)``, then :func:`_clean` of it."""
    n = c.shape[0]
    p = np.empty((n, 2))
    for m in range(n):
        p[m, 0] = x0 + (c[m, 0] + i0) * h
        p[m, 1] = y0 + (c[m, 1] + j0) * h
    return _clean(p, tol)


def _find_contours(field: NDArray[np.float64]) -> list[NDArray[np.float64]] | None:
    """``measure.find_contours(field, 0.0, positive_orientation="low")``, compiled (:func:`_marching_squares`,
    :func:`_assemble`): the same contours, bitwise; None where a crossing is on a grid node or a merged
    contour comes back (then the caller runs find_contours)."""
    seg, eid, ok = _marching_squares(np.ascontiguousarray(field, dtype=np.float64), 0.0)
    if not ok:
        return None
    nr, nc = field.shape
    pts, offsets, ok = _assemble(seg, eid, nr * (nc - 1) + (nr - 1) * nc)
    if not ok:
        return None
    return [pts[a:b] for a, b in zip(offsets[:-1], offsets[1:])]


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
    psi = np.ascontiguousarray(psi, dtype=float)
    touches, r0, r1, c0, c1 = _inside_box(psi)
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
    elif r0 >= 0:
        i0, j0 = max(r0 - 1, 0), max(c0 - 1, 0)
        field = psi[i0:r1 + 2, j0:c1 + 2]
    tol = 1e-12 * grid.h
    polys, areas = [], []
    raw = None if touches else _find_contours(field)
    if raw is not None:  # the common case, compiled: no contour at the grid's edge
        for c in raw:
            p = _to_xy_clean(c, i0, j0, grid.x0, grid.y0, grid.h, tol)
            if len(p) < 3:
                continue
            polys.append(p)
            areas.append(polygon_signed_area(p))
    else:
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
            polys.append(p)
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
