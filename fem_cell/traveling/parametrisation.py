r"""The unknowns of the fixed point of T: how a coefficient vector describes a traveling shape.

Newton and continuation seek the fixed point of T as a vector ``a`` of coefficients. A shape
parametrisation says what ``a`` means, and gives what they need of it (:class:`ShapeParametrisation`):

* ``shape(a, params)``: the shape step, the traveling boundary and ``(s0, k)`` for the flux ``a`` describes;
* ``fit(field, size)``: the field step's boundary flux as ``size`` coefficients, i.e. ``T_h(a)``;
* ``residual(a, ta)``: the fixed-point residual between ``a`` and ``T_h(a)``;
* ``start(params, settings, tol, picard)``: a first ``a`` near a fixed point.

:class:`NormalAngle` is the parametrisation of section 4: ``g(phi) = sum_j a_j cos(j phi)``, the flux against
the normal angle on ``[0, pi]``, and the shape step (4.3) by shooting (:mod:`.shooting`). It assumes that the
normal angle increases along the boundary, i.e. a convex shape; a non-convex one needs another parametrisation
(the boundary by arc length, with the tangent angle as an unknown) behind the same interface.
"""

from __future__ import annotations

import logging
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from ..errors import SolverFailure
from ..model import ModelParams
from .fieldstep import FieldSolver, fe_boundary_flux
from .fits import CosineSeries, cosine_fit
from .fixedpoint import fixed_point_residual, iterate, paper_initial_g
from .settings import TravelingSettings
from .shooting import TravelingShape, solve_shape

__all__ = ["ShapeParametrisation", "NormalAngle"]

#: Picard's tolerance in :meth:`NormalAngle.start`: the few iterations stop early only when they are already
#: well inside Newton's region of convergence.
PICARD_START_TOL = 1e-6


class ShapeParametrisation(Protocol):
    """What Newton on ``a = T_h(a)`` and the continuation of its solution need from the unknowns ``a``."""

    def reset(self) -> None:
        """Forget the state of earlier shape steps (the model parameters changed)."""

    def shape(self, a: NDArray[np.float64], params: ModelParams) -> TravelingShape:
        """The shape step for the flux ``a`` describes; :class:`SolverFailure` when it has no solution."""

    def fit(self, field: FieldSolver, size: int) -> NDArray[np.float64]:
        """The boundary flux of the field step just solved, as ``size`` coefficients."""

    def residual(self, a: NDArray[np.float64], ta: NDArray[np.float64]) -> float:
        """The relative fixed-point residual between ``a`` and ``ta = T_h(a)``."""

    def start(self, params: ModelParams, settings: TravelingSettings, tol: float, picard: int
              ) -> NDArray[np.float64]:
        """A first ``a``: ``picard`` Picard iterations from the paper's first guess."""


class NormalAngle:
    """``g(phi) = sum_j a_j cos(j phi)`` on ``[0, pi]``; the shape step (4.3) by shooting (convex shapes).

    Parameters
    ----------
    n : int
        Half the number of boundary points of the shape step.
    """

    def __init__(self, n: int):
        self.n = n
        self._last: tuple[float, float] | None = None

    def reset(self) -> None:
        self._last = None

    def shape(self, a: NDArray[np.float64], params: ModelParams) -> TravelingShape:
        """The shape step for ``g = sum a_j cos(j phi)``.

        The shooting starts from the first shape's ``(s0, k)`` since :meth:`reset` (the difference Jacobian's
        shapes are all next to it), and from the quadrature form if that fails.
        """
        g = CosineSeries(a)
        if self._last is not None:
            try:
                return solve_shape(g, params, n=self.n, guess=self._last)
            except SolverFailure:
                pass
        sh = solve_shape(g, params, n=self.n)
        self._last = (sh.s0, sh.k)
        return sh

    def fit(self, field: FieldSolver, size: int) -> NDArray[np.float64]:
        """The cosine fit (``size`` terms) of the consistent FE flux against the folded normal angle."""
        phi, grad, w = fe_boundary_flux(field)
        return cosine_fit(phi, grad, w, size).a

    def residual(self, a: NDArray[np.float64], ta: NDArray[np.float64]) -> float:
        """The residual of :func:`.fixedpoint.fixed_point_residual` of the two cosine series."""
        return fixed_point_residual(CosineSeries(a), CosineSeries(ta))

    def start(self, params: ModelParams, settings: TravelingSettings, tol: float, picard: int
              ) -> NDArray[np.float64]:
        """The coefficients after ``picard`` fixed-point iterations from the paper's ``g`` (same discretisation)."""
        st = settings
        fp_log = logging.getLogger(iterate.__module__)
        level = fp_log.level
        fp_log.setLevel(logging.ERROR)  # the few Picard steps are a start, not a solve: no "not converged" warning
        try:
            pic = iterate(params, TravelingSettings(mode="fixed-point", n=st.n, m=st.m, mesh_size=st.mesh_size,
                                                    side_factor=st.side_factor, degree=st.degree,
                                                    curved=st.curved, modes=st.modes, iterations=picard,
                                                    tol=max(tol, PICARD_START_TOL)),
                          g0=paper_initial_g)
        finally:
            fp_log.setLevel(level)
        return np.asarray(pic.g_next.a, dtype=float)
