"""Geometry from the level set: exactness of the signed distance and convergence of n, kappa, areas,
perimeters and centroids on circles and ellipses (exact solutions from :mod:`fem_cell.levelset.exact`).

``python tests/test_levelset_geometry.py`` prints the convergence tables of ``docs/levelset.md``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import fem_cell  # noqa: F401  (runtime settings first)
from fem_cell.levelset import (
    Grid,
    area_subcell,
    area_vertex_count,
    centroid_area,
    centroid_psi_weighted,
    centroid_velocity,
    curvature,
    normal_angle,
    normals,
    perimeter_contour,
    perimeter_delta,
    perimeter_div_n,
    signed_distance,
)
from fem_cell.levelset.exact import circle_distance, ellipse_curvature_field, ellipse_distance
from fem_cell.shapes import polygon_centroid, shape_polygon

from conftest import table_bound

# An ellipse off the grid's symmetry lines, so that no error cancels by symmetry.
CENTER = (0.0137, -0.0071)
A, B = 0.4, 0.7
HS = [0.1, 0.05, 0.025, 0.0125]


def observed_rate(hs, errs) -> float:
    """Least-squares slope of log(err) against log(h)."""
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def ellipse_grid(h: float) -> tuple[Grid, np.ndarray]:
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), h)
    X, Y = g.mesh()
    return g, ellipse_distance(X, Y, CENTER, A, B)


def ellipse_perimeter() -> float:
    # Ramanujan's second approximation is exact to ~1e-10 for this aspect ratio
    hh = ((A - B) / (A + B)) ** 2
    return math.pi * (A + B) * (1 + 3 * hh / (10 + math.sqrt(4 - 3 * hh)))


# ---------------------------------------------------------------------------------------------------------------
# error functions, one per quantity (also used by __main__ for the tables)


def err_normal(h):
    g, d = ellipse_grid(h)
    X, Y = g.mesh()
    _, fx, fy = ellipse_distance(X, Y, CENTER, A, B, return_foot=True)
    # exact normal of a signed distance: (x - foot)/d
    m = (np.abs(d) < 2 * h) & (np.abs(d) > 1e-9)
    ex, ey = (X - fx) / d, (Y - fy) / d
    nx_, ny_ = normals(d, g)
    return float(np.max(np.hypot(nx_ - ex, ny_ - ey)[m]))


def err_curvature(h, method="formula"):
    g, d = ellipse_grid(h)
    X, Y = g.mesh()
    k = ellipse_curvature_field(X, Y, CENTER, A, B)
    m = np.abs(d) < 2 * h
    return float(np.max(np.abs(curvature(d, g, method=method) - k)[m]))


def err_area(h, fn):
    g, d = ellipse_grid(h)
    return abs(fn(d, g) - math.pi * A * B)


def err_perimeter(h, fn):
    g, d = ellipse_grid(h)
    return abs(fn(d, g) - ellipse_perimeter())


def err_centroid(h, fn):
    g, d = ellipse_grid(h)
    return float(np.hypot(*(np.asarray(fn(d, g)) - CENTER)))


PEANUT = shape_polygon("peanut", (0.05, 0.02), 4000)


def err_centroid_peanut(h):
    """Area centroid of the (non-symmetric about the grid) peanut against its polygon centroid."""
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), h)
    d = signed_distance(g, PEANUT)
    return float(np.hypot(*(np.asarray(centroid_area(d, g)) - polygon_centroid(PEANUT))))


# ---------------------------------------------------------------------------------------------------------------


def test_signed_distance_square_is_exact():
    """Distance to an axis-aligned square is known in closed form: exact to round-off."""
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), 0.05)
    X, Y = g.mesh()
    c, s = np.array([0.013, -0.021]), 0.37
    sq = c + s * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)
    qx, qy = np.abs(X - c[0]) - s, np.abs(Y - c[1]) - s
    exact = np.hypot(np.maximum(qx, 0), np.maximum(qy, 0)) + np.minimum(np.maximum(qx, qy), 0)
    assert np.max(np.abs(signed_distance(g, sq) - exact)) < 1e-13
    # orientation and a repeated first vertex do not matter
    assert np.max(np.abs(signed_distance(g, np.vstack([sq[::-1], sq[-1:]])) - exact)) < 1e-13


def test_signed_distance_ellipse_and_hole():
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), 0.05)
    X, Y = g.mesh()
    poly = shape_polygon("ellipse", CENTER, 20000, a=A, b=B)
    exact = ellipse_distance(X, Y, CENTER, A, B)
    # sampling error of the polygon: sagitta (2 pi b / N)^2 kappa_max / 8 ~ 1e-8
    assert np.max(np.abs(signed_distance(g, poly) - exact)) < 2e-8
    hole = shape_polygon("circle", CENTER, 4000, radius=0.2)[::-1]  # clockwise: a hole
    psi = signed_distance(g, [poly, hole])
    r = np.hypot(X - CENTER[0], Y - CENTER[1])
    assert np.all(psi[r < 0.19] > 0) and np.all(psi[(r > 0.21) & (exact < -0.01)] < 0)


def test_signed_distance_pruning_is_exact():
    """The bounding-box pruning gives the brute-force answer on a non-convex star with long and short edges."""
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), 0.04)
    u = np.linspace(0, 2 * np.pi, 157, endpoint=False)
    r = 0.55 + 0.25 * np.cos(5 * u) + 0.05 * np.sin(17 * u)
    star = np.column_stack([r * np.cos(u), r * np.sin(u)])
    star = np.vstack([star[:60], star[60:61] * 0.2, star[100:]])  # a long chord through the middle
    P = g.points()
    a, b = star, np.roll(star, -1, axis=0)
    e = b - a
    t = np.clip(np.einsum("pkd,kd->pk", P[:, None, :] - a[None], e) / np.einsum("kd,kd->k", e, e), 0, 1)
    dist = np.min(np.linalg.norm(P[:, None, :] - (a[None] + t[..., None] * e[None]), axis=2), axis=1)
    from matplotlib.path import Path

    inside = Path(star).contains_points(P)
    brute = np.where(inside, -dist, dist).reshape(g.shape)
    assert np.max(np.abs(signed_distance(g, star) - brute)) < 1e-13


def test_signed_distance_bad_input():
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), 0.1)
    with pytest.raises(ValueError, match="polygon 0"):
        signed_distance(g, np.zeros((2, 2)))
    with pytest.raises(ValueError, match="non-finite"):
        signed_distance(g, np.array([[0.0, 0.0], [1.0, 0.0], [np.nan, 1.0]]))


def test_normal_angle_range_and_values():
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), 0.05)
    X, Y = g.mesh()
    d = circle_distance(X, Y, (0.013, 0.007), 0.5)
    phi = normal_angle(d, g)
    assert phi.min() >= -math.pi and phi.max() <= math.pi
    m = np.abs(d) < 0.1
    ex = np.arctan2(Y - 0.007, X - 0.013)
    err = np.abs(np.angle(np.exp(1j * (phi - ex))))[m]
    # central differences of the cone r: D u = grad u + h^2/6 (u_xxx, u_yyy) + O(h^4), u_xxx = -3 x y^2 / r^5,
    # so the gradient's direction is off by at most h^2/6 |(u_xxx, u_yyy)| = h^2 |sin 2 theta| / (4 r^2) <= h^2/(4 r^2)
    # (measured: at most 0.50 of it; the O(h^4/r^4) rest is below 2 % of it here)
    r = np.hypot(X - 0.013, Y - 0.007)[m]
    bound = g.h**2 / (4 * r**2)
    assert np.all(err <= 1.02 * bound), (err / bound).max()


#: docs/levelset.md ("Geometry"), ``python tests/test_levelset_geometry.py``: the errors at TABLE_HS. The finest
#: level of each test below is bounded by the fitted model of its row (``conftest.table_bound``).
TABLE_HS = (*HS, 0.00625)
TABLE = {
    "normal": (1.99e-01, 2.06e-02, 3.30e-03, 6.30e-04, 1.43e-04),
    "curvature formula": (5.46e+00, 4.02e-01, 4.19e-02, 7.40e-03, 1.63e-03),
    "curvature div_n": (9.68e+00, 1.10e+00, 1.53e-01, 2.92e-02, 6.51e-03),
    "area subcell": (5.37e-03, 1.29e-03, 3.30e-04, 8.21e-05, 2.04e-05),
    "perimeter contour": (9.71e-03, 2.37e-03, 5.89e-04, 1.48e-04, 3.69e-05),
    "perimeter delta": (2.47e-02, 4.89e-03, 1.82e-03, 8.09e-04, 1.76e-04),
    "perimeter div n (paper)": (2.08e-02, 4.96e-03, 1.23e-03, 3.05e-04, 7.63e-05),
    "centroid area": (8.12e-05, 5.37e-07, 2.85e-06, 6.33e-07, 7.77e-08),
    "centroid psi-weighted (paper)": (9.81e-04, 1.78e-04, 2.44e-05, 3.88e-06, 1.12e-06),
}


@pytest.mark.parametrize(
    "name, fn, expected",
    [
        ("normal", err_normal, 2.0),
        ("curvature formula", lambda h: err_curvature(h, "formula"), 2.0),
        ("curvature div_n", lambda h: err_curvature(h, "div_n"), 2.0),
        ("area subcell", lambda h: err_area(h, area_subcell), 2.0),
        ("perimeter contour", lambda h: err_perimeter(h, perimeter_contour), 2.0),
        ("perimeter delta", lambda h: err_perimeter(h, perimeter_delta), 1.7),
        ("perimeter div n (paper)", lambda h: err_perimeter(h, perimeter_div_n), 2.0),
        ("centroid area", lambda h: err_centroid(h, centroid_area), 2.0),
        ("centroid psi-weighted (paper)", lambda h: err_centroid(h, centroid_psi_weighted), 2.0),
    ],
)
def test_geometry_convergence(name, fn, expected):
    errs = [fn(h) for h in HS]
    rate = observed_rate(HS, errs)
    assert rate >= expected - 0.2, f"{name}: observed rate {rate:.2f} < {expected} - 0.2; errors {errs}"
    finest = table_bound(TABLE_HS, TABLE[name], HS[-1])
    assert errs[-1] < finest, f"{name}: finest error {errs[-1]:.3e} >= {finest:.3e} (rate {rate:.2f})"


def test_area_vertex_count_first_order():
    """The paper's vertex count: first order on average (the error oscillates with the position)."""
    errs = []
    for h in HS:
        # average over sub-cell shifts of the centre: the count's error is O(h) but not monotone
        e = []
        for s in np.linspace(0.0, 1.0, 5, endpoint=False):
            g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), h)
            X, Y = g.mesh()
            d = ellipse_distance(X, Y, (CENTER[0] + s * h, CENTER[1] + 0.37 * s * h), A, B)
            e.append(abs(area_vertex_count(d, g) - math.pi * A * B))
        errs.append(max(e))
    rate = observed_rate(HS, errs)
    assert rate >= 0.8, f"vertex-count area: observed rate {rate:.2f} < 1 - 0.2; errors {errs}"
    assert errs[-1] < 2e-3 * math.pi * A * B / 0.0125 * HS[-1]


