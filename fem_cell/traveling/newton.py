r"""Newton on the fixed-point equations ``F(a) = T_h(a) - a = 0`` of the discrete map T_h.

The unknowns are the coefficients ``a`` of a shape parametrisation (:mod:`.parametrisation`; by default the
cosine coefficients of ``g(phi)``, ``modes`` of them), ``T_h`` the map of :mod:`.fixedpoint_map`: as many
equations as unknowns. :func:`newton_fixed_point` solves them by Newton with a forward-difference Jacobian
(``len(a)`` extra evaluations of ``T_h`` per iteration). With the mapped mesher and the number of boundary
edges frozen within a solve, ``T_h`` is a smooth function of ``a`` (the mesh topology does not change), so the
difference Jacobian is accurate to about ``eps + noise/eps`` (``eps = 1e-6`` relative, noise of ``T_h``
~1e-12) and Newton converges quadratically down to that floor, whatever the contraction factor of Picard
iteration. The spectral radius of ``DT_h = J + I`` is reported: below 1 Picard would converge too, with that
factor per iteration.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import SolverFailure
from .fieldstep import FieldResult
from .fixedpoint_map import FixedPointMap
from .settings import PICARD_START
from .shooting import TravelingShape

__all__ = ["NewtonResult", "newton_fixed_point", "start_point", "NEWTON_MAX_IT", "JACOBIAN_EPS"]

log = logging.getLogger(__name__)

#: Newton updates at most: from inside its region of convergence Newton needs 2-4 (quadratic convergence
#: to the noise floor of T_h); more means the start was too far.
NEWTON_MAX_IT = 8
#: Step of the difference Jacobian relative to ``max|a|``: balances its truncation error (~eps) against the
#: noise of ``T_h`` (~1e-12 / eps).
JACOBIAN_EPS = 1e-6


@dataclass
class NewtonResult:
    """Outcome of :func:`newton_fixed_point`.

    Attributes
    ----------
    a : numpy.ndarray
        The fixed point's coefficients (cosine coefficients of ``g`` for the normal-angle parametrisation).
    shape : TravelingShape
    field : FieldResult
    residuals : list of float
        Fixed-point residual (as in :mod:`.fixedpoint`) before each Newton update and at the end.
    converged : bool
    jacobian : numpy.ndarray
        The last difference Jacobian of ``F = T_h - I``.
    contraction : float
        Spectral radius of ``DT_h = J + I`` at the last Jacobian.
    evaluations : int
        Evaluations of ``T_h``.
    mesh_size : float
    """

    a: NDArray[np.float64]
    shape: TravelingShape
    field: FieldResult
    residuals: list[float]
    converged: bool
    jacobian: NDArray[np.float64]
    contraction: float
    evaluations: int
    mesh_size: float

    @property
    def iterations(self) -> int:
        """Newton updates done."""
        return len(self.residuals) - 1


def newton_fixed_point(tmap: FixedPointMap, a0: NDArray[np.float64], tol: float, max_it: int = NEWTON_MAX_IT,
                       eps: float = JACOBIAN_EPS, freeze: bool = True) -> NewtonResult:
    """Newton on ``F(a) = T_h(a) - a = 0`` with a forward-difference Jacobian.

    Parameters
    ----------
    tmap : FixedPointMap
    a0 : array
        Start (e.g. a few Picard iterations or the predictor).
    tol : float
        Stop when the fixed-point residual is at most ``tol``.
    max_it : int
        Newton updates at most.
    eps : float
        Difference step relative to ``max|a|`` (the scale of g).
    freeze : bool
        Freeze the mesh at the shape of ``a0`` first (one mesh for the whole solve).

    Raises
    ------
    SolverFailure
        If a step of T fails at the start, or Newton does not reach ``tol``.
    """
    a = np.asarray(a0, dtype=float).copy()
    ev0 = tmap.evaluations
    shape = tmap.shape(a)
    h = tmap.freeze(shape) if freeze or tmap.fs is None else tmap.fs.mesh_size
    ta, shape, fld = tmap(a, shape)
    residuals = [tmap.residual(a, ta)]
    jac = np.full((len(a), len(a)), np.nan)
    for _ in range(max_it):
        if residuals[-1] <= tol:
            break
        f0 = ta - a
        step = eps * max(float(np.abs(a).max()), 1e-12)
        for j in range(len(a)):
            aj = a.copy()
            aj[j] += step
            tj, *_ = tmap(aj)
            jac[:, j] = ((tj - aj) - f0) / step
        da = np.linalg.solve(jac, -f0)
        # a full Newton step may leave the set where (4.3) has a solution: shorten it then
        for _halving in range(6):
            try:
                a_new = a + da
                ta_new, shape_new, fld_new = tmap(a_new)
                break
            except SolverFailure:
                da = 0.5 * da
        else:
            raise SolverFailure("Newton on the fixed-point equations: no step along the Newton direction keeps a "
                                "solvable shape step")
        a, ta, shape, fld = a_new, ta_new, shape_new, fld_new
        residuals.append(tmap.residual(a, ta))
        log.info("newton on T: residual %.3g", residuals[-1])
    converged = residuals[-1] <= tol
    if converged and freeze and tmap.fs.segments != tmap.segments_for(shape, h):
        # the mesh was frozen at the start's perimeter: solve again on the mesh of the solution's own
        # perimeter, so that the point does not depend on where Newton started
        again = newton_fixed_point(tmap, a, tol, max_it, eps, freeze=True)
        again.residuals[:0] = residuals
        again.evaluations = tmap.evaluations - ev0
        if not np.all(np.isfinite(again.jacobian)) and np.all(np.isfinite(jac)):
            # converged at once on the new mesh: the Jacobian of the first mesh is as good (O(h^2) apart)
            again.jacobian = jac
            again.contraction = float(np.abs(np.linalg.eigvals(jac + np.eye(len(a)))).max())
        return again
    contraction = float(np.abs(np.linalg.eigvals(jac + np.eye(len(a)))).max()) if np.all(np.isfinite(jac)) \
        else math.nan
    return NewtonResult(a, shape, fld, residuals, converged, jac, contraction, tmap.evaluations - ev0, h)


def start_point(tmap: FixedPointMap, tol: float, picard: int = PICARD_START) -> NewtonResult:
    """The first point: ``picard`` Picard iterations from the paper's ``g`` (the parametrisation's start), then
    Newton.

    Raises
    ------
    SolverFailure
        If no traveling domain is found.
    """
    a0 = tmap.param.start(tmap.params, tmap.st, tol, picard)
    return newton_fixed_point(tmap, a0, tol=tol)
