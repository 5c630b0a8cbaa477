"""Cell meshes from boundary polygons: resample, mesh with gmsh, build the DOLFINx mesh.

The moving-boundary solver remeshes every step from the zero contour of the
level set. A raw contour has vertices wherever the contour crosses grid
lines, some very close together, and gmsh would keep each and grade the
interior from the tiniest edge, so the polygon is first resampled:

1. :func:`resample_polygon` fits a periodic cubic spline
   (:class:`~fem_cell.fe.spline.PeriodicSpline`, chord length parameter)
   through the vertices and places ``ceil(P / size)``
   points at uniform arc length along it;
2. :func:`mesh_polygon` meshes that polygon with gmsh's geo kernel (2-5x
   faster than OCC here), one boundary segment per polygon edge
   (transfinite curves), triangles of the target size inside; with
   ``order=2`` the mid-edge boundary nodes are moved onto the spline
   (a curved, second-order boundary for P2);
3. the DOLFINx mesh is built straight from gmsh's node and element arrays
   with ``dolfinx.mesh.create_mesh`` on ``MPI.COMM_SELF`` (2-3x faster than
   ``gmshio.model_to_mesh``).

:func:`mesh_geo` meshes a gmsh ``.geo`` file instead (``meshes/disk.geo`` for
the verification): gmsh meshes the file's own curves, so the boundary nodes lie
on the exact circle or ellipse, and the same ``CellMesh`` comes out.

gmsh is initialised once per process (terminal output off,
:func:`fem_cell.gmsh_geo.gmsh_initialize`); every mesh is a fresh gmsh model
that is removed afterwards.
"""

from __future__ import annotations

import itertools
import logging
import math
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from . import dolfinx_compat as compat
from ..errors import GeoFileError
from ..gmsh_geo import _gmsh_options  # noqa: F401  (benchmarks clear it)
from ..gmsh_geo import geo_parameters, gmsh_initialize, open_geo
from ..gmsh_geo import gmsh_set as _gmsh_set
from ..shapes import polygon_area, self_intersections
from .spline import PeriodicSpline

__all__ = ["CONTOUR_THIN", "ResampledBoundary", "CellMesh", "resample_polygon", "boundary_moments", "mesh_polygon",
           "mesh_geo", "gmsh_initialize", "gmsh_triangulate", "BOUNDARY_FORMS"]

log = logging.getLogger(__name__)

_model_ids = itertools.count()


