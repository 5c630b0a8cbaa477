r"""The periodic cubic spline of a closed boundary, built and evaluated by compiled kernels.

The FE step fits periodic cubic splines to the zero contour several times a step (the chord-length
fit and its arc-length re-parametrisation in :func:`~fem_cell.fe.meshing.resample_polygon`) and
evaluates them at a few hundred points each time (the arc length, the boundary samples, the moving
mesh's closest points). :class:`scipy.interpolate.CubicSpline` computes the same interpolant, but its
input checks and general banded solver cost far more than the arithmetic for a hundred knots, so
:class:`PeriodicSpline` solves the cyclic system itself.

With knots ``x_0 < ... < x_n``, values ``y_i`` (``y_n = y_0``), ``h_i = x_{i+1} - x_i`` and the
second derivatives ``M_i`` at the knots (periodic, ``M_n = M_0``), continuity of the first
derivative gives the cyclic tridiagonal system

.. math::

    h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1}
        = 6 \left(\frac{y_{i+1} - y_i}{h_i} - \frac{y_i - y_{i-1}}{h_{i-1}}\right),

indices mod ``n``; it is strictly diagonally dominant, and the Sherman-Morrison form of the Thomas
algorithm solves it in ``O(n)`` for every column of ``y`` at once. On ``[x_i, x_{i+1}]``, with
``t = x - x_i``,

.. math::

    S(x) = y_i + \left(\frac{y_{i+1} - y_i}{h_i} - h_i \frac{2 M_i + M_{i+1}}{6}\right) t
         + \frac{M_i}{2} t^2 + \frac{M_{i+1} - M_i}{6 h_i} t^3 .

The spline is a :class:`scipy.interpolate.PPoly` (the layout of CubicSpline's coefficients,
``extrapolate="periodic"``), so everything that takes a CubicSpline takes it; only the call is
replaced by a compiled one. ``tests/test_fe_spline.py`` compares it with CubicSpline.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import PPoly

__all__ = ["PeriodicSpline"]


@njit(cache=True)
def _second_derivatives(x, y):  # pragma: no cover - compiled
    """``M_i``, ``i < n``, of the periodic spline through ``(x_i, y_i)``, ``y`` of shape ``(n + 1, d)``."""
    n = len(x) - 1
    d = y.shape[1]
    h = np.empty(n)
    for i in range(n):
        h[i] = x[i + 1] - x[i]
    sub = np.empty(n)  # coefficient of M_{i-1} in row i (row 0: of M_{n-1}, the top-right corner)
    diag = np.empty(n)
    sup = np.empty(n)  # coefficient of M_{i+1} in row i (row n-1: of M_0, the bottom-left corner)
    rhs = np.empty((n, d))
    for i in range(n):
        hm = h[i - 1] if i > 0 else h[n - 1]
        sub[i] = hm
        diag[i] = 2.0 * (hm + h[i])
        sup[i] = h[i]
        im = i - 1 if i > 0 else n - 1
        for j in range(d):
            rhs[i, j] = 6.0 * ((y[i + 1, j] - y[i, j]) / h[i] - (y[i, j] - y[im, j]) / hm)
    # Sherman-Morrison: A = T + u v^T with T tridiagonal, u = (g, 0, ..., alpha), v = (1, 0, ..., beta / g)
    alpha, beta = sup[n - 1], sub[0]
    g = -diag[0]
    b = diag.copy()
    b[0] -= g
    b[n - 1] -= alpha * beta / g
    # Thomas on T for [rhs | u] together
    m = d + 1
    r = np.zeros((n, m))
    r[:, :d] = rhs
    r[0, d] = g
    r[n - 1, d] = alpha
    cp = np.empty(n)
    cp[0] = sup[0] / b[0]
    for j in range(m):
        r[0, j] /= b[0]
    for i in range(1, n):
        den = b[i] - sub[i] * cp[i - 1]
        cp[i] = sup[i] / den
        for j in range(m):
            r[i, j] = (r[i, j] - sub[i] * r[i - 1, j]) / den
    for i in range(n - 2, -1, -1):
        for j in range(m):
            r[i, j] -= cp[i] * r[i + 1, j]
    zf = (r[0, d] + beta * r[n - 1, d] / g)
    out = np.empty((n, d))
    for j in range(d):
        f = (r[0, j] + beta * r[n - 1, j] / g) / (1.0 + zf)
        for i in range(n):
            out[i, j] = r[i, j] - f * r[i, d]
    return out


@njit(cache=True)
def _coefficients(x, y):  # pragma: no cover - compiled
    """PPoly coefficients ``(4, n, d)`` of the periodic cubic spline (highest power first)."""
    n = len(x) - 1
    d = y.shape[1]
    M = _second_derivatives(x, y)
    c = np.empty((4, n, d))
    for i in range(n):
        hi = x[i + 1] - x[i]
        ip = i + 1 if i + 1 < n else 0
        for j in range(d):
            c[0, i, j] = (M[ip, j] - M[i, j]) / (6.0 * hi)
            c[1, i, j] = 0.5 * M[i, j]
            c[2, i, j] = (y[i + 1, j] - y[i, j]) / hi - hi * (2.0 * M[i, j] + M[ip, j]) / 6.0
            c[3, i, j] = y[i, j]
    return c


@njit(cache=True)
def _locate(x, s):  # pragma: no cover - compiled
    """The piece ``i`` of ``s`` wrapped into the period, and ``s``'s offset ``dx`` in it."""
    n = x.shape[0] - 1
    x0, period = x[0], x[n] - x[0]
    t = x0 + (s - x0) % period
    i = np.searchsorted(x, t, side="right") - 1
    i = min(max(i, 0), n - 1)
    return i, t - x[i]


