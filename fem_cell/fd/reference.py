r"""Exact (ODE) reference for the fixed disk: the steady radial solution of (2.3).

On a disk of radius ``R`` that does not move, ``b`` tends to the steady
solution of ``f Laplacian(b^2/2) = gamma b``, ``b(R) = b0``. With
``u = b^2/2`` and radial symmetry::

    u'' + u'/r = gamma sqrt(2 u) / f,    u'(0) = 0,  u(R) = b0^2/2

which :func:`scipy.integrate.solve_bvp` solves with its singular term
``S y / r`` (regular at ``r = 0``). ``|grad b| = |u'| / b``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_bvp

__all__ = ["RadialSteadyState", "radial_steady_state"]


@dataclass(frozen=True)
class RadialSteadyState:
    """Steady radial b on a disk; callables of r (``0 <= r <= R``)."""

    R: float
    b0: float
    _sol: object

    def b(self, r: ArrayLike) -> NDArray[np.float64]:
        """``b(r)``."""
        u = self._sol.sol(np.asarray(r, dtype=float))[0]
        return np.sqrt(2.0 * u)

    def grad_b(self, r: ArrayLike) -> NDArray[np.float64]:
        """``|b'(r)|``."""
        u, du = self._sol.sol(np.asarray(r, dtype=float))
        return np.abs(du) / np.sqrt(2.0 * u)


def radial_steady_state(
    R: float, b0: float, gamma: float = 1.0, diffusion_factor: float = 1.0, tol: float = 1e-10
) -> RadialSteadyState:
    """Solve the steady radial problem on the disk of radius ``R``.

    Parameters
    ----------
    R : float
        Disk radius.
    b0 : float
        Boundary value.
    gamma : float
        Depolymerisation rate.
    diffusion_factor : float
        ``f`` of ``f Laplacian(b^2/2)``.
    tol : float
        Residual tolerance passed to ``solve_bvp``.

    Raises
    ------
    RuntimeError
        If ``solve_bvp`` does not converge.
    """
    if R <= 0 or b0 <= 0:
        raise ValueError(f"R and b0 must be positive, got R={R}, b0={b0}")
    u0 = 0.5 * b0 * b0
    S = np.array([[0.0, 0.0], [0.0, -1.0]])

    def rhs(r, y):
        return np.vstack([y[1], gamma * np.sqrt(2.0 * np.maximum(y[0], 0.0)) / diffusion_factor])

    def bc(ya, yb):
        return np.array([ya[1], yb[0] - u0])

    r = np.linspace(0.0, R, 201)
    guess = np.vstack([np.full_like(r, u0), np.zeros_like(r)])
    sol = solve_bvp(rhs, bc, r, guess, S=S, tol=tol, max_nodes=100000)
    if not sol.success:
        raise RuntimeError(f"solve_bvp did not converge: {sol.message}")
    return RadialSteadyState(R=R, b0=b0, _sol=sol)
