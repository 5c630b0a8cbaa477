r"""The level-set stages of the FE step: extension of V_n, transport of psi, reinitialisation.

* :meth:`LevelSetMotion.extend` -- the boundary speed to every grid node within
  :data:`EXTENSION_BAND` cells of the interface (closest point, constant along the normal;
  :func:`fem_cell.levelset.extension.extend_from_boundary`), 0 beyond;
* :meth:`LevelSetMotion.move` -- ``psi^{n+1}``: Godunov ENO2 + Heun for the explicit speed, then
  (``curvature = "semi-implicit"``) the curvature motion ``psi_t = C2 kappa |grad psi|`` by the
  semi-implicit step (:class:`fem_cell.levelset.curvature_si.SemiImplicitCurvature`); Lie
  splitting of the two;
* :meth:`LevelSetMotion.reinit` -- reinitialisation in a band of :data:`REINIT_BAND` cells,
  psi clamped to ``|psi| <= REINIT_BAND h`` beyond it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..levelset.advect import advect_normal
from ..levelset.curvature_si import SemiImplicitCurvature
from ..levelset.extension import extend_from_boundary
from ..levelset.grid import Grid
from ..levelset.reinit import reinitialize
from ..model import ModelParams

__all__ = ["LevelSetMotion", "REINIT_BAND", "EXTENSION_BAND"]

#: Reinitialisation band (grid cells).
REINIT_BAND = 20.0
#: V is extended to the nodes within this many cells of the interface (0 beyond). The interface moves
#: at most cfl cells per step and psi is reinitialised every J steps, so the band edge never comes near it.
EXTENSION_BAND = 30.0


class LevelSetMotion:
    """Extension, transport and reinitialisation of psi on the background grid.

    Parameters
    ----------
    params : ModelParams
        ``C2`` and whether the curvature term is on.
    semi_implicit : bool
        Move the curvature term by the semi-implicit step (else it is part of the extended speed).
    """

    def __init__(self, params: ModelParams, semi_implicit: bool):
        self.params = params
        self.semi_implicit = bool(semi_implicit)
        self._si: dict[float, SemiImplicitCurvature] = {}

    @property
    def curvature_step(self) -> bool:
        """Whether :meth:`move` adds the semi-implicit curvature step."""
        p = self.params
        return self.semi_implicit and "curvature" in p.terms and p.C2 > 0

    def extend(self, grid: Grid, psi: NDArray[np.float64], points: NDArray[np.float64],
               values: NDArray[np.float64]) -> NDArray[np.float64]:
        """Boundary values to the grid nodes of the band (0 beyond)."""
        return extend_from_boundary(grid, psi, points, values, band=EXTENSION_BAND, fill=0.0)

    def _curvature(self, grid: Grid, dt: float) -> SemiImplicitCurvature:
        si = self._si.get(dt)
        if si is None or si.grid.shape != grid.shape:
            si = self._si[dt] = SemiImplicitCurvature(grid, dt, self.params.C2)
        return si

    def move(self, grid: Grid, psi: NDArray[np.float64], Vg: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
        """``psi^{n+1}`` from ``psi^n`` and the extended explicit speed ``Vg`` (Lie splitting).

        Splitting the two instead of handing V to the semi-implicit step as its explicit part keeps
        the dominant protrusion motion second order in time (Heun) on the flux-free circle, whose
        translation and curvature flow commute (``docs/fe_solver.md``).
        """
        psi = advect_normal(psi, Vg, grid.h, dt)
        if self.curvature_step:
            psi = self._curvature(grid, dt).step(psi, None)
        return psi

    def reinit(self, psi: NDArray[np.float64], h: float) -> NDArray[np.float64]:
        """Reinitialise in the band, then clamp ``|psi| <= REINIT_BAND h`` beyond it.

        V is extended to a band only (:data:`EXTENSION_BAND`), so psi far from the interface does
        not move; the clamp keeps those stale values of the right sign and harmless when the
        interface comes near.
        """
        psi = reinitialize(psi, h, band=REINIT_BAND)
        lim = REINIT_BAND * h
        return np.clip(psi, -lim, lim, out=psi)
