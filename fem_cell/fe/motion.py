r"""The level-set stages of the FE step: extension of V_n, transport of psi, reinitialisation.

* :meth:`LevelSetMotion.extend` -- the boundary speed to the grid nodes of the narrow band
  (closest point, constant along the normal, read along the boundary by a cubic, ``method.fe.extension``;
  :meth:`fem_cell.levelset.band.NarrowBand.extend`), 0 beyond;
* :meth:`LevelSetMotion.move` -- ``psi^{n+1}``: Godunov (WENO5 or ENO2 one-sided differences,
  ``method.fe.transport``) + Heun for the explicit speed, then
  (``curvature = "semi-implicit"``) the curvature motion ``psi_t = C2 kappa |grad psi|`` (fourth-order
  central differences, ``method.fe.curvature_order``) by the semi-implicit step (:class:`fem_cell.levelset.curvature_si.SemiImplicitCurvature`); Lie
  splitting of the two;
* :meth:`LevelSetMotion.predict` / :meth:`LevelSetMotion.correct` -- the two stages of Heun's
  method for the whole coupled step (``method.fe.coupling = "second"``): the predictor moves psi^n
  with the speed of psi^n, the corrector averages that rate with the rate of the predicted psi* at
  its own speed; with the semi-implicit curvature, only the correction towards Heun's value is
  preconditioned (the ``"corrected"`` form of
  :meth:`~fem_cell.levelset.curvature_si.SemiImplicitCurvature.step`), second order in time;
* :meth:`LevelSetMotion.reinit` -- reinitialisation in a band of :data:`REINIT_BAND` cells,
  psi clamped to ``|psi| <= REINIT_BAND h`` beyond it.

All of them run on the block of nodes around the band ``|psi| < REINIT_BAND h``
(:class:`fem_cell.levelset.band.NarrowBand`), the implicit solves on that block widened by
:func:`~fem_cell.levelset.band.si_margin` cells: a clamped, flat psi does not move, and inside the band
the values are those of the whole-grid computation (to round-off; ``tests/test_levelset_band.py``,
``tests/test_fe_motion.py``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..levelset.advect import SCHEMES
from ..levelset.band import Block, NarrowBand
from ..levelset.contour import contour_set, refine_contour
from ..levelset.curvature_si import KAPPA_ORDERS
from ..levelset.extension import INTERPOLATIONS
from ..levelset.grid import Grid
from ..model import ModelParams
from ..schema import SCHEMA, default
from .meshing import CONTOUR_THIN, boundary_moments, resample_polygon

__all__ = ["LevelSetMotion", "Predicted", "REINIT_BAND", "REINIT_AREAS", "cubic_contour_area"]

#: What the reinitialisation keeps (``method.fe.reinit_area``).
REINIT_AREAS = SCHEMA["method.fe"]["reinit_area"].choices

#: The band (grid cells): psi is reinitialised within it and clamped to +-REINIT_BAND h beyond, and all
#: the level-set work runs on the block of nodes around it.
REINIT_BAND = 20.0


class Predicted(NamedTuple):
    """The predictor stage of :meth:`LevelSetMotion.predict`.

    Attributes
    ----------
    psi : (nx, ny) ndarray
        The predicted level set psi* at ``t + dt``.
    rate : (nx, ny) ndarray
        The explicit rate ``E(psi^n)`` it was moved with (0 outside ``block``).
    dt : float
    block : Block
        The block of psi^n's band the rate was computed on (:class:`~fem_cell.levelset.band.NarrowBand`).
    """

    psi: NDArray[np.float64]
    rate: NDArray[np.float64]
    dt: float
    block: Block


def cubic_contour_area(psi: NDArray[np.float64], grid: Grid) -> tuple[float, float] | None:
    """Area and length of the periodic spline through psi's cubic-root zero contour (None: not one contour).

    The spline, not the polygon of its vertices: the polygon's chords cut off a relative
    ``O((h kappa)^2)`` that jumps whenever the contour crosses a grid node (a vertex appears or goes);
    the spline's area moves smoothly with psi (:func:`~fem_cell.fe.meshing.boundary_moments`).
    """
    cs = contour_set(psi, grid)
    if cs.n_components != 1 or cs.n_holes:
        return None
    rb = resample_polygon(refine_contour(cs.polygons[0], psi, grid), grid.h, thin=CONTOUR_THIN * grid.h)
    return boundary_moments(rb)[0], rb.length


class LevelSetMotion:
    """Extension, transport and reinitialisation of psi on the background grid.

    Parameters
    ----------
    params : ModelParams
        ``C2`` and whether the curvature term is on.
    semi_implicit : bool
        Move the curvature term by the semi-implicit step (else it is part of the extended speed).
    transport : {"weno5", "eno2"}
        The one-sided differences of the Godunov transport (:data:`fem_cell.levelset.advect.SCHEMES`).
    extension : {"cubic", "linear"}
        How :meth:`extend` reads the boundary values at the closest point
        (:data:`fem_cell.levelset.extension.INTERPOLATIONS`).
    curvature_order : {4, 2}
        The order of the central differences of the semi-implicit step's ``kappa |grad psi|``
        (:func:`fem_cell.levelset.curvature_si.kappa_grad_norm`).
    """

    def __init__(self, params: ModelParams, semi_implicit: bool, transport: str = default("method.fe.transport"),
                 extension: str = default("method.fe.extension"),
                 curvature_order: int = default("method.fe.curvature_order")):
        if curvature_order not in KAPPA_ORDERS:
            raise ValueError(f"curvature_order must be one of {KAPPA_ORDERS}, got {curvature_order!r}")
        if transport not in SCHEMES:
            raise ValueError(f"transport must be one of {SCHEMES}, got {transport!r}")
        if extension not in INTERPOLATIONS:
            raise ValueError(f"extension must be one of {INTERPOLATIONS}, got {extension!r}")
        self.params = params
        self.semi_implicit = bool(semi_implicit)
        self.transport = transport
        self.extension = extension
        self.curvature_order = int(curvature_order)
        self._solvers: dict = {}  # the bands' implicit solvers, kept from step to step

    @property
    def curvature_step(self) -> bool:
        """Whether :meth:`move` adds the semi-implicit curvature step."""
        p = self.params
        return self.semi_implicit and "curvature" in p.terms and p.C2 > 0

    def extend(self, grid: Grid, psi: NDArray[np.float64], points: NDArray[np.float64],
               values: NDArray[np.float64]) -> NDArray[np.float64]:
        """Boundary values to the grid nodes of the band (0 beyond)."""
        band = self._band(grid)
        blk = band.block(psi)
        Vg = np.zeros(grid.shape)
        Vg[blk.slices] = band.extend(psi, blk, points, values, self.extension)
        return Vg

    def _band(self, grid: Grid) -> NarrowBand:
        return NarrowBand(grid, REINIT_BAND, solvers=self._solvers)

    @property
    def C2(self) -> float:
        """The coefficient of the semi-implicit curvature motion (0 when there is none)."""
        return self.params.C2 if self.curvature_step else 0.0

    def move(self, grid: Grid, psi: NDArray[np.float64], Vg: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
        """``psi^{n+1}`` from ``psi^n`` and the extended explicit speed ``Vg`` (Lie splitting).

        Splitting the two instead of handing V to the semi-implicit step as its explicit part keeps
        the dominant protrusion motion second order in time (Heun) on the flux-free circle, whose
        translation and curvature flow commute (``docs/fe_solver.md``).
        """
        band = self._band(grid)
        blk = band.block(psi)
        return band.move(psi, blk, Vg[blk.slices], dt, self.C2, self.transport, self.curvature_order)

    def _rate(self, band: NarrowBand, blk: Block, psi: NDArray[np.float64], Vg: NDArray[np.float64]
              ) -> NDArray[np.float64]:
        """The explicit rate, ``C2 kappa |grad psi| - Vg |grad psi|`` (semi-implicit) or ``-Vg |grad psi|``,
        on the whole grid: computed on the block, 0 beyond (flat psi, ``Vg = 0``)."""
        rate = np.zeros(band.grid.shape)
        rate[blk.slices] = band.rate(psi, blk, Vg[blk.slices], self.C2, self.transport, self.curvature_order)
        return rate

    def predict(self, grid: Grid, psi: NDArray[np.float64], Vg: NDArray[np.float64], dt: float) -> Predicted:
        """Heun's predictor ``psi* = psi^n + (I - dt C2 L)^{-1} dt E(psi^n)`` (no preconditioner without it)."""
        band = self._band(grid)
        blk = band.block(psi)
        rate = self._rate(band, blk, psi, Vg)
        out = psi.copy()
        if self.curvature_step:
            outer = band.implicit_block(blk, dt, self.C2)
            o = outer.slices
            out[o] = psi[o] + band.solver(outer.shape, dt * self.C2).solve(dt * rate[o])
        else:
            b = blk.slices
            out[b] = psi[b] + dt * rate[b]
        return Predicted(out, rate, dt, blk)

    def correct(self, grid: Grid, psi: NDArray[np.float64], pred: Predicted, Vg_star: NDArray[np.float64]
                ) -> NDArray[np.float64]:
        """``psi^{n+1}``: Heun's value ``psi^n + dt (E(psi^n) + E(psi*)) / 2``, its difference from psi*
        preconditioned by ``(I - dt C2 L)^{-1}`` with the semi-implicit curvature."""
        dt = pred.dt
        band = self._band(grid)
        # the union: psi* moved on the predictor's block, whose rate the average needs
        blk = band.block(pred.psi).union(pred.block)
        rate = self._rate(band, blk, pred.psi, Vg_star)
        out = pred.psi.copy()
        if self.curvature_step:
            # psi* differs from psi^n on the predictor's widened block, which this one contains
            outer = band.implicit_block(blk, dt, self.C2)
            o = outer.slices
            heun = psi[o] + (0.5 * dt) * (pred.rate[o] + rate[o])
            out[o] = pred.psi[o] + band.solver(outer.shape, dt * self.C2).solve(heun - pred.psi[o])
        else:
            b = blk.slices
            out[b] = psi[b] + (0.5 * dt) * (pred.rate[b] + rate[b])
        return out

    def reinit(self, psi: NDArray[np.float64], h: float, area: str = default("method.fe.reinit_area")
               ) -> NDArray[np.float64]:
        """Reinitialise in the band, then clamp ``|psi| <= REINIT_BAND h`` beyond it.

        psi beyond the band is flat and does not move; the clamp keeps those values of the right sign
        and harmless when the interface comes near. ``area = "subcell"``: the reinitialisation keeps the
        area of psi's piecewise linear interpolant (the linear-root contour's), and so moves the zero set
        itself by ``O(h^2)`` where ``|grad psi|`` was not 1; ``"contour"``: a constant shift then restores
        the area of the spline through the cubic-root contour, the zero set's to ``O(h^4)`` (a Newton and a
        secant step on ``A(psi + c)``, ``dA/dc = -P`` for ``|grad psi| = 1``; :func:`cubic_contour_area`) on
        the band's nodes, the clamped ones left at the clamp.
        """
        if area not in REINIT_AREAS:
            raise ValueError(f"area must be one of {REINIT_AREAS}, got {area!r}")
        grid = Grid(0.0, 0.0, h, *psi.shape)
        out = NarrowBand(grid, REINIT_BAND).reinit(psi)
        if area == "contour":
            before, after = cubic_contour_area(psi, grid), cubic_contour_area(out, grid)
            if before is None or after is None:
                return out
            # Newton's step with dA/dc = -P, then a secant step: |grad psi| is 1 only to the reinitialisation's
            # accuracy near the interface, which leaves about 2 % of the change after the first
            c = (after[0] - before[0]) / after[1]
            shifted = cubic_contour_area(out + c, grid)
            if shifted is not None and shifted[0] != after[0]:
                c *= (after[0] - before[0]) / (after[0] - shifted[0])
            # the band's nodes only: the clamped plateaus stay at +-REINIT_BAND h, outside the band's test
            # |psi| < REINIT_BAND h (shifted, one of them would pass it on the whole grid)
            limit = REINIT_BAND * h
            out = np.where(np.abs(out) < limit, np.clip(out + c, -limit, limit), out)
        return out
