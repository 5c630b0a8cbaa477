"""The Cartesian background grid that carries the level set.

Arrays on the grid are indexed ``a[i, j]`` at ``(x0 + i*h, y0 + j*h)``
(numpy's ``"ij"`` indexing, ``i`` along x) and have the shape ``(nx, ny)``
of the grid *nodes*.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["Grid", "spacing"]


@dataclass(frozen=True)
class Grid:
    """A uniform node grid ``x0 + i h``, ``y0 + j h``, ``0 <= i < nx``, ``0 <= j < ny``.

    Attributes
    ----------
    x0, y0 : float
        Coordinates of node ``(0, 0)``.
    h : float
        Grid spacing (the same along x and y).
    nx, ny : int
        Number of nodes along x and y.
    """

    x0: float
    y0: float
    h: float
    nx: int
    ny: int

    def __post_init__(self) -> None:
        if not (self.h > 0.0 and math.isfinite(self.h)):
            raise ValueError(f"Grid: h must be positive and finite, got {self.h!r}")
        if self.nx < 3 or self.ny < 3:
            raise ValueError(f"Grid: nx and ny must be >= 3 (the ENO stencil), got ({self.nx}, {self.ny})")

    @classmethod
    def from_extent(cls, extent: Sequence[float], h: float) -> "Grid":
        """Grid of spacing ``h`` over ``extent = (xmin, xmax, ymin, ymax)``, both ends included.

        Raises
        ------
        ValueError
            If the extent is empty or ``h`` does not divide its width and height
            into a whole number of cells.
        """
        if len(extent) != 4:
            raise ValueError(f"extent must be (xmin, xmax, ymin, ymax), got {extent!r}")
        xmin, xmax, ymin, ymax = (float(v) for v in extent)
        if not (xmax > xmin and ymax > ymin):
            raise ValueError(f"extent = {extent!r}: need xmax > xmin and ymax > ymin")
        if not h > 0.0:
            raise ValueError(f"h must be positive, got {h!r}")
        n = []
        for axis, width in (("x", xmax - xmin), ("y", ymax - ymin)):
            cells = width / h
            if abs(cells - round(cells)) > 1e-6 * max(1.0, cells):
                raise ValueError(
                    f"h = {h!r} does not divide the {axis}-width {width:g} of extent into a whole number "
                    f"of cells (width/h = {cells:.6g})"
                )
            n.append(int(round(cells)) + 1)
        return cls(xmin, ymin, float(h), n[0], n[1])

    @property
    def shape(self) -> tuple[int, int]:
        """``(nx, ny)``."""
        return (self.nx, self.ny)

    @property
    def x(self) -> NDArray[np.float64]:
        """Node x-coordinates, shape ``(nx,)``."""
        return self.x0 + self.h * np.arange(self.nx)

    @property
    def y(self) -> NDArray[np.float64]:
        """Node y-coordinates, shape ``(ny,)``."""
        return self.y0 + self.h * np.arange(self.ny)

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` of the nodes."""
        return (self.x0, self.x0 + (self.nx - 1) * self.h, self.y0, self.y0 + (self.ny - 1) * self.h)

    @property
    def center(self) -> tuple[float, float]:
        """Midpoint of the extent."""
        x0, x1, y0, y1 = self.extent
        return (0.5 * (x0 + x1), 0.5 * (y0 + y1))

    def mesh(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Node coordinates ``(X, Y)``, each of shape ``(nx, ny)`` (ij-indexed)."""
        return np.meshgrid(self.x, self.y, indexing="ij")

    def points(self) -> NDArray[np.float64]:
        """All nodes as an ``(nx*ny, 2)`` array in C order (``i*ny + j``)."""
        X, Y = self.mesh()
        return np.column_stack([X.ravel(), Y.ravel()])

    def shifted(self, di: int, dj: int) -> "Grid":
        """The same grid moved by ``di`` cells along x and ``dj`` along y."""
        return Grid(self.x0 + int(di) * self.h, self.y0 + int(dj) * self.h, self.h, self.nx, self.ny)

    def index(self, point: Sequence[float]) -> tuple[float, float]:
        """Fractional node index ``((x - x0)/h, (y - y0)/h)`` of a point."""
        return ((float(point[0]) - self.x0) / self.h, (float(point[1]) - self.y0) / self.h)

    def check(self, a: NDArray, name: str = "array") -> None:
        """Raise ``ValueError`` unless ``a`` has the node shape ``(nx, ny)``."""
        if np.shape(a) != self.shape:
            raise ValueError(f"{name} has shape {np.shape(a)}, expected the grid's node shape {self.shape}")


def spacing(grid_or_h: "Grid | float") -> float:
    """``h`` of a :class:`Grid`, or the float itself (functions accept either)."""
    if isinstance(grid_or_h, Grid):
        return grid_or_h.h
    h = float(grid_or_h)
    if not h > 0.0:
        raise ValueError(f"h must be positive, got {grid_or_h!r}")
    return h