#: The FE stepper's ``thin`` of :func:`resample_polygon`, in grid cells: marching squares puts contour vertices a
#: tiny fraction of a cell apart where the contour passes near a grid node, and an interpolating spline through
#: them wiggles (its derivatives amplify the vertices' O(h^2) errors by one over their spacing).
CONTOUR_THIN = 0.25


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
    spline : PeriodicSpline
        The periodic cubic spline ``s -> (x, y)``, ``s`` in ``[0, length]`` (arc length).
    arclength : (2M,) ndarray or None
        Arc-length positions of the points and midpoints, interleaved
        (``points[i]`` at ``arclength[2 i]``); ``None``: uniform, ``i length / (2 M)``
        (every resampled boundary; a mesh of a ``.geo`` file has gmsh's spacing).
    """

    points: NDArray[np.float64]
    midpoints: NDArray[np.float64]
    length: float
    spline: PeriodicSpline
    arclength: NDArray[np.float64] | None = None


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


def _allclose_point(a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
    """``np.allclose(a, b)`` of two points (its tolerances, equal infinities close, NaN not), without the
    array machinery."""
    return all(x == y or abs(x - y) <= 1e-8 + 1e-5 * abs(y) for x, y in zip(a.tolist(), b.tolist()))


@njit(cache=True)
def _chords(pts):  # pragma: no cover - compiled
    """``|p_{k+1} - p_k|`` around the closed polygon (the last to the first), as ``np.linalg.norm`` of the
    differences."""
    n = pts.shape[0]
    out = np.empty(n)
    for k in range(n):
        q = k + 1 if k + 1 < n else 0
        dx, dy = pts[q, 0] - pts[k, 0], pts[q, 1] - pts[k, 1]
        out[k] = math.sqrt(dx * dx + dy * dy)
    return out


@njit(cache=True)
def _fit_vertices(pts, thin):  # pragma: no cover - compiled
    """The vertices :func:`resample_polygon` fits: counter-clockwise, repeated vertices dropped, a vertex
    within ``thin`` of its predecessor dropped (when 6 stay); returns them closed (the first repeated) and
    their chord-length parameter. The operations of the numpy form, so the same values."""
    n = pts.shape[0]
    area2 = 0.0  # the sign of the shoelace sum: the orientation
    for k in range(n):
        q = k + 1 if k + 1 < n else 0
        area2 += pts[k, 0] * pts[q, 1] - pts[q, 0] * pts[k, 1]
    if area2 < 0.0:
        pts = pts[::-1]
    chord = _chords(pts)
    cut = 1e-12 * max(chord.max(), 1e-300)
    pts = pts[chord > cut]
    n = pts.shape[0]
    if n == 0:  # all vertices the same point
        return np.empty((0, 2)), np.zeros(1)
    if thin > 0 and n > 6:
        keep = np.empty(n, np.bool_)
        for k in range(n):
            dx, dy = pts[k, 0] - pts[k - 1, 0], pts[k, 1] - pts[k - 1, 1]  # k - 1 = -1: the last
            keep[k] = k == 0 or not math.sqrt(dx * dx + dy * dy) < thin
        if keep.sum() >= 6:
            pts = pts[keep]
    n = pts.shape[0]
    chord = _chords(pts)
    u = np.empty(n + 1)
    u[0] = 0.0
    acc = 0.0
    for k in range(n):
        acc = chord[k] if k == 0 else acc + chord[k]
        u[k + 1] = acc
    closed = np.empty((n + 1, 2))
    closed[:n] = pts
    closed[n] = pts[0]
    return closed, u


@njit(cache=True)
def _arc_length(d, uf):  # pragma: no cover - compiled
    """The trapezoid-rule arc length ``s(uf)`` from the spline's derivative ``d`` at ``uf`` (the operations of
    ``cumsum(0.5 (|d_{k+1}| + |d_k|) diff(uf))``)."""
    n = uf.shape[0]
    s = np.empty(n)
    s[0] = 0.0
    prev = math.sqrt(d[0, 0] * d[0, 0] + d[0, 1] * d[0, 1])
    acc = 0.0
    for k in range(n - 1):
        cur = math.sqrt(d[k + 1, 0] * d[k + 1, 0] + d[k + 1, 1] * d[k + 1, 1])
        t = 0.5 * (cur + prev) * (uf[k + 1] - uf[k])
        acc = t if k == 0 else acc + t
        s[k + 1] = acc
        prev = cur
    return s


def _check_polygon(polygon: ArrayLike, name: str = "polygon") -> NDArray[np.float64]:
    pts = np.asarray(polygon, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"{name} must be an (N, 2) array of points, got shape {pts.shape}")
    if len(pts) >= 2 and _allclose_point(pts[0], pts[-1]):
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
    # Counter-clockwise; repeated vertices dropped (zero chords break the chord-length parameter); with
    # `thin`, a vertex that follows its predecessor within it dropped (isolated close pairs are what marching
    # squares makes): one compiled pass
    closed, u = _fit_vertices(np.ascontiguousarray(pts), float(thin))
    if len(closed) - 1 < 3:
        raise ValueError("polygon needs at least 3 distinct vertices")
    sp_u = PeriodicSpline.interpolate(u, closed)
    # Arc length s(u) of the spline: trapezoid rule on 8 sub-intervals per chord
    # (only where the points sit along the curve depends on it, not the curve).
    nfine = 8 * (len(closed) - 1)
    uf = np.linspace(0.0, u[-1], nfine + 1)
    s = _arc_length(sp_u(uf, 1), uf)
    length = float(s[-1])
    m = max(int(min_points), int(math.ceil(length / size)))
    s_targets = np.linspace(0.0, length, 2 * m + 1)[:-1]
    u_targets = np.interp(s_targets, s, uf)
    samples = sp_u(u_targets)
    # Re-parametrise by arc length: a periodic spline through the samples (closed by construction, at
    # increasing knots)
    s_closed = np.empty(2 * m + 1)
    s_closed[:-1], s_closed[-1] = s_targets, length
    closed_samples = np.empty((2 * m + 1, 2))
    closed_samples[:-1], closed_samples[-1] = samples, samples[0]
    spline = PeriodicSpline.interpolate(s_closed, closed_samples, check=False)
    return ResampledBoundary(samples[0::2].copy(), samples[1::2].copy(), length, spline)


_GAUSS5 = np.polynomial.legendre.leggauss(5)


def boundary_moments(rb: ResampledBoundary) -> tuple[float, float, float]:
    """Area and centroid of the region the spline of ``rb`` bounds.

    Green's theorem, ``A = 1/2 (x dy - y dx)``, ``A xc = x^2/2 dy``, ``A yc = -y^2/2 dx`` integrated
    around the curve by 5-point Gauss-Legendre on each cubic piece: exact, the integrands being
    polynomials of degree <= 8 there. The polygon of the vertices instead cuts every chord's
    segment off the curve (a relative ``O((l kappa)^2)`` deficit for chords of length ``l``).

    Returns
    -------
    (area, xc, yc)
    """
    knots = rb.spline.x
    lo, half = knots[:-1], 0.5 * np.diff(knots)
    xg, wg = _GAUSS5
    s = (lo + half)[:, None] + half[:, None] * xg[None, :]
    w = (half[:, None] * wg[None, :]).ravel()
    p, dp = rb.spline.derivatives(s.ravel(), 1)
    x, y, dx, dy = p[:, 0], p[:, 1], dp[:, 0], dp[:, 1]
    area = 0.5 * float(np.dot(w, x * dy - y * dx))
    return area, 0.5 * float(np.dot(w, x * x * dy)) / area, -0.5 * float(np.dot(w, y * y * dx)) / area


#: How the boundary is handed to gmsh (see :func:`mesh_polygon`).
BOUNDARY_FORMS = ("discrete", "geo")


def gmsh_triangulate(
    pts: NDArray[np.float64],
    size: float,
    order: int = 1,
    boundary: str = "discrete",
    algorithm: int = 6,
    smoothing: int = 1,
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.int64] | None]:
    """gmsh's triangulation of a polygon whose vertices are kept as the boundary nodes.

    Parameters
    ----------
    pts : (m, 2) array
        Counter-clockwise boundary vertices; each polygon edge is one boundary edge of the mesh.
    size : float
        Target triangle size inside.
    order : int
        1 (3-node) or 2 (6-node triangles, mid-edge nodes on the chords).
    boundary : {"discrete", "geo"}
        ``"discrete"``: one discrete curve carrying the polygon as its 1D mesh (three array calls);
        ``"geo"``: a geo point and line per vertex, each line transfinite with one segment (about
        3m API calls).
    algorithm, smoothing : int
        gmsh ``Mesh.Algorithm`` and ``Mesh.Smoothing``.

    Returns
    -------
    x : (N, 2) array
        Node coordinates.
    cells : (M, 3 or 6) int array
        Triangles in gmsh's node order, indices into ``x``.
    edge_mid : (m,) int array or None
        For ``order=2``: the node index of the mid-point of polygon edge ``i`` (vertex ``i`` to ``i + 1``).
    """
    if boundary not in BOUNDARY_FORMS:
        raise ValueError(f"boundary must be one of {BOUNDARY_FORMS}, got {boundary!r}")
    m = len(pts)
    gmsh = gmsh_initialize()
    _gmsh_set(gmsh, Mesh_Algorithm=int(algorithm), Mesh_Smoothing=int(smoothing),
              Mesh_MeshSizeExtendFromBoundary=1, Mesh_MeshSizeMax=float(size))
    gmsh.model.add(f"cell{next(_model_ids)}")
    try:
        if boundary == "discrete":
            # the polygon as the given 1D mesh of one discrete curve: gmsh meshes the plane surface it bounds
            # and keeps the curve's nodes and edges as they are
            ids = np.arange(1, m + 1, dtype=np.uint64)
            gmsh.model.addDiscreteEntity(1, 1)
            gmsh.model.mesh.addNodes(1, 1, ids, np.column_stack([pts, np.zeros(m)]).ravel())
            gmsh.model.mesh.addElementsByType(1, 1, ids, np.column_stack([ids, np.roll(ids, -1)]).ravel())
            surf = gmsh.model.geo.addPlaneSurface([gmsh.model.geo.addCurveLoop([1])])
            gmsh.model.geo.synchronize()
            lines = [1]
        else:
            geo = gmsh.model.geo
            ptags = [geo.addPoint(float(x), float(y), 0.0, size) for x, y in pts]
            lines = [geo.addLine(ptags[i], ptags[(i + 1) % m]) for i in range(m)]
            surf = geo.addPlaneSurface([geo.addCurveLoop(lines)])
            for lt in lines:
                geo.mesh.setTransfiniteCurve(lt, 2)  # one segment per polygon edge
            geo.synchronize()
        gmsh.model.mesh.generate(2)
        if order == 2:
            gmsh.model.mesh.setOrder(2)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        _, enodes = gmsh.model.mesh.getElementsByType(9 if order == 2 else 2, surf)
        lnodes = None
        if order == 2:  # the 3-node boundary lines: (start, end, mid) node tags
            lnodes = np.concatenate([gmsh.model.mesh.getElementsByType(8, lt)[1] for lt in lines])
    finally:
        gmsh.model.remove()
    index = np.empty(int(tags.max()) + 1, dtype=np.int64)
    index[tags.astype(np.int64)] = np.arange(len(tags))
    x = coords.reshape(-1, 3)[:, :2]
    cells = index[enodes.astype(np.int64)].reshape(-1, 6 if order == 2 else 3)
    edge_mid = None
    if lnodes is not None:
        ln = index[lnodes.astype(np.int64)].reshape(-1, 3)
        # polygon vertex i is node i in both forms (the first nodes gmsh numbers); place each line by its start
        start = np.where(np.roll(np.arange(m), -1)[ln[:, 0] % m] == ln[:, 1], ln[:, 0], ln[:, 1])
        if not (np.all(np.sort(start) == np.arange(m)) and np.allclose(x[:m], pts, rtol=0, atol=1e-12)):
            raise RuntimeError("gmsh renumbered the boundary vertices; cannot place the mid-edge nodes")
        edge_mid = np.empty(m, dtype=np.int64)
        edge_mid[start] = ln[:, 2]
    return x, cells, edge_mid


def mesh_polygon(
    polygon: ArrayLike | ResampledBoundary,
    size: float,
    order: int = 1,
    algorithm: int = 6,
    smoothing: int = 1,
    boundary: str = "geo",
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
        gmsh ``Mesh.Algorithm``: 6 (Frontal-Delaunay, default), 5 (Delaunay), 1 (MeshAdapt), ...
    smoothing : int
        gmsh ``Mesh.Smoothing`` passes (default 1, gmsh's; the FE stepper uses 0 for straight meshes).
        Measured (``benchmarks/bench_meshing.py``, ``docs/performance.md``): the pass costs about as
        much as the rest of gmsh's work and raises the smallest angle from 33 to 38 degrees
        (Frontal-Delaunay; Delaunay: 28 to 32 at 20 % less time without it). The curved P2 flux needs
        it: without it the pointwise flux of the disk at rest converged at rate 1.76 instead of 2
        (h = 0.1 ... 0.0125).
    boundary : {"geo", "discrete"}
        How the polygon is handed to gmsh (:func:`gmsh_triangulate`). ``"discrete"`` takes three API
        calls instead of about three per vertex (10-30 % of gmsh's time) and gives meshes of the same
        size and quality, but not always the same mesh (the traveling solver's disk mesh differs), so the
        default stays ``"geo"`` and the FE stepper asks for ``"discrete"``.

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
    x, cells, edge_mid = gmsh_triangulate(pts, size, order, boundary, algorithm, smoothing)
    if order == 2:
        # Move boundary mid-edge nodes onto the spline (the curved boundary).
        x = x.copy()
        x[edge_mid] = rb.midpoints
        mid = rb.midpoints
    else:
        mid = 0.5 * (pts + np.roll(pts, -1, axis=0))
    cells = cells[:, compat.gmsh_triangle_perm(cells.shape[1])]
    msh = compat.mesh_from_arrays(cells, x, degree=order)
    facets = compat.exterior_facets(msh)
    if len(facets) != m:
        raise RuntimeError(f"gmsh mesh has {len(facets)} boundary facets, expected {m}")
    log.debug("meshed %d boundary points -> %d triangles", m, len(cells))
    return CellMesh(msh, facets, pts, mid, order, float(size), rb)


def _curve_spline(nodes: NDArray[np.float64]) -> tuple[PeriodicSpline, NDArray[np.float64]]:
    """Periodic cubic spline by arc length through points on a closed curve, and the points' arc positions.

    Returns ``(spline, s)`` with ``s`` of length ``len(nodes) + 1`` (``s[-1]`` the length).
    """
    closed = np.vstack([nodes, nodes[:1]])
    u = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))])
    sp_u = PeriodicSpline.interpolate(u, closed)
    # arc length s(u): trapezoid rule on 8 sub-intervals per chord, as in resample_polygon
    uf = np.linspace(0.0, u[-1], 8 * len(nodes) + 1)
    speed = np.linalg.norm(sp_u(uf, 1), axis=1)
    sf = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(uf))])
    s = np.interp(u, uf, sf)
    return PeriodicSpline.interpolate(s, closed), s


def _boundary_cycle(edges: NDArray[np.int64], path: Path) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Order boundary edges ``(a, b)`` into one cycle.

    Returns ``(vertices, edge)``: edge ``edge[i]`` joins ``vertices[i]`` to ``vertices[i + 1]``.
    """
    incident: dict[int, list[int]] = {}
    for e, (a, b) in enumerate(edges.tolist()):
        incident.setdefault(a, []).append(e)
        incident.setdefault(b, []).append(e)
    if any(len(v) != 2 for v in incident.values()):
        raise GeoFileError(f"{path}: the meshed boundary is not one closed curve (a vertex on "
                           f"{max(len(v) for v in incident.values())} boundary edges)")
    m = len(edges)
    verts, order = np.empty(m, dtype=np.int64), np.empty(m, dtype=np.int64)
    v, e = int(edges[0, 0]), 0
    for i in range(m):
        verts[i], order[i] = v, e
        a, b = edges[e]
        v = int(b if a == v else a)
        e = incident[v][0] if incident[v][0] != e else incident[v][1]
        if v == verts[0] and i < m - 1:
            raise GeoFileError(f"{path}: the meshed boundary is more than one closed curve (a hole?)")
    return verts, order


