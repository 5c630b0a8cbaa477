r"""The cell boundary of one step: its contour, the points V_n is evaluated at, and V_n there.

* :func:`cell_contour` -- the zero contour of psi (one component, no hole, off the grid edge,
  else :class:`~fem_cell.errors.SolverFailure`);
* :func:`sample_boundary` -- points about ``h`` apart on the periodic spline of the resampled
  contour (not only the mesh's boundary dofs: the extension interpolates linearly between
  them, and a mesh-size spacing would put an ``O(mesh_size^2)`` floor under the motion);
* :func:`boundary_geometry` -- normal angle ``phi`` and curvature ``kappa`` of psi at points;
* :func:`flux_on_boundary` -- ``|grad b|`` of a :class:`~fem_cell.fe.flux.BoundaryFlux` at the
  sample points (periodic interpolation in arc length along the spline the mesh was built on);
* :func:`project_onto` -- values given on one closed boundary polyline at the points of another,
  nearby one (closest point, linear along the polyline): the flux of the previous step's mesh
  at this step's boundary (the second-order coupling);
* :func:`boundary_speed` -- ``V_n`` of :func:`fem_cell.model.normal_speed` at the sample
  points, and the part of it the level set moves explicitly (:class:`BoundarySpeed`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..errors import SolverFailure
from ..levelset.contour import CONTOUR_RULES, contour_set, refine_contour
from ..levelset.grid import Grid
from ..model import ModelParams, normal_speed
from ..schema import default
from .flux import BoundaryFlux
from .locate import nearest_index
from .meshing import ResampledBoundary

__all__ = ["cell_contour", "BoundarySample", "sample_boundary", "boundary_geometry", "flux_on_boundary",
           "BoundaryValues", "project_onto", "BoundarySpeed", "boundary_speed"]


def cell_contour(psi: NDArray[np.float64], grid: Grid, t: float = 0.0, step: int = 0,
                 rule: str = default("method.fe.contour")) -> NDArray[np.float64]:
    """The zero contour of psi as one counter-clockwise polygon ``(N, 2)``.

    ``rule`` (:data:`~fem_cell.levelset.contour.CONTOUR_RULES`): the vertices at marching squares'
    linear roots, or moved to the cubic's (:func:`~fem_cell.levelset.contour.refine_contour`).

    Raises
    ------
    SolverFailure
        When there is no contour (the cell vanished), it touches the grid edge, or it has more
        than one component or a hole (a topology change the FE mesh cannot follow); ``t`` and
        ``step`` go into the message.
    """
    cs = contour_set(psi, grid)
    if not cs.polygons:
        raise SolverFailure(f"fe: the cell vanished (no zero contour) at t = {t:.6g}", t=t, step=step)
    if cs.touches_edge:
        raise SolverFailure(f"fe: the cell reached the edge of the grid at t = {t:.6g}; enlarge "
                            "grid.extent or set grid.follow = true", t=t, step=step)
    if cs.n_components != 1 or cs.n_holes:
        raise SolverFailure(f"fe: the cell's boundary split into {cs.n_components} pieces with {cs.n_holes} "
                            f"hole(s) at t = {t:.6g} (step {step}): a topology change the FE "
                            "mesh cannot follow", t=t, step=step)
    if rule == "cubic":
        return refine_contour(cs.polygons[0], psi, grid)
    if rule != "linear":
        raise ValueError(f"rule must be one of {CONTOUR_RULES}, got {rule!r}")
    return cs.polygons[0]


class BoundarySample(NamedTuple):
    """Points on a boundary spline at uniform arc length.

    Attributes
    ----------
    s : (K,) ndarray
        Arc length of each point.
    points : (K, 2) ndarray
        The points, counter-clockwise.
    length : float
        Length of the spline (the perimeter ``P``).
    """

    s: NDArray[np.float64]
    points: NDArray[np.float64]
    length: float


def sample_boundary(rb: ResampledBoundary, h: float) -> BoundarySample:
    """``max(len(rb.points), ceil(P / h))`` points at uniform arc length on the spline of ``rb``."""
    L = rb.length
    n = max(len(rb.points), int(math.ceil(L / h)))
    s = np.arange(n) * (L / n)
    return BoundarySample(s, rb.spline(s), L)


@njit(cache=True)
def _row_ghosted(p, i, j):  # pragma: no cover - compiled
    """``p[i, j]`` for ``-1 <= i <= nx`` (``j`` inside): the linearly extrapolated ghost rows."""
    nx = p.shape[0]
    if i < 0:
        return 2.0 * p[0, j] - p[1, j]
    if i >= nx:
        return 2.0 * p[nx - 1, j] - p[nx - 2, j]
    return p[i, j]


@njit(cache=True)
def _ghosted(p, i, j):  # pragma: no cover - compiled
    """``p[i, j]`` for ``-1 <= i <= nx``, ``-1 <= j <= ny``: the ring of ghost nodes of
    :func:`fem_cell.levelset.geometry._pad_linear` (rows first, then columns, so the corners as there)."""
    ny = p.shape[1]
    if j < 0:
        return 2.0 * _row_ghosted(p, i, 0) - _row_ghosted(p, i, 1)
    if j >= ny:
        return 2.0 * _row_ghosted(p, i, ny - 1) - _row_ghosted(p, i, ny - 2)
    return _row_ghosted(p, i, j)


@njit(cache=True)
def _geometry_at(p, u, v, h, phi, kappa):  # pragma: no cover - compiled
    """Normal angle and curvature of the block ``p`` bilinearly interpolated at the node coordinates
    ``(u, v)``: the central differences of :func:`fem_cell.levelset.geometry.normals` and ``curvature``
    ("formula", its ``|grad psi| ~ 0`` cut-off relative to the mean over the block) at the 4 nodes of each
    point, as ``map_coordinates(order=1, mode="nearest")`` of those grid fields would read them."""
    nx, ny = p.shape
    total = 0.0
    for i in range(nx):
        for j in range(ny):
            px = (_ghosted(p, i + 1, j) - _ghosted(p, i - 1, j)) / (2.0 * h)
            py = (_ghosted(p, i, j + 1) - _ghosted(p, i, j - 1)) / (2.0 * h)
            total += px * px + py * py
    tol = 1e-12 * max(total / (nx * ny), 1e-300)
    for k in range(u.shape[0]):
        uu = min(max(u[k], 0.0), nx - 1.0)
        vv = min(max(v[k], 0.0), ny - 1.0)
        i0 = min(int(math.floor(uu)), nx - 2)
        j0 = min(int(math.floor(vv)), ny - 2)
        t, s = uu - i0, vv - j0
        ax = ay = kap = 0.0
        for a in range(2):
            for b in range(2):
                i, j = i0 + a, j0 + b
                w = (t if a else 1.0 - t) * (s if b else 1.0 - s)
                c = p[i, j]
                e, wst = _ghosted(p, i + 1, j), _ghosted(p, i - 1, j)
                n, so = _ghosted(p, i, j + 1), _ghosted(p, i, j - 1)
                px = (e - wst) / (2.0 * h)
                py = (n - so) / (2.0 * h)
                g = math.hypot(px, py)
                inv = 1.0 / max(g, 1e-300) if g > 0.0 else 0.0
                ax += w * (px * inv)
                ay += w * (py * inv)
                g2 = px * px + py * py
                if g2 > tol:
                    pxx = (e - 2.0 * c + wst) / h**2
                    pyy = (n - 2.0 * c + so) / h**2
                    pxy = (_ghosted(p, i + 1, j + 1) - _ghosted(p, i + 1, j - 1) - _ghosted(p, i - 1, j + 1)
                           + _ghosted(p, i - 1, j - 1)) / (4.0 * h**2)
                    kap += w * ((pxx * py * py - 2.0 * px * py * pxy + pyy * px * px) / g2**1.5)
        phi[k] = math.atan2(ay, ax)
        kappa[k] = kap


def boundary_geometry(psi: NDArray[np.float64], grid: Grid, points: NDArray[np.float64]
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Normal angle ``phi`` and curvature ``kappa`` of psi at boundary points.

    The grid normals (central differences) and curvature
    (:func:`fem_cell.levelset.geometry.curvature`) are interpolated
    bilinearly to the points; ``phi = atan2(n_y, n_x)`` of the interpolated
    normal (interpolating the angle itself would break at ``+-pi``). Second
    order for a smooth psi (tested in ``tests/test_fe_stepper.py``), and the
    same grid formulas as the FD reference (evaluated by a compiled pass at
    the 4 nodes around each point only; the values of the grid fields and
    ``scipy.ndimage.map_coordinates`` to round-off, ``tests/test_fe_stepper.py``).
    """
    u = (points[:, 0] - grid.x0) / grid.h
    v = (points[:, 1] - grid.y0) / grid.h
    # Only the block of nodes around the points (plus 2 for the 3x3 stencils): the same values at the
    # nodes the interpolation reads as on the whole grid, and the cell covers a small part of the grid;
    # the block also sets the scale of curvature's cut-off
    lo = np.maximum([int(math.floor(u.min())) - 2, int(math.floor(v.min())) - 2], 0)
    hi = np.minimum([int(math.floor(u.max())) + 4, int(math.floor(v.max())) + 4], grid.shape)
    phi, kappa = np.empty(len(u)), np.empty(len(u))
    _geometry_at(psi[lo[0]:hi[0], lo[1]:hi[1]], u - lo[0], v - lo[1], float(grid.h), phi, kappa)
    return phi, kappa


