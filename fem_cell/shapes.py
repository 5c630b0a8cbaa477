"""Initial cell shapes: the paper's four seeds and user polygons.

A shape is returned as a closed polygon: an ``(N, 2)`` array of vertices,
counter-clockwise, *without* repeating the first vertex. Polygon files, on
the other hand, list ``x, y`` per line; the first point may be repeated at
the end, and a list that does not repeat it is closed implicitly (as
matplotlib, shapely and gmsh's curve loops do), which the log says.

The paper's parametrisations (section 3)::

    circle   (x, y) = c + r (cos u, sin u)                                  r = 0.5
    ellipse  (x, y) = c + (a cos u, b sin u)                                a = 0.4, b = 0.7
    peanut   (x, y) = c + (sqrt(0.3 + 0.25 cos 2u) cos u, sqrt(0.3 + 0.25 sin 2u) sin u)
    petal    (x, y) = c + (sqrt(0.455 + 0.15 cos 8u) cos u, sqrt(0.455 + 0.15 sin 8u) sin u)

with the centre c = (1.5, 1.5) for the peanut and the petal as printed.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from .schema import SHAPE_KINDS, default

log = logging.getLogger(__name__)

__all__ = [
    "SHAPE_KINDS",
    "parametric",
    "shape_polygon",
    "polygon_area",
    "polygon_perimeter",
    "polygon_centroid",
    "self_intersections",
    "read_polygon_file",
    "write_polygon_file",
    "PolygonFileError",
]

Curve = Callable[[NDArray[np.float64]], NDArray[np.float64]]


def _circle(radius: float) -> Curve:
    return lambda u: radius * np.stack([np.cos(u), np.sin(u)], axis=-1)


def _ellipse(a: float, b: float) -> Curve:
    return lambda u: np.stack([a * np.cos(u), b * np.sin(u)], axis=-1)


def _peanut(u: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.stack(
        [np.sqrt(0.3 + 0.25 * np.cos(2 * u)) * np.cos(u), np.sqrt(0.3 + 0.25 * np.sin(2 * u)) * np.sin(u)],
        axis=-1,
    )


def _petal(u: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.stack(
        [
            np.sqrt(0.13 * 3.5 + 0.15 * np.cos(8 * u)) * np.cos(u),
            np.sqrt(0.13 * 3.5 + 0.15 * np.sin(8 * u)) * np.sin(u),
        ],
        axis=-1,
    )


def parametric(kind: str, *, radius: float = default("shape.radius"), a: float = default("shape.a"),
               b: float = default("shape.b")) -> Curve:
    """Return the curve ``u -> (x, y)`` (about the origin) of a seed shape.

    Parameters
    ----------
    kind : {"circle", "ellipse", "peanut", "petal"}
        The seed shape.
    radius : float
        Circle radius.
    a, b : float
        Ellipse semi-axes along x and y.
    """
    if kind == "circle":
        return _circle(radius)
    if kind == "ellipse":
        return _ellipse(a, b)
    if kind == "peanut":
        return _peanut
    if kind == "petal":
        return _petal
    raise ValueError(f"kind must be one of {SHAPE_KINDS[:-1]}, got {kind!r}")


def shape_polygon(
    kind: str,
    center: tuple[float, float] = (0.0, 0.0),
    n: int = default("shape.n_points"),
    *,
    radius: float = default("shape.radius"),
    a: float = default("shape.a"),
    b: float = default("shape.b"),
) -> NDArray[np.float64]:
    """Sample a seed shape as a closed counter-clockwise polygon of ``n`` vertices."""
    u = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    pts = parametric(kind, radius=radius, a=a, b=b)(u) + np.asarray(center, dtype=float)
    if polygon_area(pts) < 0:
        pts = pts[::-1].copy()
    return pts


def polygon_area(pts: NDArray[np.float64]) -> float:
    """Signed area (shoelace), positive for counter-clockwise vertices."""
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def polygon_perimeter(pts: NDArray[np.float64]) -> float:
    """Length of the closed polygon."""
    return float(np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1).sum())


def polygon_centroid(pts: NDArray[np.float64]) -> NDArray[np.float64]:
    """Area centroid of the closed polygon."""
    x, y = pts[:, 0], pts[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * cross.sum()
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * area)


def _orient(a0: NDArray, a1: NDArray, b: NDArray) -> NDArray:
    """Twice the signed area of the triangles (a0, a1, b), broadcast."""
    return (a1[..., 0] - a0[..., 0]) * (b[..., 1] - a0[..., 1]) - (a1[..., 1] - a0[..., 1]) * (b[..., 0] - a0[..., 0])


def self_intersections(pts: NDArray[np.float64], max_report: int = 1) -> list[tuple[int, int]]:
    """Pairs ``(i, j)`` of non-adjacent edges of the closed polygon that cross.

    Edge ``i`` joins vertex ``i`` to vertex ``i+1``. Vectorised over edge
    pairs in blocks (O(N^2) work, fine for the few thousand vertices of a
    scene polygon); stops after ``max_report`` hits.
    """
    p = np.asarray(pts, dtype=float)
    q = np.roll(p, -1, axis=0)
    n = len(p)
    if n < 4:
        return []
    found: list[tuple[int, int]] = []
    block = max(1, 2_000_000 // n)
    j = np.arange(n)
    for i0 in range(0, n, block):
        i = np.arange(i0, min(n, i0 + block))[:, None]
        pi, qi = p[i], q[i]
        pj, qj = p[None, j], q[None, j]
        # two segments cross properly iff each separates the other's endpoints
        o1 = _orient(pi, qi, pj)
        o2 = _orient(pi, qi, qj)
        o3 = _orient(pj, qj, pi)
        o4 = _orient(pj, qj, qi)
        cross = (o1 * o2 < 0) & (o3 * o4 < 0)
        adjacent = (np.abs(i - j[None, :]) <= 1) | (np.abs(i - j[None, :]) == n - 1)
        hits = np.argwhere(cross & ~adjacent & (j[None, :] > i))
        for a, bb in hits[:max_report]:
            found.append((int(i[a, 0]), int(bb)))
        if len(found) >= max_report:
            return found[:max_report]
    return found


class PolygonFileError(ValueError):
    """A polygon file is missing, malformed, degenerate or self-intersecting."""


def read_polygon_file(path: str | Path) -> NDArray[np.float64]:
    """Read a closed polygon from a text file of ``x, y`` lines.

    Blank lines and lines starting with ``#`` are ignored; the separator is a
    comma or white space. The last point may repeat the first; if it does
    not, the polygon is closed implicitly (logged). Returns the vertices counter-clockwise,
    without the repeated point.

    Raises
    ------
    PolygonFileError
        With the file and line number of the first problem.
    """
    path = Path(path)
    if not path.is_file():
        raise PolygonFileError(f"{path}: polygon file not found")
    pts = []
    lines = []
    for lineno, raw in enumerate(path.read_text().splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.replace(",", " ").split()
        if len(parts) != 2:
            raise PolygonFileError(f"{path}:{lineno}: expected two numbers 'x, y', got {raw.strip()!r}")
        try:
            xy = (float(parts[0]), float(parts[1]))
        except ValueError:
            raise PolygonFileError(f"{path}:{lineno}: expected two numbers 'x, y', got {raw.strip()!r}") from None
        if not all(np.isfinite(xy)):
            raise PolygonFileError(f"{path}:{lineno}: coordinates must be finite, got {raw.strip()!r}")
        pts.append(xy)
        lines.append(lineno)
    arr = np.array(pts)
    scale = max(float(np.ptp(arr, axis=0).max()), 1e-300) if len(arr) else 1.0
    if len(arr) and np.linalg.norm(arr[-1] - arr[0]) <= 1e-9 * scale:
        arr = arr[:-1]  # the first point repeated at the end: drop the copy (lines keeps its line)
    elif len(arr):
        # an open vertex list is closed implicitly, as matplotlib, shapely and gmsh's curve loops do
        log.warning("%s: the last point %s differs from the first %s: closing the polygon implicitly", path,
                 tuple(arr[-1]), tuple(arr[0]))
        lines.append(lines[0])  # the closing edge ends at the first point's line
    if len(arr) < 3:
        raise PolygonFileError(f"{path}: a polygon needs at least 3 distinct points; got {len(arr)}")
    seg = np.linalg.norm(np.roll(arr, -1, axis=0) - arr, axis=1)
    if np.any(seg <= 1e-12 * scale):
        k = int(np.argmax(seg <= 1e-12 * scale))
        raise PolygonFileError(f"{path}:{lines[k + 1]}: repeated point {tuple(arr[(k + 1) % len(arr)])}")
    hits = self_intersections(arr)
    if hits:
        i, j = hits[0]
        raise PolygonFileError(
            f"{path}: the polygon intersects itself: the edge from line {lines[i]} to {lines[i + 1]} "
            f"crosses the edge from line {lines[j]} to {lines[j + 1]}"
        )
    if abs(polygon_area(arr)) <= 1e-14 * scale**2:
        raise PolygonFileError(f"{path}: the polygon has zero area")
    if polygon_area(arr) < 0:
        arr = arr[::-1].copy()
    return arr


def write_polygon_file(path: str | Path, pts: NDArray[np.float64], header: str = "") -> Path:
    """Write a closed polygon as ``x, y`` lines, repeating the first point at the end."""
    path = Path(path)
    closed = np.vstack([pts, pts[:1]])
    head = "".join(f"# {line}\n" for line in header.splitlines())
    body = "".join(f"{x:.12g}, {y:.12g}\n" for x, y in closed)
    path.write_text(head + body)
    return path