def test_centroid_area_nonsymmetric_shape():
    hs = HS[:3]
    errs = [err_centroid_peanut(h) for h in hs]
    rate = observed_rate(hs, errs)
    assert rate >= 1.8, f"peanut area centroid: observed rate {rate:.2f} < 2 - 0.2; errors {errs}"
    assert errs[-1] < 1e-4


def test_centroid_velocity_exact_for_linear_motion():
    t = np.linspace(0.0, 1.0, 301)
    c = np.column_stack([0.3 + 2.0 * t, -0.1 - 0.5 * t])
    vx, vy = centroid_velocity(t, c, lag=100)
    assert np.all(np.isnan(vx[:100]))
    assert np.allclose(vx[100:], 2.0, rtol=0, atol=1e-12) and np.allclose(vy[100:], -0.5, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="lag"):
        centroid_velocity(t, c, lag=0)


def _table():
    rows = [
        ("normal |n - n_ex| (band 2h)", err_normal),
        ("kappa formula (band 2h)", lambda h: err_curvature(h, "formula")),
        ("kappa div_n (band 2h)", lambda h: err_curvature(h, "div_n")),
        ("area subcell", lambda h: err_area(h, area_subcell)),
        ("area vertex count (paper)", lambda h: err_area(h, area_vertex_count)),
        ("perimeter contour", lambda h: err_perimeter(h, perimeter_contour)),
        ("perimeter delta", lambda h: err_perimeter(h, perimeter_delta)),
        ("perimeter div n (paper)", lambda h: err_perimeter(h, perimeter_div_n)),
        ("centroid area", lambda h: err_centroid(h, centroid_area)),
        ("centroid psi-weighted (paper)", lambda h: err_centroid(h, centroid_psi_weighted)),
        ("centroid area, peanut", err_centroid_peanut),
    ]
    hs = HS + [0.00625]
    print(f"ellipse a={A}, b={B}, centre {CENTER}; errors at h = {hs}")
    for name, fn in rows:
        errs = [fn(h) for h in hs]
        print(f"| {name:32s} | " + " | ".join(f"{e:.2e}" for e in errs) + f" | {observed_rate(hs, errs):.2f} |")


if __name__ == "__main__":
    _table()


def test_compiled_linear_ghosts_equal_numpys():
    """The compiled ring of linear ghosts (the curvature kernels') is numpy's ``_pad_linear``, bitwise, corners
    included, on contiguous arrays and on a block's view."""
    from fem_cell.levelset.geometry import _pad_linear, _pad_linear_compiled

    rng = np.random.default_rng(2)
    for shape in [(2, 2), (3, 5), (17, 9), (40, 41)]:
        a = rng.normal(size=shape)
        assert np.array_equal(_pad_linear_compiled(a), _pad_linear(a)), shape
    view = rng.normal(size=(30, 30))[3:20, 5:27]
    assert np.array_equal(_pad_linear_compiled(view), _pad_linear(view))
