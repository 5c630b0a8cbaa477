r"""Shape step of the traveling-domain map: the boundary-value problem (4.3).

Given a guess ``g(phi)`` of the boundary flux ``|grad b|`` as a function of
the normal angle on ``[0, pi]``, the upper half of a traveling boundary,
parametrised by arc length ``s`` counter-clockwise from its right-most
point, solves::

    C2 dphi/ds = A(s0) + (B(s0) - k) cos(phi) - g(phi),   phi(0) = 0, phi(s0) = pi
       dy/ds   = cos(phi),                                 y(0) = 0,   y(s0) = 0
       dx/ds   = -sin(phi)

with ``(A, B) = protrusion_coefficients(params, 2 s0)`` (``2 s0`` is the
perimeter, itself unknown). This is ``k cos(phi) = V_n`` with
``kappa = dphi/ds``. The two end conditions fix the two unknowns
``(s0, k)``; they are found by shooting (:func:`scipy.integrate.solve_ivp`,
DOP853, ``rtol ~ 1e-11``, and :func:`scipy.optimize.root`).

Initial guess. While the boundary is convex (``dphi/ds > 0``) the same
problem can be written with ``phi`` as the variable::

    s0 = C2 int_0^pi dphi / q(phi),   0 = y(s0) = C2 int_0^pi cos(phi) dphi / q(phi),
    q(phi) = A + (B - k) cos(phi) - g(phi) > 0

two algebraic equations solved by Gauss-Legendre quadrature, started from
the circle of constant ``g = mean(g)``: ``k = B``, ``pi/s0 = beta/s0^2 - Vd/2
- c`` (a quadratic in ``1/s0``). The shooting then starts next to its root.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp
from scipy.optimize import root

from ..errors import SolverFailure
from ..model import ModelParams, protrusion_coefficients, traveling_domain_problem
from ..schema import default

__all__ = ["TravelingShape", "circle_solution", "quadrature_guess", "solve_shape", "even_extension"]

log = logging.getLogger(__name__)

GFunc = Callable[[NDArray[np.float64]], NDArray[np.float64]]


@dataclass(frozen=True)
class TravelingShape:
    """Result of the shape step.

    Attributes
    ----------
    s0, k : float
        Half perimeter and speed.
    s, phi, x, y : numpy.ndarray
        The upper half boundary at ``n + 1`` points equally spaced in arc
        length, ``s[0] = 0`` (right-most point, ``phi = 0``) to
        ``s[n] = s0`` (left-most point, ``phi = pi``); ``x`` centred so that
        the right-most and left-most points are at ``+-x[0]`` (the paper's
        ``x(0) = 1/2 int sin(phi) ds``).
    polygon : numpy.ndarray
        The whole boundary, ``(2n, 2)``, counter-clockwise from ``(x[0], 0)``,
        mirrored about the x-axis, first vertex not repeated.
    polygon_phi : numpy.ndarray
        The normal angle at each polygon vertex (``-phi`` on the lower half).
    area : float
        Enclosed area integrated with the ODE (``2 int x cos(phi) ds``).
    shooting_residual : float
        ``max(|phi(s0) - pi|, |y(s0)|)`` at the solution.
    guess : tuple of float
        The ``(s0, k)`` of the quadrature form that started the shooting.
    """

    s0: float
    k: float
    s: NDArray[np.float64]
    phi: NDArray[np.float64]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    polygon: NDArray[np.float64]
    polygon_phi: NDArray[np.float64]
    area: float
    shooting_residual: float
    guess: tuple[float, float]

    @property
    def perimeter(self) -> float:
        return 2.0 * self.s0

    @property
    def diameter(self) -> float:
        """The larger side of the boundary's bounding box."""
        return float(np.ptp(self.polygon, axis=0).max())


def even_extension(g: GFunc) -> GFunc:
    """Extend ``g`` from ``[0, pi]`` to all angles, even about 0 and about pi.

    The shooting may step slightly past ``phi = pi`` (or, for a trial
    ``(s0, k)``, anywhere); the boundary is symmetric about the x-axis, so
    ``g(-phi) = g(phi)`` and ``g(2 pi - phi) = g(phi)``.
    """

    def ext(phi: NDArray[np.float64]) -> NDArray[np.float64]:
        p = np.abs(np.remainder(np.asarray(phi, dtype=float) + math.pi, 2.0 * math.pi) - math.pi)
        return np.asarray(g(p), dtype=float)

    return ext


