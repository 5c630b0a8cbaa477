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

__all__ = ["ResampledBoundary", "CellMesh", "resample_polygon", "mesh_polygon", "gmsh_initialize", "gmsh_triangulate",
           "BOUNDARY_FORMS"]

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
#: The gmsh options in force (set once per process, and again only when a call asks for other values).
_gmsh_options: dict[str, float] = {}

#: How the boundary is handed to gmsh (see :func:`mesh_polygon`).
BOUNDARY_FORMS = ("discrete", "geo")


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
        _gmsh_options.clear()
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.Verbosity", 1)
        _gmsh_ready = True
    return gmsh


def _gmsh_set(gmsh: Any, **options: float) -> None:
    """Set gmsh options (``Mesh_Algorithm`` for ``Mesh.Algorithm``) that differ from those in force."""
    for key, value in options.items():
        name = key.replace("_", ".", 1)
        if _gmsh_options.get(name) != value:
            gmsh.option.setNumber(name, value)
            _gmsh_options[name] = value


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
