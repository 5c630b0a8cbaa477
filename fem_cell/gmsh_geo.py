"""gmsh in fem_cell: one session per process, and gmsh ``.geo`` files with their parameters.

The repository's ``meshes/`` folder holds the small geometries the tests and
demos use (``meshes/README.md`` lists them): the disk of the exact-solution
tests and the paper's four seed shapes. A ``.geo`` file's parameters are its
``DefineConstant[ name = {value, Name "Parameters/name"} ]`` entries, gmsh's
ONELAB numbers, so the same file is driven from the command line
(``gmsh -setnumber R 0.3 meshes/disk.geo -2``), from gmsh's API
(``gmsh.onelab.setNumber("Parameters/R", [0.3])``) and from here
(``geo_boundary(path, R=0.3)``).

Nothing here needs DOLFINx: a scene's shape may be a ``.geo`` file on a
machine without it (the level set starts from :func:`geo_boundary`).
:func:`fem_cell.fe.meshing.mesh_geo` meshes a ``.geo`` file into a DOLFINx
mesh on top of :func:`open_geo`.

Bad input (a missing file, a file gmsh rejects, no single closed boundary, an
unknown parameter) raises :class:`~fem_cell.errors.GeoFileError`, one line
naming the file (exit code 2 in the CLI).
"""

from __future__ import annotations

import contextlib
import itertools
import math
import signal
import sys
import threading
from pathlib import Path
from typing import Any, Iterator, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .errors import GeoFileError
from .schema import default
from .shapes import polygon_area, self_intersections

__all__ = ["gmsh_initialize", "meshes_dir", "geo_parameters", "open_geo", "GeoModel", "geo_boundary",
           "PARAMETER_PREFIX"]

#: ONELAB path of a ``.geo`` file's parameters: ``DefineConstant[ R = {0.5, Name "Parameters/R"} ]``.
PARAMETER_PREFIX = "Parameters/"

_REPO_MESHES = Path(__file__).resolve().parent.parent / "meshes"
#: Where ``pip install`` puts the ``.geo`` files (pyproject.toml's data-files) when there is no checkout.
_INSTALLED_MESHES = Path(sys.prefix) / "share" / "fem_cell" / "meshes"

_gmsh_ready = False
#: The gmsh options in force (set once per process, and again only when a call asks for other values).
_gmsh_options: dict[str, float] = {}
_model_ids = itertools.count()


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


def gmsh_set(gmsh: Any, **options: float) -> None:
    """Set gmsh options (``Mesh_Algorithm`` for ``Mesh.Algorithm``) that differ from those in force."""
    for key, value in options.items():
        name = key.replace("_", ".", 1)
        if _gmsh_options.get(name) != value:
            gmsh.option.setNumber(name, value)
            _gmsh_options[name] = value


def meshes_dir() -> Path:
    """The folder of fem_cell's ``.geo`` files: the checkout's ``meshes/``, else the installed copy.

    Raises
    ------
    GeoFileError
        Neither exists (a package installed without its data files).
    """
    for d in (_REPO_MESHES, _INSTALLED_MESHES):
        if d.is_dir():
            return d
    raise GeoFileError(f"fem_cell's meshes/ folder not found (looked in {_REPO_MESHES} and {_INSTALLED_MESHES}); "
                       "pass the path of the .geo file")


def _check_path(path: str | Path) -> Path:
    p = Path(path)
    if not p.is_file():
        raise GeoFileError(f"{p}: .geo file not found")
    if p.suffix.lower() != ".geo":
        raise GeoFileError(f"{p}: expected a gmsh .geo file (a name ending in .geo)")
    return p


