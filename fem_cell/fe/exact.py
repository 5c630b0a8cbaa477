r"""Exact and reference solutions for verifying the FE solver.

* :func:`radial_steady`: the disk of radius ``R`` at rest,
  ``f Laplacian(b^2/2) = gamma b``, ``b(R) = b0``, regular at 0, solved as
  the first-order system ``b' = q/b``, ``q' = gamma b / f - q/r``
  (``q = b b'``) by :func:`scipy.integrate.solve_bvp` with its singular
  term ``S y / r`` (which enforces ``q(0) = 0``).
* :class:`ShrinkingDisk`: an exact self-similar solution,
  ``b(r, t) = e^{-gamma t} s^{-1/2} (C - r^2 / (16 sqrt(s)))`` with
  ``s = (1 - e^{-gamma t}) / (2 gamma)``, which solves
  ``b_t = Laplacian(b^2/2) - gamma b`` exactly (checked symbolically with
  sympy, and numerically in ``tests/test_fe_exact.py``); its level set
  ``b = b0`` is the circle ``R(t)^2 = 16 sqrt(s) (C - b0 e^{gamma t} sqrt(s))``
  and ``|grad b| = e^{-gamma t} R / (8 s)`` there (``b > b0`` inside, so
  ``d b / d n = -|grad b|``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_bvp

__all__ = ["RadialSteady", "radial_steady", "ShrinkingDisk", "circle"]


@dataclass(frozen=True)
class RadialSteady:
    """The steady radial solution on a disk.

    Attributes
    ----------
    R : float
    b : callable
        ``b(r)`` for ``0 <= r <= R`` (the BVP's C1 interpolant).
    grad_b : float
        ``|b'(R)|``.
    """

    R: float
    b: Callable[[ArrayLike], NDArray[np.float64]]
    grad_b: float


def radial_steady(R: float, b0: float, gamma: float, f: float = 1.0, tol: float = 1e-10) -> RadialSteady:
    """Solve ``f (1/r)(r b b')' = gamma b`` on ``[0, R]``, ``b(R) = b0``, ``b'(0) = 0``."""
    if R <= 0 or b0 <= 0 or f <= 0:
        raise ValueError(f"need R, b0, f > 0; got R={R}, b0={b0}, f={f}")
    r = np.linspace(0.0, R, 400)

    def rhs(x, y):
        return np.vstack([y[1] / y[0], gamma * y[0] / f + 0.0 * x])

    S = np.array([[0.0, 0.0], [0.0, -1.0]])
    sol = solve_bvp(rhs, lambda ya, yb: np.array([yb[0] - b0, ya[1]]), r,
                    np.vstack([np.full_like(r, b0), 0.0 * r]), S=S, tol=tol, max_nodes=200000)
    if not sol.success:  # pragma: no cover - the BVP is benign for b0 > 0
        raise RuntimeError(f"radial reference did not converge: {sol.message}")
    return RadialSteady(R, lambda rr: sol.sol(np.asarray(rr, dtype=float))[0], float(abs(sol.sol(R)[1]) / b0))


@dataclass(frozen=True)
class ShrinkingDisk:
    """The exact self-similar solution (``f = 1``) and its moving circle ``b = b0``."""

    b0: float = 0.1
    C: float = 0.1
    gamma: float = 1.0

    def s(self, t: float) -> float:
        g = self.gamma
        return (1.0 - math.exp(-g * t)) / (2.0 * g) if g > 0 else 0.5 * t

    def b(self, r: ArrayLike, t: float) -> NDArray[np.float64]:
        s = self.s(t)
        return math.exp(-self.gamma * t) / math.sqrt(s) * (self.C - np.asarray(r) ** 2 / (16.0 * math.sqrt(s)))

    def R(self, t: float) -> float:
        s = self.s(t)
        R2 = 16.0 * math.sqrt(s) * (self.C - self.b0 * math.exp(self.gamma * t) * math.sqrt(s))
        if R2 <= 0:
            raise ValueError(f"the disk has vanished at t={t}")
        return math.sqrt(R2)

    def grad_b(self, t: float) -> float:
        """``|grad b|`` on the circle ``b = b0``."""
        return math.exp(-self.gamma * t) * self.R(t) / (8.0 * self.s(t))

    def b_xy(self, t: float) -> Callable[[NDArray], NDArray]:
        """``b(., t)`` for ``Function.interpolate`` (``x`` of shape (3, N))."""
        return lambda x: self.b(np.hypot(x[0], x[1]), t)


def circle(R: float, n: int = 4000, center: tuple[float, float] = (0.0, 0.0)) -> NDArray[np.float64]:
    """A finely sampled CCW circle (for meshing after resampling)."""
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.column_stack([center[0] + R * np.cos(th), center[1] + R * np.sin(th)])
