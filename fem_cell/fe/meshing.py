"""Cell meshes from boundary polygons: resample, mesh with gmsh, build the DOLFINx mesh.

The moving-boundary solver remeshes every step from the zero contour of the
level set. A raw contour has vertices wherever the contour crosses grid
lines, some very close together, and gmsh would keep each and grade the
interior from the tiniest edge, so the polygon is first resampled:

1. :func:`resample_polygon` fits a periodic cubic spline
   (:class:`scipy.interpolate.CubicSpline`, ``bc_type="periodic"``, chord
   length parameter) through the vertices and places ``ceil(P / size)``
   points at uniform arc length along it;
2. :func:`mesh_polygon` meshes that polygon with gmsh's geo kernel (2-5x
   faster than OCC here), one boundary segment per polygon edge
   (transfinite curves), triangles of the target size inside; with
   ``order=2`` the mid-edge boundary nodes are moved onto the spline
   (a curved, second-order boundary for P2);
3. the DOLFINx mesh is built straight from gmsh's node and element arrays
   with ``dolfinx.mesh.create_mesh`` on ``MPI.COMM_SELF`` (2-3x faster than
   ``gmshio.model_to_mesh``).

gmsh is initialised once per process (terminal output off); every mesh is a
fresh gmsh model that is removed afterwards.
"""

from __future__ import annotations

import itertools
import logging
import math
import signal
import threading
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline

from . import dolfinx_compat as compat
from ..shapes import polygon_area

__all__ = ["ResampledBoundary", "CellMesh", "resample_polygon", "mesh_polygon", "gmsh_initialize"]

log = logging.getLogger(__name__)

_model_ids = itertools.count()


class ResampledBoundary(NamedTuple):
    """A closed boundary resampled at uniform arc length.

    Attributes
    ----------
    points : (M, 2) ndarray
        Counter-clockwise vertices, first not repeated.
    midpoints : (M, 2) ndarray
        Points on the spline half-way (in arc length) between vertex ``i``
        and ``i + 1``.
    length : float
        Arc length of the spline.
    spline : scipy.interpolate.CubicSpline
        The periodic spline ``s -> (x, y)``, ``s`` in ``[0, length]`` (arc length).
    """

    points: NDArray[np.float64]
    midpoints: NDArray[np.float64]
    length: float
    spline: CubicSpline


class CellMesh(NamedTuple):
    """A triangle mesh of the cell and its boundary.

    Attributes
    ----------
    mesh : dolfinx.mesh.Mesh
        On ``MPI.COMM_SELF``; geometry degree ``order``.
    facets : ndarray of int32
        Boundary facet indices.
    boundary : (M, 2) ndarray
        The boundary vertices, counter-clockwise (the resampled polygon).
    boundary_mid : (M, 2) ndarray
        Midpoint of boundary edge ``i`` (vertex ``i`` to ``i + 1``): on the
        spline for ``order=2``, the chord midpoint for ``order=1``.
    order : int
        Geometry degree (1 straight, 2 curved boundary).
    size : float
        Target triangle size.
    resampled : ResampledBoundary
        The spline fit used.
    """

    mesh: Any
    facets: NDArray[np.int32]
    boundary: NDArray[np.float64]
    boundary_mid: NDArray[np.float64]
    order: int
    size: float
    resampled: ResampledBoundary

    @property
    def num_cells(self) -> int:
        """Number of triangles."""
        return self.mesh.topology.index_map(2).size_local


def _check_polygon(polygon: ArrayLike, name: str = "polygon") -> NDArray[np.float64]:
    pts = np.asarray(polygon, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"{name} must be an (N, 2) array of points, got shape {pts.shape}")
    if len(pts) >= 2 and np.allclose(pts[0], pts[-1]):
        pts = pts[:-1]
    if len(pts) < 3:
        raise ValueError(f"{name} needs at least 3 distinct vertices, got {len(pts)}")
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"{name} has non-finite coordinates")
    return pts