def _merge(gmsh: Any, path: Path, params: dict[str, float]) -> None:
    """Parse ``path`` into the current model with these ONELAB parameters; gmsh's first error as GeoFileError."""
    # A parse starts from a clean slate: the parser keeps the variables of the previous file (a DefineConstant
    # would keep their values), ONELAB the previous overrides.
    gmsh.parser.clear()
    gmsh.onelab.clear()
    for name, value in params.items():
        gmsh.onelab.setNumber(PARAMETER_PREFIX + name, [value])
    # gmsh's default (AbortOnError 2) throws out of the parser at the first error, which leaves the rest of the
    # file in its lexer: every later parse in this process would then fail. With 0 it reads to the end; its
    # errors are collected from the logger instead.
    abort = gmsh.option.getNumber("General.AbortOnError")
    gmsh.option.setNumber("General.AbortOnError", 0)
    gmsh.logger.start()
    try:
        gmsh.merge(str(path))
        errors = [m for m in gmsh.logger.get() if m.startswith("Error")]
    finally:
        gmsh.logger.stop()
        gmsh.option.setNumber("General.AbortOnError", abort)
        # the file may set options of its own: those cached as in force are set again by the next mesh
        _gmsh_options.clear()
    if errors:
        msg = errors[0].split(":", 1)[1].strip()
        more = f" (and {len(errors) - 1} more errors)" if len(errors) > 1 else ""
        raise GeoFileError(f"{path}: gmsh rejects it: {msg}{more}")


_PARAMETERS: dict[tuple, dict[str, float]] = {}


def geo_parameters(path: str | Path) -> dict[str, float]:
    """The parameters a ``.geo`` file declares (its ``Parameters/`` ONELAB numbers) and their defaults.

    Raises
    ------
    GeoFileError
        The file is missing or gmsh rejects it.
    """
    p = _check_path(path)
    st = p.stat()
    key = (str(p.resolve()), st.st_mtime_ns, st.st_size)
    found = _PARAMETERS.get(key)
    if found is None:
        gmsh = gmsh_initialize()
        gmsh.model.add(f"geo{next(_model_ids)}")
        try:
            _merge(gmsh, p, {})
            found = {}
            for name in gmsh.onelab.getNames(PARAMETER_PREFIX.rstrip("/") + "/.*"):
                if name.startswith(PARAMETER_PREFIX):
                    value = gmsh.onelab.getNumber(name)
                    if len(value):
                        found[name[len(PARAMETER_PREFIX):]] = float(value[0])
        finally:
            gmsh.model.remove()
            gmsh.onelab.clear()
        _PARAMETERS[key] = found
    return dict(found)


class GeoModel(NamedTuple):
    """A ``.geo`` file open in gmsh (the current model, while :func:`open_geo`'s block runs).

    Attributes
    ----------
    gmsh : module
    surface : int
        The tag of its one plane surface.
    curves : list of int
        The curves of the surface's boundary, signed (negative: traversed backwards), in loop order.
    path : pathlib.Path
    """

    gmsh: Any
    surface: int
    curves: list[int]
    path: Path


def _boundary_loop(gmsh: Any, path: Path) -> tuple[int, list[int]]:
    """The one plane surface of the model and its boundary curves, signed, in loop order."""
    surfaces = gmsh.model.getEntities(2)
    if len(surfaces) != 1:
        what = "no surface" if not surfaces else f"{len(surfaces)} surfaces"
        raise GeoFileError(f"{path}: defines {what}; a cell geometry is one Plane Surface bounded by one "
                           "closed Curve Loop")
    surf = surfaces[0][1]
    curves = [int(t) for _, t in gmsh.model.getBoundary(surfaces, combined=False, oriented=True)]
    if not curves:
        raise GeoFileError(f"{path}: surface {surf} has no boundary curves; a cell geometry is one Plane Surface "
                           "bounded by one closed Curve Loop")
    ends = []
    for c in curves:
        pts = [int(t) for t in gmsh.model.getAdjacencies(1, abs(c))[1]]
        if len(pts) == 1:  # a closed curve (a Spline from its first point back to it)
            pts = pts * 2
        if len(pts) != 2:
            raise GeoFileError(f"{path}: curve {abs(c)} of the boundary has {len(pts)} end points")
        ends.append(pts if c > 0 else pts[::-1])
    # the curves must join head to tail into one closed loop (a second loop would be a hole)
    start = {e[0]: i for i, e in enumerate(ends)}
    if len(start) != len(ends):
        raise GeoFileError(f"{path}: the boundary of surface {surf} is not one closed curve loop "
                           "(a point starts two curves)")
    order, i = [], 0
    for _ in range(len(ends)):
        order.append(i)
        i = start.get(ends[i][1], -1)
        if i < 0:
            raise GeoFileError(f"{path}: the boundary of surface {surf} is not closed: curve {abs(curves[order[-1]])} "
                               "ends where no curve starts")
        if i == 0:
            break
    if len(order) != len(curves) or i != 0:
        raise GeoFileError(f"{path}: the boundary of surface {surf} is more than one closed curve loop (a hole?); "
                           "a cell geometry has one")
    return surf, [curves[k] for k in order]