def _check_boundary_mesh(gmsh: Any, g: Any) -> None:
    """A self-intersecting boundary as GeoFileError (gmsh's 2D meshers do not return on one)."""
    tags, coords, _ = gmsh.model.mesh.getNodes(1, -1, includeBoundary=True)
    index = {int(t): i for i, t in enumerate(tags)}
    lines = np.concatenate([gmsh.model.mesh.getElementsByType(1, abs(c))[1] for c in g.curves])
    edges = np.array([index[int(t)] for t in lines], dtype=np.int64).reshape(-1, 2)
    verts, _ = _boundary_cycle(edges, g.path)
    x = coords.reshape(-1, 3)[:, :2]
    hits = self_intersections(x[verts])
    if hits:
        raise GeoFileError(f"{g.path}: the boundary intersects itself near "
                           f"{tuple(np.round(x[verts[hits[0][0]]], 6))}")


def mesh_geo(path: str | Path, size: float, order: int = 1, algorithm: int = 6, smoothing: int = 1,
             **params: float) -> CellMesh:
    """Triangle mesh of the surface of a gmsh ``.geo`` file (e.g. ``meshes/disk.geo``).

    gmsh meshes the file's own curves (the exact arcs of a ``Circle`` or
    ``Ellipse``), so the boundary nodes lie on them, and with ``order=2``
    so do the mid-edge nodes (gmsh places them on the curve). The DOLFINx
    mesh is built as :func:`mesh_polygon` builds it.

    Parameters
    ----------
    path : str or pathlib.Path
        The ``.geo`` file: one plane surface bounded by one closed curve loop.
    size : float
        Target triangle size (gmsh's ``Mesh.MeshSizeMax``; also the file's ``lc`` parameter, if it has one
        and ``lc`` is not given).
    order : int
        1: straight triangles; 2: six-node triangles, curved along the boundary.
    algorithm, smoothing : int
        gmsh ``Mesh.Algorithm`` and ``Mesh.Smoothing``, as for :func:`mesh_polygon`.
    **params : float
        Values of the file's parameters (:func:`fem_cell.gmsh_geo.geo_parameters`), e.g. ``R=0.3``.

    Returns
    -------
    CellMesh
        Its ``resampled`` is a periodic spline through the boundary nodes, with their arc-length
        positions (gmsh's spacing, even along each curve).

    Raises
    ------
    GeoFileError
        The file is missing, gmsh rejects or cannot mesh it, it is not one surface bounded by one closed
        curve loop, or a parameter is unknown.
    """
    if order not in (1, 2):
        raise ValueError(f"order must be 1 or 2, got {order}")
    if not (size > 0 and math.isfinite(size)):
        raise ValueError(f"size must be a positive number, got {size}")
    if "lc" in geo_parameters(path):
        params.setdefault("lc", float(size))
    with open_geo(path, **params) as g:
        gmsh = g.gmsh
        _gmsh_set(gmsh, Mesh_Algorithm=int(algorithm), Mesh_Smoothing=int(smoothing),
                  Mesh_MeshSizeExtendFromBoundary=1, Mesh_MeshSizeMax=float(size))
        try:
            gmsh.model.mesh.generate(1)
            _check_boundary_mesh(gmsh, g)
            gmsh.model.mesh.generate(2)
            if order == 2:
                gmsh.model.mesh.setOrder(2)
        except Exception as exc:  # gmsh raises a bare Exception with its message
            if isinstance(exc, GeoFileError):
                raise
            raise GeoFileError(f"{g.path}: gmsh cannot mesh it: {exc}") from None
        tags, coords, _ = gmsh.model.mesh.getNodes()
        _, enodes = gmsh.model.mesh.getElementsByType(9 if order == 2 else 2, g.surface)
        lnodes = np.concatenate([gmsh.model.mesh.getElementsByType(8 if order == 2 else 1, abs(c))[1]
                                 for c in g.curves])
        where = g.path
    index = np.empty(int(tags.max()) + 1, dtype=np.int64)
    index[tags.astype(np.int64)] = np.arange(len(tags))
    x = coords.reshape(-1, 3)[:, :2].copy()
    cells = index[enodes.astype(np.int64)].reshape(-1, 6 if order == 2 else 3)
    lines = index[lnodes.astype(np.int64)].reshape(-1, 3 if order == 2 else 2)
    verts, edge = _boundary_cycle(lines[:, :2], where)
    if polygon_area(x[verts]) < 0:
        verts, edge = verts[::-1].copy(), np.roll(edge[::-1], -1)
    pts = x[verts]
    m = len(pts)
    if order == 2:
        mid = x[lines[edge, 2]]
        nodes = np.empty((2 * m, 2))
        nodes[0::2], nodes[1::2] = pts, mid
        spline, s = _curve_spline(nodes)
        arclength = s[:-1]
    else:
        mid = 0.5 * (pts + np.roll(pts, -1, axis=0))
        spline, s = _curve_spline(pts)
        arclength = np.empty(2 * m)
        arclength[0::2], arclength[1::2] = s[:-1], 0.5 * (s[:-1] + s[1:])
    rb = ResampledBoundary(pts, mid if order == 2 else spline(arclength[1::2]), float(s[-1]), spline, arclength)
    cells = cells[:, compat.gmsh_triangle_perm(cells.shape[1])]
    msh = compat.mesh_from_arrays(cells, x, degree=order)
    facets = compat.exterior_facets(msh)
    if len(facets) != m:
        raise RuntimeError(f"gmsh mesh of {where} has {len(facets)} boundary facets, expected {m}")
    log.debug("meshed %s: %d boundary edges -> %d triangles", where, m, len(cells))
    return CellMesh(msh, facets, pts, mid, order, float(size), rb)
