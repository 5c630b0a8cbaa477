r"""The narrow band: the level-set work on the block of grid nodes around the contour.

The FE stepper keeps psi a signed distance within ``width`` cells of the contour and clamps it to
``+-width h`` beyond (after every reinitialisation). Where psi is clamped it is flat, and a flat region
does not move: the Godunov ``|grad psi|`` of a node whose four neighbours equal it is exactly 0, and so
is its curvature term. The work of a step is therefore done on the block of nodes
:meth:`NarrowBand.block`: the bounding box of the band ``|psi| < width h``, widened by ``margin`` cells
for the stencils (ENO2 + Heun reads 4 cells, the reinitialisation's 42 iterations reach further only
through flat, equal values), rebuilt from psi at every step so that it follows the cell:

* **extension** of the boundary speed to the band nodes widened by 3 cells (the nodes the two Heun
  stages can move), 0 elsewhere (:meth:`NarrowBand.extend`);
* **transport** (Godunov ENO2 + Heun) on the block;
* **curvature motion** (:class:`~fem_cell.levelset.curvature_si.SemiImplicitCurvature`) on the block
  widened by :func:`si_margin` cells: the implicit solve is global, its Green's function decays by a
  factor ``r(dt C2 / h^2)`` per cell, and cutting it ``m`` cells beyond the band changes the band by
  about ``r^(2m)`` relative; the margin makes that ``1e-13``;
* **reinitialisation** on the block, then the clamp (:meth:`NarrowBand.reinit`);
* the stages of **Heun's method for the coupled FE step** (:meth:`fem_cell.fe.motion.LevelSetMotion.predict`,
  ``correct``) from the same pieces: the explicit rate on the block (:meth:`NarrowBand.rate`; 0 beyond it,
  where psi is flat and the speed 0), the preconditioning solve on :meth:`NarrowBand.implicit_block` with a
  solver kept per block shape (:meth:`NarrowBand.solver`; the block's size repeats from step to step).

Inside the band the values equal those of the same operations on the whole grid: bitwise for the
transport, to round-off for the extension (ties between equidistant boundary vertices), the
reinitialisation (its area sums run over fewer zeros) and the curvature motion
(``tests/test_levelset_band.py``). Outside the band psi stays clamped; the whole-grid computation
would move it there by the tails of the implicit solve (below the margin's ``r^m``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from numba import njit

from ..schema import default
from .advect import SCHEMES, _godunov, _godunov_weno5, advect_normal
from .curvature_si import (KAPPA_ORDERS, HelmholtzSolver, SemiImplicitCurvature, _kappa_grad_norm,
                           _kappa_grad_norm_padded4)
from .extension import closest_on_nodes
from .grid import Grid
from .reinit import reinitialize

__all__ = ["Block", "NarrowBand", "si_margin"]


@dataclass(frozen=True)
class Block:
    """The node rows ``i0 <= i < i1`` and columns ``j0 <= j < j1`` of a grid."""

    i0: int
    i1: int
    j0: int
    j1: int

    @property
    def slices(self) -> tuple[slice, slice]:
        """Index of the block in a grid array."""
        return (slice(self.i0, self.i1), slice(self.j0, self.j1))

    @property
    def shape(self) -> tuple[int, int]:
        """``(i1 - i0, j1 - j0)``."""
        return (self.i1 - self.i0, self.j1 - self.j0)

    def grid(self, parent: Grid) -> Grid:
        """The block as a grid of its own (same spacing, shifted origin)."""
        return Grid(parent.x0 + self.i0 * parent.h, parent.y0 + self.j0 * parent.h, parent.h, *self.shape)

    def widened(self, cells: int, shape: tuple[int, int]) -> "Block":
        """The block grown by ``cells`` on every side, cut to a grid of ``shape``."""
        return Block(max(self.i0 - cells, 0), min(self.i1 + cells, shape[0]),
                     max(self.j0 - cells, 0), min(self.j1 + cells, shape[1]))

    def inner(self, outer: "Block") -> tuple[slice, slice]:
        """Index of this block inside the array of ``outer`` (which contains it)."""
        return (slice(self.i0 - outer.i0, self.i1 - outer.i0), slice(self.j0 - outer.j0, self.j1 - outer.j0))

    def union(self, other: "Block") -> "Block":
        """The smallest block containing both."""
        return Block(min(self.i0, other.i0), max(self.i1, other.i1), min(self.j0, other.j0), max(self.j1, other.j1))


@njit(cache=True)
def _dilate(mask, r):  # pragma: no cover - compiled
    """``mask`` grown by ``r`` nodes in the 4-neighbour (city-block) metric: ``scipy.ndimage.binary_dilation``
    with its default cross iterated ``r`` times, by the two raster passes of the exact city-block distance."""
    nx, ny = mask.shape
    d = np.empty((nx, ny), np.int64)
    for i in range(nx):
        for j in range(ny):
            if mask[i, j]:
                d[i, j] = 0
            else:
                v = r + 1
                if i > 0:
                    v = min(v, d[i - 1, j] + 1)
                if j > 0:
                    v = min(v, d[i, j - 1] + 1)
                d[i, j] = v
    out = np.empty((nx, ny), np.bool_)
    for i in range(nx - 1, -1, -1):
        for j in range(ny - 1, -1, -1):
            v = d[i, j]
            if i < nx - 1:
                v = min(v, d[i + 1, j] + 1)
            if j < ny - 1:
                v = min(v, d[i, j + 1] + 1)
            d[i, j] = v
            out[i, j] = v <= r
    return out


@njit(cache=True)
def _band_box(psi, limit):  # pragma: no cover - compiled
    """The rows ``i0 <= i < i1`` and columns ``j0 <= j < j1`` spanned by the nodes with ``|psi| < limit``
    (all -1 when there is none). Each row is scanned from the left up to the columns found so far and from
    the right down to them (the first row in the band: all of it, so both scans find its ends); only a row
    with nothing outside them is searched inside, for whether it is in the band at all."""
    nx, ny = psi.shape
    i0 = i1 = j0 = j1 = -1
    for i in range(nx):
        # the first band node of the row left of the columns so far, and the last right of them
        lo = -1
        stop = ny if j0 < 0 else j0
        for j in range(stop):
            if abs(psi[i, j]) < limit:
                lo = j
                break
        hi = -1
        start = 0 if j1 < 0 else j1
        for j in range(ny - 1, start - 1, -1):
            if abs(psi[i, j]) < limit:
                hi = j
                break
        if lo < 0 and hi < 0:
            if j0 < 0:
                continue
            # no new columns: is the row in the band at all, within the columns so far?
            inside = False
            for j in range(j0, j1):
                if abs(psi[i, j]) < limit:
                    inside = True
                    break
            if not inside:
                continue
        if i0 < 0:
            i0 = i
        i1 = i + 1
        if lo >= 0 and (j0 < 0 or lo < j0):
            j0 = lo
        if hi >= 0 and hi + 1 > j1:
            j1 = hi + 1
    return i0, i1, j0, j1


# One signature for any layout: the block of psi is a strided view on a fine grid, a whole array on a coarse one.
@njit("boolean[:, ::1](float64[:, :], float64, int64)", cache=True)
def _dilated_band(psi, limit, r):  # pragma: no cover - compiled
    """``_dilate(np.abs(psi) < limit, r)`` without the two temporaries."""
    nx, ny = psi.shape
    mask = np.empty((nx, ny), np.bool_)
    for i in range(nx):
        for j in range(ny):
            mask[i, j] = abs(psi[i, j]) < limit
    return _dilate(mask, r)


@njit(cache=True)
def _rate(psi, V, h, C2, weno5, p4, out):  # pragma: no cover - compiled
    """``C2 kappa |grad psi| - V |grad psi|`` (``C2 > 0``) or ``-V |grad psi|`` into ``out``: the Godunov norm
    (WENO5 or ENO2, only where ``V != 0``) and ``kappa_grad_norm`` (order 2, or order 4 from ``p4``, psi with
    its two rings of ghosts; empty for order 2) in one compiled call, their numpy combination as a loop (the
    same operations)."""
    g = np.empty_like(psi)
    if weno5:
        _godunov_weno5(psi, V, h, g, True)
    else:
        _godunov(psi, V, h, g, True)
    nx, ny = psi.shape
    if C2 > 0.0:
        if p4.shape[0] > 0:
            _kappa_grad_norm_padded4(p4, h, out)
        else:
            _kappa_grad_norm(psi, h, out)
        for i in range(nx):
            for j in range(ny):
                out[i, j] = C2 * out[i, j] - V[i, j] * g[i, j]
    else:
        for i in range(nx):
            for j in range(ny):
                out[i, j] = -V[i, j] * g[i, j]


def si_margin(a: float, tol: float = 1e-13) -> int:
    """Cells beyond the band after which the semi-implicit solve may be cut (relative change ``tol``).

    ``a = dt C2 / h^2``. Away from the band the right-hand side vanishes and the solution of
    ``(1 + 2a) u_i - a (u_{i-1} + u_{i+1}) = 0`` decays as ``r^i``, ``r = (1 + 2a - sqrt(1 + 4a)) / (2a)``;
    cutting it ``m`` cells out perturbs the band by about ``r^(2m)``.
    """
    if a <= 0.0:
        return 0
    r = (1.0 + 2.0 * a - math.sqrt(1.0 + 4.0 * a)) / (2.0 * a)
    return int(math.ceil(math.log(tol) / (2.0 * math.log(r))))


class NarrowBand:
    """Level-set transport, curvature motion and reinitialisation in the band ``|psi| < width h``.

    Parameters
    ----------
    grid : Grid
    width : float
        Half-width of the band in cells; psi is clamped to ``+-width h`` outside it.
    margin : int
        Cells added around the band's bounding box for the stencils (10: measured bitwise equality of
        the transport and the reinitialisation from 8 on).
    solvers : dict, optional
        Where :meth:`solver` keeps the implicit solvers it builds; pass the same dict to the bands of
        later steps (the grid's origin moves with ``grid.follow``, the solvers do not depend on it).
    """

    def __init__(self, grid: Grid, width: float, margin: int = 10, *,
                 solvers: dict | None = None):
        if not width > 0:
            raise ValueError(f"width must be positive (cells), got {width!r}")
        self.grid = grid
        self.width = float(width)
        self.margin = int(margin)
        self.limit = self.width * grid.h
        # the implicit solvers by (block shape, dt C2, h): the block's size repeats from step to step
        self._solvers: dict = {} if solvers is None else solvers

    def solver(self, shape: tuple[int, int], a: float) -> HelmholtzSolver:
        """The solver of ``(I - a L) u = f`` on a block of ``shape`` (kept for the next call)."""
        key = (tuple(shape), float(a), self.grid.h)
        hs = self._solvers.get(key)
        if hs is None:
            if len(self._solvers) >= 16:  # the cell's block grows and shrinks: keep only recent shapes
                self._solvers.clear()
            hs = self._solvers[key] = HelmholtzSolver(shape, self.grid.h, a)
        return hs

    def clamp(self, psi: NDArray[np.float64]) -> NDArray[np.float64]:
        """psi limited to ``+-width h`` (in place)."""
        return np.clip(psi, -self.limit, self.limit, out=psi)

    def block(self, psi: NDArray[np.float64]) -> Block:
        """Bounding box of the band ``|psi| < width h``, widened by ``margin`` cells."""
        i0, i1, j0, j1 = _band_box(np.ascontiguousarray(psi, dtype=float), self.limit)
        if i0 < 0:
            raise ValueError("NarrowBand.block: psi has no node in the band (no interface)")
        return Block(i0, i1, j0, j1).widened(self.margin, self.grid.shape)

    def extend(self, psi: NDArray[np.float64], blk: Block, points, values, interpolation: str = "cubic"
               ) -> NDArray[np.float64]:
        """Boundary values by the closest-point rule on the block's band nodes (widened by 3), 0 elsewhere
        (``interpolation`` along the boundary: :func:`~fem_cell.levelset.extension.closest_point_values`)."""
        sub = psi[blk.slices]
        mask = _dilated_band(sub, self.limit, 3)
        g = blk.grid(self.grid)
        return closest_on_nodes(mask, g.x0, g.y0, g.h, points, values, np.zeros(sub.shape), interpolation)

    def move(self, psi: NDArray[np.float64], blk: Block, V: NDArray[np.float64], dt: float, C2: float = 0.0,
             transport: str = default("method.fe.transport"),
             curvature_order: int = default("method.fe.curvature_order")
             ) -> NDArray[np.float64]:
        """psi after one step of ``psi_t + V |grad psi| = 0`` (``V`` on the block, from :meth:`extend`), then
        the curvature motion ``psi_t = C2 kappa |grad psi|`` (semi-implicit) when ``C2 > 0`` (Lie splitting).

        ``transport``: the scheme of :func:`~fem_cell.levelset.advect.advect_normal`; ``curvature_order``: of
        :func:`~fem_cell.levelset.curvature_si.kappa_grad_norm`. Returns a new array; outside ``blk`` it is
        ``psi`` (clamped).
        """
        moved = advect_normal(psi[blk.slices], V, self.grid.h, dt, transport)
        if C2 > 0.0:
            outer = self.implicit_block(blk, dt, C2)
            work = psi[outer.slices].copy()
            work[blk.inner(outer)] = moved
            si = SemiImplicitCurvature(outer.grid(self.grid), dt, C2, solver=self.solver(outer.shape, dt * C2),
                                       order=curvature_order)
            moved = si.step(work, None)[blk.inner(outer)]
        out = psi.copy()
        out[blk.slices] = moved
        return out

    def rate(self, psi: NDArray[np.float64], blk: Block, V: NDArray[np.float64], C2: float = 0.0,
             transport: str = default("method.fe.transport"),
             curvature_order: int = default("method.fe.curvature_order")
             ) -> NDArray[np.float64]:
        """The explicit rate ``C2 kappa |grad psi| - V |grad psi|`` on the block (``V`` on the block).

        Outside the block the whole grid's rate is 0: psi is flat there (``kappa |grad psi| = 0``) and
        ``V = 0``. Inside, the Godunov term is the whole grid's bitwise, the curvature term to round-off
        (its cut-off for ``|grad psi| ~ 0`` is relative to the mean over the array).
        """
        if transport not in SCHEMES:
            raise ValueError(f"transport must be one of {SCHEMES}, got {transport!r}")
        if curvature_order not in KAPPA_ORDERS:
            raise ValueError(f"curvature_order must be one of {KAPPA_ORDERS}, got {curvature_order!r}")
        sub = np.ascontiguousarray(psi[blk.slices], dtype=float)
        V = np.ascontiguousarray(V, dtype=float)
        if V.shape != sub.shape:
            raise ValueError(f"V has shape {V.shape}, expected the block's {sub.shape}")
        # the five-point differences' two rings of ghosts as kappa_grad_norm makes them (numpy's odd reflection)
        p4 = (np.pad(sub, 2, mode="reflect", reflect_type="odd") if C2 > 0.0 and curvature_order == 4
              else np.empty((0, 0)))
        out = np.empty(sub.shape)
        _rate(sub, V, float(self.grid.h), float(C2), transport == "weno5", p4, out)
        return out

    def implicit_block(self, blk: Block, dt: float, C2: float) -> Block:
        """The block the semi-implicit solve of a right-hand side on ``blk`` runs on: widened by
        :func:`si_margin` cells (the solve is global; beyond that its tails are below round-off)."""
        return blk.widened(si_margin(dt * C2 / self.grid.h**2), self.grid.shape)

    def advance(self, psi: NDArray[np.float64], points, values, dt: float, C2: float = 0.0,
                transport: str = default("method.fe.transport"),
                curvature_order: int = default("method.fe.curvature_order")
                ) -> tuple[NDArray[np.float64], Block]:
        """:meth:`block`, :meth:`extend` of the boundary values, :meth:`move`: one step; returns psi and the block."""
        blk = self.block(psi)
        return self.move(psi, blk, self.extend(psi, blk, points, values), dt, C2, transport, curvature_order), blk

    def reinit(self, psi: NDArray[np.float64], **kwargs) -> NDArray[np.float64]:
        """:func:`~fem_cell.levelset.reinit.reinitialize` with ``band = width`` on the block, then the clamp.

        The clamped nodes are in the reinitialisation's band (``|psi0| <= width h``) and grow there
        (a flat region's ``|grad psi|`` is 0), so on the whole grid they come back to the clamp after
        the area-preserving constant is added; those outside the block are left at the clamp. ``kwargs``
        go to ``reinitialize``.
        """
        blk = self.block(psi)
        out = psi.copy()
        out[blk.slices] = self.clamp(reinitialize(psi[blk.slices], self.grid.h, band=self.width, **kwargs))
        return out