def resample_polygon(polygon: ArrayLike, size: float, min_points: int = 12, thin: float = 0.0) -> ResampledBoundary:
    """Resample a closed polygon at uniform arc length on a periodic cubic spline.

    Parameters
    ----------
    polygon : (N, 2) array_like
        Closed boundary (first vertex not repeated; a repeated one is dropped).
        Either orientation; the result is counter-clockwise.
    size : float
        Target spacing; ``M = max(min_points, ceil(L / size))`` points.
    min_points : int
        Lower bound on ``M``.
    thin : float
        Drop input vertices closer than ``thin`` to the previous kept one
        before fitting. Marching-squares contours have vertices a tiny
        fraction of a cell apart where the contour passes near a grid node;
        an interpolating spline through those wiggles (its derivatives
        amplify the O(h^2) vertex errors by 1/spacing). The FE stepper uses
        a quarter of the grid spacing.

    Returns
    -------
    ResampledBoundary
    """
    if not (size > 0 and math.isfinite(size)):
        raise ValueError(f"size must be a positive number, got {size}")
    pts = _check_polygon(polygon)
    if polygon_area(pts) < 0:
        pts = pts[::-1]
    # Drop repeated vertices (zero chords break the chord-length parameter).
    chord = np.linalg.norm(np.diff(np.vstack([pts, pts[:1]]), axis=0), axis=1)
    keep = chord > 1e-12 * max(chord.max(), 1e-300)
    pts = pts[keep]
    if thin > 0 and len(pts) > 6:
        # one vectorised pass: drop a vertex that follows its predecessor within `thin`
        # (isolated close pairs are what marching squares makes)
        gap = np.linalg.norm(pts - np.roll(pts, 1, axis=0), axis=1)
        close = gap < thin
        close[0] = False
        if (~close).sum() >= 6:
            pts = pts[~close]
    chord = np.linalg.norm(np.diff(np.vstack([pts, pts[:1]]), axis=0), axis=1)
    if len(pts) < 3:
        raise ValueError("polygon needs at least 3 distinct vertices")
    u = np.concatenate([[0.0], np.cumsum(chord)])
    closed = np.vstack([pts, pts[:1]])
    sp_u = CubicSpline(u, closed, bc_type="periodic")
    # Arc length s(u) of the spline: trapezoid rule on 8 sub-intervals per chord
    # (only where the points sit along the curve depends on it, not the curve).
    nfine = 8 * len(pts)
    uf = np.linspace(0.0, u[-1], nfine + 1)
    d = sp_u(uf, 1)
    speed = np.linalg.norm(d, axis=1)
    s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(uf))])
    length = float(s[-1])
    m = max(int(min_points), int(math.ceil(length / size)))
    s_targets = np.linspace(0.0, length, 2 * m + 1)[:-1]
    u_targets = np.interp(s_targets, s, uf)
    samples = sp_u(u_targets)
    # Re-parametrise by arc length: a periodic spline through the samples.
    s_closed = np.concatenate([s_targets, [length]])
    spline = CubicSpline(s_closed, np.vstack([samples, samples[:1]]), bc_type="periodic")
    return ResampledBoundary(samples[0::2].copy(), samples[1::2].copy(), length, spline)


_gmsh_ready = False


def gmsh_initialize() -> Any:
    """Initialise gmsh once per process (terminal output off) and return the module."""
    global _gmsh_ready
    import gmsh

    if not gmsh.isInitialized():
        # gmsh's C++ initialisation puts its own handlers on SIGTERM and SIGINT; the time loop's (finish the step,
        # write a checkpoint) must stay in place, so the Python-level handlers are re-installed after it
        handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGINT)}
        try:
            gmsh.initialize(readConfigFiles=False, interruptible=False)
        except TypeError:  # older gmsh without `interruptible`
            gmsh.initialize(readConfigFiles=False)
        for sig, handler in handlers.items():
            if handler is not None and threading.current_thread() is threading.main_thread():
                signal.signal(sig, handler)
        _gmsh_ready = False
    if not _gmsh_ready:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.Verbosity", 1)
        _gmsh_ready = True
    return gmsh


