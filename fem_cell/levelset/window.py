"""The moving window: shift the grid by whole cells to keep the cell centred.

With ``grid.follow`` on, a long run needs no larger grid: whenever the
centroid is at least ``threshold`` cells away from the grid centre, the grid
moves by the whole number of cells nearest to that offset. Node values move
with it unchanged (a whole-cell shift needs no interpolation, so it adds no
error); the nodes that enter the window are filled by linear extrapolation
along each axis from the last two nodes, which continues a signed distance
exactly where it is planar, as it is far from the cell.
"""

from __future__ import annotations

import logging
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from .contour import zero_contours
from .distance import polygon_signed_distance
from .grid import Grid

__all__ = ["recenter", "shift_array"]

_log = logging.getLogger(__name__)

_FILLS = ("linear", "edge")
_RECENTER_FILLS = _FILLS + ("distance",)


def shift_array(a: NDArray[np.float64], di: int, dj: int, fill: "str | float" = "linear") -> NDArray[np.float64]:
    """``b[i, j] = a[i + di, j + dj]``; nodes outside ``a`` by ``fill``.

    ``fill`` is ``"linear"`` (extrapolate along each axis from the last two
    nodes), ``"edge"`` (copy the edge node) or a number.
    """
    a = np.asarray(a, dtype=float)
    if a.ndim != 2 or min(a.shape) < 2:
        raise ValueError(f"shift_array: a must be a 2D array with at least 2 nodes per axis, got shape {a.shape}")
    if isinstance(fill, str) and fill not in _FILLS:
        raise ValueError(f"fill must be one of {_FILLS} or a number, got {fill!r}")
    out = a
    for axis, d in ((0, int(di)), (1, int(dj))):
        if d == 0:
            continue
        n = out.shape[axis]
        k = np.arange(n) + d
        kc = np.clip(k, 0, n - 1)
        b = np.take(out, kc, axis=axis)
        if isinstance(fill, str):
            if fill == "linear":
                lo = np.take(out, [1], axis=axis) - np.take(out, [0], axis=axis)
                hi = np.take(out, [n - 1], axis=axis) - np.take(out, [n - 2], axis=axis)
                shape = [1, 1]
                shape[axis] = n
                below = np.minimum(k, 0).reshape(shape).astype(float)
                above = np.maximum(k - (n - 1), 0).reshape(shape).astype(float)
                b = b + below * lo + above * hi
        else:
            outside = ((k < 0) | (k > n - 1))
            idx = [slice(None), slice(None)]
            idx[axis] = outside
            b[tuple(idx)] = float(fill)
        out = b
    return np.array(out, dtype=float, copy=True)


def recenter(
    grid: Grid,
    *args,
    centroid: Sequence[float] | None = None,
    threshold: float = 1.0,
    fill: "str | float | Sequence | None" = None,
) -> tuple[Grid, tuple[NDArray[np.float64], ...], tuple[int, int]]:
    """Shift the grid by whole cells so that ``centroid`` is (nearly) at its centre.

    Call as ``recenter(grid, psi, b, centroid)`` (arrays, then the centroid
    last) or with ``centroid=`` as a keyword.

    Parameters
    ----------
    grid : Grid
    *args : (nx, ny) arrays, then the centroid ``(xc, yc)``
        Fields on the grid to move with it; the first is taken to be psi.
    centroid : (float, float), optional
        Keyword alternative to the last positional argument.
    threshold : float
        Shift only along an axis where the centroid is at least this many
        cells from the grid centre.
    fill : "distance", "linear", "edge", a number, or one of these per array
        How the nodes entering the window are filled: ``"distance"`` is the
        signed distance to the zero contour of that array (for psi);
        :func:`shift_array` for the others. Default: ``"distance"`` for the
        first array, ``"edge"`` for the rest.

    Returns
    -------
    (Grid, tuple of arrays, (di, dj))
        The new grid, the shifted arrays (the inputs themselves when there
        was no shift) and the shift in cells.
    """
    if centroid is None:
        if not args:
            raise ValueError("recenter: give the centroid (last positional argument or centroid=...)")
        centroid, args = args[-1], args[:-1]
    arrays = list(args[0]) if len(args) == 1 and isinstance(args[0], (list, tuple)) else list(args)
    if len(np.shape(centroid)) != 1 or len(centroid) != 2 or not np.all(np.isfinite(centroid)):
        raise ValueError(f"centroid must be a finite (xc, yc), got {centroid!r}")
    for k, a in enumerate(arrays):
        grid.check(a, f"array {k}")
    if fill is None:
        fills = ["distance"] + ["edge"] * (len(arrays) - 1)
    elif isinstance(fill, (list, tuple)):
        fills = list(fill)
    else:
        fills = [fill] * len(arrays)
    if len(fills) != len(arrays):
        raise ValueError(f"fill has {len(fills)} entries for {len(arrays)} arrays")
    for f in fills:
        if isinstance(f, str) and f not in _RECENTER_FILLS:
            raise ValueError(f"fill must be one of {_RECENTER_FILLS} or a number, got {f!r}")
    cx, cy = grid.center
    shift = []
    for off in ((centroid[0] - cx) / grid.h, (centroid[1] - cy) / grid.h):
        shift.append(int(np.rint(off)) if abs(off) >= threshold else 0)
    di, dj = shift
    if di == 0 and dj == 0:
        return grid, tuple(arrays), (0, 0)
    new_grid = grid.shifted(di, dj)
    _log.debug("window shifted by (%d, %d) cells to x0 = %g, y0 = %g", di, dj, new_grid.x0, new_grid.y0)
    moved = tuple(_shift_distance(a, grid, new_grid, di, dj) if f == "distance" else shift_array(a, di, dj, f)
                  for a, f in zip(arrays, fills))
    return new_grid, moved, (di, dj)


def _shift_distance(psi, grid: Grid, new_grid: Grid, di: int, dj: int) -> NDArray[np.float64]:
    """Shift psi; the entering nodes get the signed distance to its zero contour."""
    out = shift_array(psi, di, dj, "linear")
    i = np.arange(grid.nx) + di
    j = np.arange(grid.ny) + dj
    new = ((i < 0) | (i >= grid.nx))[:, None] | ((j < 0) | (j >= grid.ny))[None, :]
    polys = zero_contours(psi, grid)
    if polys:
        X, Y = new_grid.mesh()
        out[new] = polygon_signed_distance(np.column_stack([X[new], Y[new]]), polys)
    return out
