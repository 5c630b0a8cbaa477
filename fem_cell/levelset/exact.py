"""Exact signed distances and curvatures of circles and ellipses, for verification.

Tests and studies compare the level-set machinery against these. The ellipse
distance follows Eberly, "Distance from a point to an ellipse, an ellipsoid,
or a hyperellipsoid" (2013): in the first quadrant the foot point is the
unique root of a monotone function, found here by vectorised bisection to
machine precision.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["circle_distance", "ellipse_distance", "ellipse_curvature_field"]


def circle_distance(X: NDArray, Y: NDArray, center=(0.0, 0.0), radius: float = 0.5) -> NDArray[np.float64]:
    """Signed distance to the circle (negative inside)."""
    return np.hypot(np.asarray(X) - center[0], np.asarray(Y) - center[1]) - radius


def _ellipse_foot(y0, y1, e0, e1):
    """Foot point (x0, x1) on x0^2/e0^2 + x1^2/e1^2 = 1 of points y0, y1 >= 0, for e0 >= e1."""
    x0 = np.empty_like(y0)
    x1 = np.empty_like(y1)
    # coordinates within round-off of an axis are on it (the bisection below is ill-conditioned there)
    tiny = 1e-12 * e0
    y0 = np.where(y0 < tiny, 0.0, y0)
    y1 = np.where(y1 < tiny, 0.0, y1)
    gen = (y0 > 0) & (y1 > 0)
    # general case: F(t) = (e0 y0/(t + e0^2))^2 + (e1 y1/(t + e1^2))^2 - 1 decreases on t > -e1^2
    a, b = y0[gen], y1[gen]
    lo = -e1**2 + e1 * b
    hi = -e1**2 + np.sqrt((e0 * a) ** 2 + (e1 * b) ** 2)
    for _ in range(200):
        t = 0.5 * (lo + hi)
        f = (e0 * a / (t + e0**2)) ** 2 + (e1 * b / (t + e1**2)) ** 2 - 1.0
        lo = np.where(f > 0, t, lo)
        hi = np.where(f > 0, hi, t)
    t = 0.5 * (lo + hi)
    x0[gen] = e0**2 * a / (t + e0**2)
    x1[gen] = e1**2 * b / (t + e1**2)
    # on the minor axis (y0 = 0): the co-vertex
    m = (y0 <= 0)
    x0[m] = 0.0
    x1[m] = e1
    # on the major axis (y1 = 0, y0 > 0)
    m = (y1 <= 0) & (y0 > 0)
    near = m & (y0 < (e0**2 - e1**2) / e0)
    x0[near] = e0**2 * y0[near] / (e0**2 - e1**2)
    x1[near] = e1 * np.sqrt(np.clip(1.0 - (x0[near] / e0) ** 2, 0.0, None))
    far = m & ~near
    x0[far] = e0
    x1[far] = 0.0
    return x0, x1


def ellipse_distance(X: NDArray, Y: NDArray, center=(0.0, 0.0), a: float = 0.4, b: float = 0.7,
                     return_foot: bool = False):
    """Signed distance to the ellipse ``(x/a)^2 + (y/b)^2 = 1`` (negative inside), exact.

    With ``return_foot`` also the foot points ``(FX, FY)`` (closest points on the ellipse).
    """
    X = np.asarray(X, dtype=float) - center[0]
    Y = np.asarray(Y, dtype=float) - center[1]
    swap = b > a
    u, v = (np.abs(Y), np.abs(X)) if swap else (np.abs(X), np.abs(Y))
    e0, e1 = (b, a) if swap else (a, b)
    f0, f1 = _ellipse_foot(u.ravel(), v.ravel(), e0, e1)
    f0 = f0.reshape(u.shape)
    f1 = f1.reshape(u.shape)
    d = np.hypot(u - f0, v - f1)
    inside = (X / a) ** 2 + (Y / b) ** 2 < 1.0
    d = np.where(inside, -d, d)
    if not return_foot:
        return d
    fx, fy = (f1, f0) if swap else (f0, f1)
    return d, center[0] + np.sign(X + 0.0) * fx, center[1] + np.sign(Y + 0.0) * fy


def ellipse_curvature_field(X: NDArray, Y: NDArray, center=(0.0, 0.0), a: float = 0.4, b: float = 0.7) -> NDArray:
    """Curvature of the level set of the ellipse's signed distance through each point.

    ``kappa0 / (1 + kappa0 d)`` with ``kappa0`` the ellipse's curvature at the
    foot point and ``d`` the signed distance (valid off the medial axis).
    """
    d, fx, fy = ellipse_distance(X, Y, center, a, b, return_foot=True)
    px, py = fx - center[0], fy - center[1]
    # at (a cos t, b sin t): kappa0 = a b / (a^2 sin^2 t + b^2 cos^2 t)^(3/2)
    kappa0 = a * b / ((a * py / b) ** 2 + (b * px / a) ** 2) ** 1.5
    return kappa0 / (1.0 + kappa0 * d)