def _check_params(params: ModelParams) -> None:
    problem = traveling_domain_problem(params.terms, params.C2)
    if problem is not None:
        raise ValueError(f"params: {problem}")


def circle_solution(params: ModelParams, c: float) -> tuple[float, float]:
    """Exact ``(s0, k)`` of (4.3) for a constant ``g = c``: a circle of radius ``s0/pi``.

    ``k = B(s0)`` and ``C2 pi / s0 = A(s0) - c``, i.e.
    ``beta u^2 - C2 pi u - (Vd/2 + c) = 0`` for ``u = 1/s0``.
    """
    _check_params(params)
    disc = (params.C2 * math.pi) ** 2 + 4.0 * params.beta * (0.5 * params.Vd + c)
    if disc < 0:
        raise ValueError(f"c = {c}: no circular traveling domain (discriminant {disc:.3g} < 0)")
    u = (params.C2 * math.pi + math.sqrt(disc)) / (2.0 * params.beta)
    s0 = 1.0 / u
    _, b = protrusion_coefficients(params, 2.0 * s0)
    return s0, b


def quadrature_guess(g: GFunc, params: ModelParams, nodes: int = 256) -> tuple[float, float]:
    """``(s0, k)`` from the quadrature form (``phi`` as the variable); see the module docstring.

    Raises
    ------
    SolverFailure
        If no convex solution is found (``q(phi) <= 0`` somewhere).
    """
    _check_params(params)
    t, w = np.polynomial.legendre.leggauss(nodes)
    phi = 0.5 * math.pi * (t + 1.0)
    w = 0.5 * math.pi * w
    gq = np.asarray(g(phi), dtype=float)
    cos = np.cos(phi)

    def residual(z: NDArray[np.float64]) -> NDArray[np.float64]:
        s0, k = z
        if s0 <= 0:
            return np.array([1e3 * (1.0 - s0), 1e3])
        a, b = protrusion_coefficients(params, 2.0 * s0)
        q = a + (b - k) * cos - gq
        if np.any(q <= 0):
            # outside the convex set: a large residual that points back towards it
            return np.array([1e3 * (1.0 - q.min()), 1e3 * (1.0 - q.min())])
        return np.array([s0 - params.C2 * (w / q).sum(), params.C2 * (w * cos / q).sum()])

    start = circle_solution(params, float(np.dot(w, gq) / math.pi))
    sol = root(residual, np.array(start), method="hybr", options={"xtol": 1e-14})
    # judge by the residual: hybr may report "not making good progress" at a root found to round-off
    if np.max(np.abs(sol.fun)) > 1e-9:
        raise SolverFailure(
            "traveling shape step: no convex solution of (4.3) for this g (quadrature form residual "
            f"{np.max(np.abs(sol.fun)):.3g}); g may exceed the protrusion rate somewhere on [0, pi]"
        )
    return float(sol.x[0]), float(sol.x[1])


def _scalar(g: GFunc) -> Callable[[float], float]:
    """``g`` at one angle; a cosine series (even and 2 pi-periodic already) by Clenshaw's recurrence in
    ``cos(phi)``, which is what makes a shot cheap (the ODE right-hand side is called ~10^3 times)."""
    coef = getattr(g, "cosine_coefficients", None)
    if coef is None:
        return lambda phi: float(g(np.array([phi]))[0])
    c0, rest = float(coef[0]), [float(c) for c in coef[:0:-1]]

    def gs(phi: float) -> float:
        x = math.cos(phi)
        b1 = b2 = 0.0
        for c in rest:
            b1, b2 = 2.0 * x * b1 - b2 + c, b1
        return c0 + x * b1 - b2

    return gs


def _rhs(params: ModelParams, g: GFunc, s0: float, k: float):
    a, b = protrusion_coefficients(params, 2.0 * s0)
    c2 = params.C2
    gs = _scalar(g)

    def f(_s: float, u: NDArray[np.float64]) -> NDArray[np.float64]:
        phi, _y, x = u[0], u[1], u[2]
        c, s = math.cos(phi), math.sin(phi)
        dphi = (a + (b - k) * c - gs(phi)) / c2
        return np.array([dphi, c, -s, x * c])

    return f


def _shoot(params: ModelParams, g: GFunc, s0: float, k: float, rtol: float, atol: float, dense: bool = False):
    return solve_ivp(_rhs(params, g, s0, k), (0.0, s0), np.zeros(4), method="DOP853",
                     rtol=rtol, atol=atol, dense_output=dense)