def flux_on_boundary(flux: BoundaryFlux, sample: BoundarySample) -> NDArray[np.float64]:
    """``|grad b|`` at the sample points: periodic linear interpolation in arc length.

    ``sample`` must lie on the spline the flux's mesh was built from (same arc-length origin).
    """
    return np.interp(sample.s, flux.arclength, flux.grad_b, period=sample.length)


class BoundaryValues(NamedTuple):
    """A field on a closed boundary polyline.

    Attributes
    ----------
    points : (K, 2) ndarray
        The polyline's vertices, in order (first not repeated).
    values : (K,) ndarray
        The field at the vertices.
    """

    points: NDArray[np.float64]
    values: NDArray[np.float64]


def project_onto(field: BoundaryValues, points: NDArray[np.float64]) -> NDArray[np.float64]:
    """``field`` at ``points`` near its polyline: linear interpolation at each point's closest point.

    The closest point is searched on the two edges at the nearest vertex (enough when the points lie
    closer to the polyline than half its edge length, as consecutive boundaries of a step do).
    """
    P = np.ascontiguousarray(field.points, dtype=float)
    points = np.ascontiguousarray(points, dtype=float)
    nearest, _ = nearest_index(P, points)  # by brute force: a few hundred vertices
    out = np.empty(len(points))
    _project(P, np.ascontiguousarray(field.values, dtype=float), points, nearest, out)
    return out