@njit(cache=True)
def _horner(c, i, j, dx, nu):  # pragma: no cover - compiled
    """Derivative ``nu`` of component ``j`` of piece ``i`` at offset ``dx`` (Horner)."""
    k = c.shape[0]
    acc = 0.0
    for m in range(k - nu):
        p = k - 1 - m  # power of c[m]
        f = 1.0
        for r in range(nu):
            f *= p - r
        acc = acc * dx + f * c[m, i, j]
    return acc


@njit(cache=True)
def _evaluate(x, c, s, nu):  # pragma: no cover - compiled
    """Derivative ``nu`` of the piecewise polynomial at the points ``s``, wrapped into one period."""
    d = c.shape[2]
    out = np.zeros((len(s), d))
    for q in range(len(s)):
        i, dx = _locate(x, s[q])
        for j in range(d):
            out[q, j] = _horner(c, i, j, dx, nu)
    return out


@njit(cache=True)
def _evaluate_upto(x, c, s, nu_max):  # pragma: no cover - compiled
    """Derivatives ``0 .. nu_max`` at the points ``s`` (``(nu_max + 1, len(s), d)``): :func:`_evaluate`'s
    values for each, the piece found once per point."""
    d = c.shape[2]
    out = np.zeros((nu_max + 1, len(s), d))
    for q in range(len(s)):
        i, dx = _locate(x, s[q])
        for nu in range(nu_max + 1):
            for j in range(d):
                out[nu, q, j] = _horner(c, i, j, dx, nu)
    return out


class PeriodicSpline(PPoly):
    """Periodic cubic interpolating spline of vector (or scalar) values; a :class:`~scipy.interpolate.PPoly`.

    Use :meth:`interpolate`; the result equals ``CubicSpline(x, y, bc_type="periodic")`` to round-off and
    evaluates periodically outside ``[x_0, x_n]``.
    """

    @classmethod
    def interpolate(cls, x: ArrayLike, y: ArrayLike, check: bool = True) -> "PeriodicSpline":
        """The spline through ``(x_i, y_i)``.

        Parameters
        ----------
        x : (n + 1,) array_like
            Strictly increasing knots.
        y : (n + 1,) or (n + 1, d) array_like
            Values, ``y[-1] == y[0]`` (the period closes there).
        check : bool
            Check the knots and the closure (``False``: the caller built them so, e.g. a resampling).
        """
        x = np.ascontiguousarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        scalar = y.ndim == 1
        y2 = np.ascontiguousarray(y.reshape(len(y), -1))
        if x.ndim != 1 or len(x) != len(y2) or len(x) < 4:
            raise ValueError(f"PeriodicSpline needs at least 4 knots and one value per knot, got {x.shape} and "
                             f"{y.shape}")
        if check and not np.all(np.diff(x) > 0):
            raise ValueError("PeriodicSpline: the knots must be strictly increasing")
        if check and float(np.abs(y2[0] - y2[-1]).max()) > 1e-12 * (1.0 + float(np.abs(y2[0]).max())):
            raise ValueError("PeriodicSpline: the first and last values must be equal (a closed curve)")
        c = _coefficients(x, y2)
        return cls.construct_fast(c[:, :, 0] if scalar else c, x, extrapolate="periodic")

    def derivatives(self, s: ArrayLike, nu_max: int) -> NDArray[np.float64]:
        """Derivatives ``0 .. nu_max`` (at most 3) at the points ``s`` (1-D): ``(nu_max + 1, len(s)) + (d,)``,
        entry ``nu`` equal to ``self(s, nu)``."""
        if not 0 <= nu_max < self.c.shape[0]:
            raise ValueError(f"nu_max must be in 0..{self.c.shape[0] - 1}, got {nu_max!r}")
        s_arr = np.ascontiguousarray(s, dtype=float).ravel()
        c = self.c if self.c.ndim == 3 else self.c[:, :, None]
        v = _evaluate_upto(self.x, np.ascontiguousarray(c), s_arr, int(nu_max))
        return v.reshape((nu_max + 1, len(s_arr)) + self.c.shape[2:])

    def __call__(self, s, nu: int = 0, extrapolate=None) -> NDArray[np.float64]:
        """Derivative ``nu`` (0-3) at ``s``: shape ``s.shape + (d,)`` (``s.shape`` for scalar values)."""
        if extrapolate not in (None, "periodic") or not 0 <= nu < self.c.shape[0]:
            return super().__call__(s, nu, extrapolate)
        s_arr = np.asarray(s, dtype=float)
        c = self.c if self.c.ndim == 3 else self.c[:, :, None]
        v = _evaluate(self.x, np.ascontiguousarray(c), np.ascontiguousarray(s_arr.ravel()), int(nu))
        return v.reshape(s_arr.shape + self.c.shape[2:])