def solve_shape(
    g: GFunc,
    params: ModelParams,
    n: int = default("traveling.n"),
    *,
    rtol: float = 1e-11,
    atol: float = 1e-13,
    guess: tuple[float, float] | None = None,
) -> TravelingShape:
    """Solve (4.3) for ``(s0, k)`` by shooting and recover the boundary.

    Parameters
    ----------
    g : callable
        ``g(phi)`` on ``[0, pi]`` (vectorised); it is extended evenly
        (:func:`even_extension`).
    params : ModelParams
        Model parameters (``beta``, ``Vd``, ``C2``).
    n : int
        The upper half is returned at ``n + 1`` points equally spaced in arc
        length, the polygon has ``2 n`` vertices (the paper's ``n = 2000``).
    rtol, atol : float
        Tolerances of :func:`~scipy.integrate.solve_ivp` (DOP853).
    guess : (float, float), optional
        Start of the root finder; default :func:`quadrature_guess`.

    Raises
    ------
    ValueError
        For ``n < 8`` or parameters without curvature/protrusion.
    SolverFailure
        If the shooting does not converge.
    """
    if n < 8:
        raise ValueError(f"n must be an integer >= 8 (points on the half boundary), got {n}")
    _check_params(params)
    # a cosine series is even about 0 and pi already (and evaluated fast by the shot)
    gext = g if getattr(g, "cosine_coefficients", None) is not None else even_extension(g)
    quad_note = ""
    if guess is None:
        try:
            guess = quadrature_guess(gext, params)
        except SolverFailure as exc:
            # a non-convex solution may still exist: shoot from the circle of the mean g
            t, w = np.polynomial.legendre.leggauss(64)
            mean_g = float(np.dot(w, gext(0.5 * math.pi * (t + 1.0)))) / 2.0
            guess = circle_solution(params, mean_g)
            quad_note = f"; the quadrature form found no convex solution either ({exc})"
            log.warning("shape step: %s; shooting from the circle guess %s", exc, guess)

    s_min, s_max = 0.1 * guess[0], 10.0 * guess[0]

    def residual(z: NDArray[np.float64]) -> NDArray[np.float64]:
        s0, k = z
        if not s_min < s0 < s_max:
            # keep the trial half perimeter within a decade of the guess (long shots cost and never close)
            return np.array([1e3 * (1.0 + abs(s0)), 1e3])
        sol = _shoot(params, gext, s0, k, rtol, atol)
        if sol.status != 0:
            return np.array([1e3, 1e3])
        return np.array([sol.y[0, -1] - math.pi, sol.y[1, -1]])

    # a converging shot needs ~10 evaluations; cap the cost of hopeless ones
    sol = root(residual, np.array(guess, dtype=float), method="hybr", options={"xtol": 1e-13, "maxfev": 80})
    res = float(np.max(np.abs(residual(sol.x))))
    if res > 1e3 * rtol:
        raise SolverFailure(
            f"traveling shape step: shooting for (s0, k) did not converge from the guess {guess} "
            f"(end-condition residual {res:.3g}, allowed s0 in ({s_min:.3g}, {s_max:.3g})){quad_note}"
        )
    s0, k = float(sol.x[0]), float(sol.x[1])
    ivp = _shoot(params, gext, s0, k, rtol, atol, dense=True)
    s = np.linspace(0.0, s0, n + 1)
    u = ivp.sol(s)
    phi, y, x = u[0], u[1], u[2]
    # exact end values (dense output is accurate to rtol; the conditions hold to the residual)
    y[0], y[-1] = 0.0, 0.0
    shift = -0.5 * x[-1]
    x = x + shift
    area = 2.0 * (ivp.y[3, -1] + shift * ivp.y[1, -1])
    upper = np.column_stack([x, y])
    lower = np.column_stack([x[-2:0:-1], -y[-2:0:-1]])
    polygon = np.vstack([upper, lower])
    polygon_phi = np.concatenate([phi, -phi[-2:0:-1]])
    log.info("shape step: s0 = %.10g, k = %.10g, area = %.10g (residual %.2g)", s0, k, area, res)
    return TravelingShape(s0=s0, k=k, s=s, phi=phi, x=x, y=y, polygon=polygon, polygon_phi=polygon_phi,
                          area=float(area), shooting_residual=res, guess=(float(guess[0]), float(guess[1])))