@njit(cache=True)
def _project(P, v, points, nearest, out):  # pragma: no cover - compiled
    """:func:`project_onto` from each point's nearest vertex: the nearer of that vertex's two edges, the
    value linear along it."""
    K, m = P.shape[0], points.shape[0]
    for q in range(m):
        px, py = points[q, 0], points[q, 1]
        k = nearest[q]
        best = np.inf
        for side in range(2):
            a, b = ((k - 1) % K, k) if side == 0 else (k, (k + 1) % K)
            ex, ey = P[b, 0] - P[a, 0], P[b, 1] - P[a, 1]
            w = min(max(((px - P[a, 0]) * ex + (py - P[a, 1]) * ey) / (ex * ex + ey * ey), 0.0), 1.0)
            dist = math.hypot(P[a, 0] + w * ex - px, P[a, 1] + w * ey - py)
            if dist < best:
                best = dist
                out[q] = (1.0 - w) * v[a] + w * v[b]


class BoundarySpeed(NamedTuple):
    """``V_n`` at the boundary sample points.

    Attributes
    ----------
    points : (K, 2) ndarray
    phi, kappa : (K,) ndarray
        Normal angle and curvature there (from psi).
    perimeter : float
    grad_b : (K,) ndarray or None
        ``|grad b|`` (``None`` without the flux term).
    V : (K,) ndarray
        The full normal speed.
    V_explicit : (K,) ndarray
        The part the level set moves explicitly: ``V`` without the curvature term when the
        curvature motion is semi-implicit, else ``V``.
    """

    points: NDArray[np.float64]
    phi: NDArray[np.float64]
    kappa: NDArray[np.float64]
    perimeter: float
    grad_b: NDArray[np.float64] | None
    V: NDArray[np.float64]
    V_explicit: NDArray[np.float64]

    @property
    def vmax(self) -> float:
        """``max |V_explicit|`` (what the advective CFL limit sees)."""
        return float(np.abs(self.V_explicit).max())


def boundary_speed(sample: BoundarySample, psi: NDArray[np.float64], grid: Grid, params: ModelParams,
                   grad_b: NDArray[np.float64] | None, implicit_curvature: bool) -> BoundarySpeed:
    """``V_n`` at the sample points from psi's ``phi, kappa``, the spline's perimeter and ``|grad b|``."""
    pts, P = sample.points, sample.length
    phi, kappa = boundary_geometry(psi, grid, pts)
    V = normal_speed(params, phi, kappa, P, grad_b)
    V_explicit = normal_speed(params, phi, np.zeros_like(kappa), P, grad_b) if implicit_curvature else V
    return BoundarySpeed(pts, phi, kappa, P, grad_b, V, V_explicit)