@contextlib.contextmanager
def open_geo(path: str | Path, **params: float) -> Iterator[GeoModel]:
    """Open a ``.geo`` file in a new gmsh model with parameters set; the model is removed afterwards.

    Parameters
    ----------
    path : str or pathlib.Path
        The ``.geo`` file.
    **params : float
        Values of its parameters (:func:`geo_parameters` lists them), e.g. ``R=0.3``.

    Yields
    ------
    GeoModel

    Raises
    ------
    GeoFileError
        Missing file, a file gmsh rejects, an unknown parameter or a non-finite value, or not one plane
        surface bounded by one closed curve loop.
    """
    p = _check_path(path)
    known = geo_parameters(p)
    for name, value in params.items():
        if name not in known:
            listing = ", ".join(f"{k} = {v:g}" for k, v in known.items()) or "none"
            raise GeoFileError(f"{p}: unknown parameter {name!r}; its parameters: {listing}")
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                or not math.isfinite(value):
            raise GeoFileError(f"{p}: parameter {name} = {value!r}: expected a finite number")
    gmsh = gmsh_initialize()
    gmsh.model.add(f"geo{next(_model_ids)}")
    try:
        _merge(gmsh, p, {k: float(v) for k, v in params.items()})
        surf, curves = _boundary_loop(gmsh, p)
        yield GeoModel(gmsh, surf, curves, p)
    finally:
        gmsh.model.remove()
        gmsh.onelab.clear()


def _curve_points(gmsh: Any, curve: int, t: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.asarray(gmsh.model.getValue(1, abs(curve), t), dtype=float).reshape(-1, 3)[:, :2]


def geo_boundary(path: str | Path, n: int = default("shape.n_points"), **params: float) -> NDArray[np.float64]:
    """The boundary of a ``.geo`` file's surface as a closed counter-clockwise polygon of about ``n`` vertices.

    The vertices lie on gmsh's curves (the exact arcs of a ``Circle`` or ``Ellipse``, the spline of a
    ``Spline``), every curve's end points among them, spaced evenly in arc length along each curve with
    the ``n`` points shared between the curves by their length.

    Parameters
    ----------
    path : str or pathlib.Path
        The ``.geo`` file.
    n : int
        Number of vertices (at least 3 per curve; the first is not repeated at the end).
    **params : float
        Parameter values, as for :func:`open_geo`.

    Raises
    ------
    GeoFileError
        As :func:`open_geo`, and a boundary that intersects itself.
    """
    if int(n) < 3:
        raise ValueError(f"n must be at least 3, got {n}")
    with open_geo(path, **params) as g:
        fine, lengths = [], []
        for c in g.curves:
            lo, hi = (float(v[0]) for v in g.gmsh.model.getParametrizationBounds(1, abs(c)))
            t = np.linspace(lo, hi, 64 * max(4, int(n) // len(g.curves)) + 1)
            if c < 0:
                t = t[::-1]
            xy = _curve_points(g.gmsh, c, t)
            s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
            fine.append((t, s))
            lengths.append(s[-1])
        total = float(sum(lengths))
        if not total > 0:
            raise GeoFileError(f"{g.path}: the boundary has zero length")
        pieces = []
        for c, (t, s), length in zip(g.curves, fine, lengths):
            k = max(3, int(round(n * length / total)))
            # k points from the curve's start, evenly in arc length (the next curve starts at this one's end)
            pieces.append(_curve_points(g.gmsh, c, np.interp(np.linspace(0.0, length, k + 1)[:-1], s, t)))
        pts = np.vstack(pieces)
        where = g.path
    hits = self_intersections(pts)
    if hits:
        raise GeoFileError(f"{where}: the boundary intersects itself near {tuple(np.round(pts[hits[0][0]], 6))}")
    if polygon_area(pts) < 0:
        pts = pts[::-1].copy()
    return pts