def mesh_polygon(
    polygon: ArrayLike | ResampledBoundary,
    size: float,
    order: int = 1,
    algorithm: int = 6,
    smoothing: int = 1,
) -> CellMesh:
    """Triangle mesh of the region inside a closed polygon.

    Parameters
    ----------
    polygon : (N, 2) array_like or ResampledBoundary
        The boundary; a raw polygon is first resampled with
        :func:`resample_polygon` at ``size``.
    size : float
        Target triangle size (inside and along the boundary).
    order : int
        1: straight triangles; 2: six-node triangles whose boundary mid-edge
        nodes lie on the spline (curved boundary, for P2).
    algorithm : int
        gmsh ``Mesh.Algorithm`` (6 = Frontal-Delaunay).
    smoothing : int
        gmsh ``Mesh.Smoothing`` passes (default 1, gmsh's default). 0 saves
        about a third of ``generate`` (1.5 of 4.3 ms at 500 triangles) with
        minimum angles still above 30 degrees, but the pointwise flux of P2
        on curved meshes then converged at rate 1.76 instead of 2 (the disk
        at rest, h = 0.1 ... 0.0125), so the stepper keeps the pass.

    Returns
    -------
    CellMesh
    """
    if order not in (1, 2):
        raise ValueError(f"order must be 1 or 2, got {order}")
    if not (size > 0 and math.isfinite(size)):
        raise ValueError(f"size must be a positive number, got {size}")
    rb = polygon if isinstance(polygon, ResampledBoundary) else resample_polygon(polygon, size)
    pts = rb.points
    m = len(pts)
    gmsh = gmsh_initialize()
    name = f"cell{next(_model_ids)}"
    gmsh.model.add(name)
    try:
        geo = gmsh.model.geo
        ptags = [geo.addPoint(float(x), float(y), 0.0, size) for x, y in pts]
        ltags = [geo.addLine(ptags[i], ptags[(i + 1) % m]) for i in range(m)]
        loop = geo.addCurveLoop(ltags)
        surf = geo.addPlaneSurface([loop])
        for lt in ltags:
            geo.mesh.setTransfiniteCurve(lt, 2)  # one segment per polygon edge
        geo.synchronize()
        gmsh.model.addPhysicalGroup(2, [surf], 1)
        gmsh.option.setNumber("Mesh.Algorithm", algorithm)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 1)
        gmsh.option.setNumber("Mesh.Smoothing", int(smoothing))
        gmsh.model.mesh.generate(2)
        if order == 2:
            gmsh.model.mesh.setOrder(2)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        etype = 9 if order == 2 else 2
        _, enodes = gmsh.model.mesh.getElementsByType(etype, surf)
        # The boundary mid nodes of each line, in loop order (only the curved mesh moves them; one API call
        # per line, about 1 ms per remesh, so not for straight meshes).
        lnodes = []
        if order == 2:
            for lt in ltags:
                _, ln = gmsh.model.mesh.getElementsByType(8, lt)
                lnodes.append(ln)
    finally:
        gmsh.model.remove()
    nn = 6 if order == 2 else 3
    x = coords.reshape(-1, 3)[:, :2]
    index = np.empty(int(tags.max()) + 1, dtype=np.int64)
    index[tags.astype(np.int64)] = np.arange(len(tags))
    cells = index[enodes.astype(np.int64)].reshape(-1, nn)
    if order == 2:
        # Move boundary mid-edge nodes onto the spline (the curved boundary).
        lines = np.array([index[ln.astype(np.int64)] for ln in lnodes])  # (m, 3)
        x = x.copy()
        x[lines[:, 2]] = rb.midpoints
        mid = rb.midpoints
    else:
        mid = 0.5 * (pts + np.roll(pts, -1, axis=0))
    cells = cells[:, compat.gmsh_triangle_perm(nn)]
    msh = compat.mesh_from_arrays(cells, x, degree=order)
    facets = compat.exterior_facets(msh)
    if len(facets) != m:
        raise RuntimeError(f"gmsh mesh has {len(facets)} boundary facets, expected {m}")
    log.debug("meshed %d boundary points -> %d triangles", m, len(cells))
    return CellMesh(msh, facets, pts, mid, order, float(size), rb)
