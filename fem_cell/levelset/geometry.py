r"""Geometry of the cell from its level set: normals, curvature, area, perimeter, centroid.

Both the paper's formulas (section 3) and more accurate variants are given;
each solver chooses and names its choice.

==========================  =====================================================  ==============
quantity                    formula                                                 order in h
==========================  =====================================================  ==============
normal ``n``                ``grad psi / |grad psi|``, central differences          2
angle ``phi``               ``arctan2(n_y, n_x)`` in ``[-pi, pi]``                  2
curvature ``kappa``         ``div n`` = ``(psi_xx psi_y^2 - 2 psi_x psi_y psi_xy     2
                            + psi_yy psi_x^2) / |grad psi|^3``, central
area (paper)                ``h^2 sum m_ij / 4``, ``m`` = vertices inside a cell    1 (noisy)
area (sub-cell)             exact area of ``psi < 0`` for the piecewise-linear      2
                            interpolant on two triangles per cell
perimeter (paper)           ``int (1 - H_eps(psi)) div n dA`` (divergence thm.)     2 (measured)
perimeter (delta)           ``int delta_eps(psi) |grad psi| dA``                    1.7 (measured)
perimeter (contour)         length of the marching-squares zero contour            2
centroid (paper)            ``int_Omega x psi dA / int_Omega psi dA``               2 (*)
centroid (area)             area centroid of ``psi < 0`` (sub-cell, as the area)   2
==========================  =====================================================  ==============

(*) the psi-weighted centroid is a *different point* from the area centroid
for a non-symmetric shape (it weights depth); it converges at order 2 to its
own continuum value. ``H_eps`` is the smoothed Heaviside of Osher & Fedkiw
(1.22), ``eps = 1.5 h``. For the paper's perimeter ``div n`` is taken
literally (central differences of ``n``): across the medial axis, where the
distance function has a kink, ``n`` jumps and its discrete divergence picks
up the singular part of ``div n`` that the divergence theorem needs; measured
on an ellipse the result converges at order 2 (``docs/levelset.md``).

At the grid edge first and second differences use linearly extrapolated
ghost nodes (one-sided first differences); the interface is kept away from
the edge, so this only matters for far-field values.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .contour import zero_contours
from .grid import Grid, spacing

__all__ = [
    "DELTA_WIDTH",
    "gradient",
    "normals",
    "normal_angle",
    "curvature",
    "smoothed_heaviside",
    "smoothed_delta",
    "area_vertex_count",
    "area_subcell",
    "perimeter_div_n",
    "perimeter_delta",
    "perimeter_contour",
    "centroid_psi_weighted",
    "centroid_area",
    "centroid_velocity",
]

_TINY = 1e-300


def _pad_linear(psi: NDArray[np.float64]) -> NDArray[np.float64]:
    """psi with one ring of linearly extrapolated ghost nodes."""
    p = np.pad(psi, 1, mode="edge")
    p[0, :] = 2.0 * p[1, :] - p[2, :]
    p[-1, :] = 2.0 * p[-2, :] - p[-3, :]
    p[:, 0] = 2.0 * p[:, 1] - p[:, 2]
    p[:, -1] = 2.0 * p[:, -2] - p[:, -3]
    return p


@njit(cache=True)
def _pad_linear_compiled(a):  # pragma: no cover - compiled
    """:func:`_pad_linear` compiled (edge mode first, then the linear ring, rows before columns: the same
    values, without numpy's pad)."""
    nx, ny = a.shape
    p = np.empty((nx + 2, ny + 2))
    p[1:-1, 1:-1] = a
    p[0, 1:-1] = a[0, :]
    p[-1, 1:-1] = a[-1, :]
    p[:, 0] = p[:, 1]
    p[:, -1] = p[:, -2]
    p[0, 0] = a[0, 0]
    p[0, -1] = a[0, -1]
    p[-1, 0] = a[-1, 0]
    p[-1, -1] = a[-1, -1]
    for j in range(ny + 2):
        p[0, j] = 2.0 * p[1, j] - p[2, j]
        p[-1, j] = 2.0 * p[-2, j] - p[-3, j]
    for i in range(nx + 2):
        p[i, 0] = 2.0 * p[i, 1] - p[i, 2]
        p[i, -1] = 2.0 * p[i, -2] - p[i, -3]
    return p


def _derivatives(psi, h, second=False):
    p = _pad_linear(np.asarray(psi, dtype=float))
    c = p[1:-1, 1:-1]
    px = (p[2:, 1:-1] - p[:-2, 1:-1]) / (2.0 * h)
    py = (p[1:-1, 2:] - p[1:-1, :-2]) / (2.0 * h)
    if not second:
        return px, py
    pxx = (p[2:, 1:-1] - 2.0 * c + p[:-2, 1:-1]) / h**2
    pyy = (p[1:-1, 2:] - 2.0 * c + p[1:-1, :-2]) / h**2
    pxy = (p[2:, 2:] - p[2:, :-2] - p[:-2, 2:] + p[:-2, :-2]) / (4.0 * h**2)
    return px, py, pxx, pyy, pxy


def gradient(psi: NDArray[np.float64], grid: Grid | float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Central-difference ``(psi_x, psi_y)`` at the nodes."""
    return _derivatives(psi, spacing(grid))


def normals(psi: NDArray[np.float64], grid: Grid | float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unit normal ``n = grad psi / |grad psi|`` (outward on the zero contour), central differences.

    Where ``grad psi`` vanishes the normal is ``(0, 0)``.
    """
    px, py = _derivatives(psi, spacing(grid))
    g = np.hypot(px, py)
    inv = np.where(g > 0.0, 1.0 / np.maximum(g, _TINY), 0.0)
    return px * inv, py * inv


def normal_angle(psi: NDArray[np.float64], grid: Grid | float) -> NDArray[np.float64]:
    """Angle ``phi = arctan2(n_y, n_x)`` in ``[-pi, pi]`` of the normal with ``e1``."""
    px, py = _derivatives(psi, spacing(grid))
    return np.arctan2(py, px)


def curvature(
    psi: NDArray[np.float64], grid: Grid | float, *, method: str = "formula", clip: bool = False
) -> NDArray[np.float64]:
    """Curvature ``kappa = div n`` (positive on a convex boundary) at the nodes.

    Parameters
    ----------
    psi : (nx, ny) array
    grid : Grid or float
        The grid or its spacing ``h``.
    method : {"formula", "div_n"}
        ``"formula"``: ``div(grad psi/|grad psi|)`` expanded with central first
        and second differences (compact 3x3 stencil); ``"div_n"``: ``n`` by
        central differences, then its divergence by central differences
        (5x5 stencil). Both are second order.
    clip : bool
        Limit ``|kappa|`` to ``1/h``, the largest curvature the grid resolves
        (useful for a speed evaluated far from the interface).
    """
    h = spacing(grid)
    if method == "formula":
        px, py, pxx, pyy, pxy = _derivatives(psi, h, second=True)
        g2 = px * px + py * py
        num = pxx * py * py - 2.0 * px * py * pxy + pyy * px * px
        # |grad psi| ~ 0 only at isolated medial-axis nodes: kappa is undefined there, report 0
        ok = g2 > 1e-12 * max(float(np.mean(g2)), _TINY)
        kappa = np.where(ok, num, 0.0) / np.where(ok, g2, 1.0) ** 1.5
    elif method == "div_n":
        nx_, ny_ = normals(psi, h)
        kappa = _derivatives(nx_, h)[0] + _derivatives(ny_, h)[1]
    else:
        raise ValueError(f"method must be 'formula' or 'div_n', got {method!r}")
    if clip:
        kappa = np.clip(kappa, -1.0 / h, 1.0 / h)
    return kappa


#: Half-width ``eps``, in grid cells, of the smoothed Heaviside and delta of the paper's perimeter and of the
#: integrals over the boundary: Osher & Fedkiw's 1.5 (a width of three cells, wide enough for the O(h) noise of
#: a sharp cut to average out).
DELTA_WIDTH = 1.5


def smoothed_heaviside(psi: NDArray[np.float64], eps: float) -> NDArray[np.float64]:
    """Osher-Fedkiw (1.22): 0 for ``psi < -eps``, 1 for ``psi > eps``, ``1/2 + psi/(2 eps) + sin(pi psi/eps)/(2 pi)`` between."""
    x = np.clip(np.asarray(psi, dtype=float) / eps, -1.0, 1.0)
    return 0.5 + 0.5 * x + np.sin(np.pi * x) / (2.0 * np.pi)


def smoothed_delta(psi: NDArray[np.float64], eps: float) -> NDArray[np.float64]:
    """Derivative of :func:`smoothed_heaviside`: ``(1 + cos(pi psi/eps)) / (2 eps)`` for ``|psi| < eps``."""
    x = np.asarray(psi, dtype=float) / eps
    return np.where(np.abs(x) < 1.0, (1.0 + np.cos(np.pi * x)) / (2.0 * eps), 0.0)


def area_vertex_count(psi: NDArray[np.float64], grid: Grid | float) -> float:
    """The paper's area ``h^2 sum_cells m_ij / 4``, ``m_ij`` = number of the cell's vertices with ``psi < 0``."""
    h = spacing(grid)
    inside = (np.asarray(psi) < 0.0).astype(np.int64)
    m = inside[:-1, :-1] + inside[1:, :-1] + inside[:-1, 1:] + inside[1:, 1:]
    return float(h * h * m.sum() / 4.0)


@njit(cache=True)
def _tri_moments(f0, f1, f2, x0, y0, x1, y1, x2, y2, T):  # pragma: no cover - compiled
    """Area and first moments of {f < 0} in a triangle, f linear with vertex values f0..f2."""
    n0 = f0 < 0.0
    n1 = f1 < 0.0
    n2 = f2 < 0.0
    cnt = int(n0) + int(n1) + int(n2)
    if cnt == 0:
        return 0.0, 0.0, 0.0
    if cnt == 3:
        return T, T * (x0 + x1 + x2) / 3.0, T * (y0 + y1 + y2) / 3.0
    # rotate so vertex a is the lone one (the single inside vertex when cnt == 1, the outside one when cnt == 2)
    lone_inside = cnt == 1
    if n0 == lone_inside:
        fa, fb, fc, xa, ya, xb, yb, xc, yc = f0, f1, f2, x0, y0, x1, y1, x2, y2
    elif n1 == lone_inside:
        fa, fb, fc, xa, ya, xb, yb, xc, yc = f1, f2, f0, x1, y1, x2, y2, x0, y0
    else:
        fa, fb, fc, xa, ya, xb, yb, xc, yc = f2, f0, f1, x2, y2, x0, y0, x1, y1
    tb = fa / (fa - fb)
    tc = fa / (fa - fc)
    a = T * tb * tc
    qx = (xa + (xa + tb * (xb - xa)) + (xa + tc * (xc - xa))) / 3.0
    qy = (ya + (ya + tb * (yb - ya)) + (ya + tc * (yc - ya))) / 3.0
    if lone_inside:
        return a, a * qx, a * qy
    return T - a, T * (x0 + x1 + x2) / 3.0 - a * qx, T * (y0 + y1 + y2) / 3.0 - a * qy


@njit(cache=True)
def _subcell_moments(psi, h):  # pragma: no cover - compiled
    nx, ny = psi.shape
    T = 0.5 * h * h
    A = 0.0
    Sx = 0.0
    Sy = 0.0
    for i in range(nx - 1):
        xa = i * h
        xb = xa + h
        for j in range(ny - 1):
            f00 = psi[i, j]
            f10 = psi[i + 1, j]
            f01 = psi[i, j + 1]
            f11 = psi[i + 1, j + 1]
            if f00 >= 0.0 and f10 >= 0.0 and f01 >= 0.0 and f11 >= 0.0:
                continue
            ya = j * h
            yb = ya + h
            # two triangles split along the (i, j)-(i+1, j+1) diagonal
            a, sx, sy = _tri_moments(f00, f10, f11, xa, ya, xb, ya, xb, yb, T)
            A += a
            Sx += sx
            Sy += sy
            a, sx, sy = _tri_moments(f00, f11, f01, xa, ya, xb, yb, xa, yb, T)
            A += a
            Sx += sx
            Sy += sy
    return A, Sx, Sy


def area_subcell(psi: NDArray[np.float64], grid: Grid | float) -> float:
    """Area of ``{psi < 0}`` for the piecewise-linear interpolant of psi (two triangles per cell); second order."""
    return float(_subcell_moments(np.ascontiguousarray(psi, dtype=float), spacing(grid))[0])


def centroid_area(psi: NDArray[np.float64], grid: Grid) -> tuple[float, float]:
    """Area centroid of ``{psi < 0}`` (same sub-cell integration as :func:`area_subcell`)."""
    a, sx, sy = _subcell_moments(np.ascontiguousarray(psi, dtype=float), grid.h)
    if a <= 0.0:
        raise ValueError("centroid_area: psi has no negative region")
    return (grid.x0 + sx / a, grid.y0 + sy / a)


def centroid_psi_weighted(psi: NDArray[np.float64], grid: Grid) -> tuple[float, float]:
    """The paper's centroid ``(int_Omega x psi dA / int_Omega psi dA, ...)``, nodal sums over ``psi < 0``."""
    psi = np.asarray(psi, dtype=float)
    w = np.where(psi < 0.0, psi, 0.0)
    tot = w.sum()
    if tot == 0.0:
        raise ValueError("centroid_psi_weighted: psi has no negative region")
    return (float(grid.x @ w.sum(axis=1) / tot), float(grid.y @ w.sum(axis=0) / tot))


def perimeter_div_n(psi: NDArray[np.float64], grid: Grid | float, *, eps: float = DELTA_WIDTH) -> float:
    """The paper's perimeter ``int_Omega div n dA``, as ``h^2 sum kappa (1 - H_eps(psi))``.

    ``H_eps`` is :func:`smoothed_heaviside` with half-width ``eps`` grid
    cells; for a circle this is exact in the continuum (``H_eps - 1/2`` is
    odd), and the smoothing removes the O(h) noise of a sharp cut (measured
    order 2 on an ellipse). ``eps = 0`` gives the sharp nodal sum over
    ``psi < 0``.
    """
    h = spacing(grid)
    # div n literally (as the paper writes it): across the medial axis n jumps and its central-difference
    # divergence carries the singular part of div n that the divergence theorem needs
    kappa = curvature(psi, h, method="div_n")
    if eps > 0.0:
        w = 1.0 - smoothed_heaviside(psi, eps * h)
    else:
        w = (np.asarray(psi) < 0.0).astype(float)
    return float(h * h * np.sum(kappa * w))


def perimeter_delta(psi: NDArray[np.float64], grid: Grid | float, *, eps: float = DELTA_WIDTH) -> float:
    """Perimeter ``int delta_eps(psi) |grad psi| dA`` (``eps`` in grid cells); measured order 1.7."""
    h = spacing(grid)
    px, py = _derivatives(psi, h)
    return float(h * h * np.sum(smoothed_delta(psi, eps * h) * np.hypot(px, py)))


def perimeter_contour(psi: NDArray[np.float64], grid: Grid) -> float:
    """Total length of the zero contour(s) (marching squares); second order."""
    total = 0.0
    for p in zero_contours(psi, grid):
        total += float(np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1).sum())
    return total


def centroid_velocity(
    times: Sequence[float], centroids: Sequence[Sequence[float]], lag: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Velocity from centroid differences ``(c^{n} - c^{n-lag}) / (t^n - t^{n-lag})``.

    The paper uses ``lag = 100`` steps. Entries with ``n < lag`` are NaN.

    Parameters
    ----------
    times : (M,) array
    centroids : (M, 2) array
    lag : int
        Number of samples between the two centroids.

    Returns
    -------
    vx, vy : (M,) arrays
    """
    if int(lag) < 1:
        raise ValueError(f"lag must be an integer >= 1, got {lag!r}")
    t = np.asarray(times, dtype=float)
    c = np.asarray(centroids, dtype=float).reshape(-1, 2)
    if len(t) != len(c):
        raise ValueError(f"times ({len(t)}) and centroids ({len(c)}) differ in length")
    v = np.full((len(t), 2), np.nan)
    if len(t) > lag:
        v[lag:] = (c[lag:] - c[:-lag]) / (t[lag:] - t[:-lag])[:, None]
    return v[:, 0], v[:, 1]
