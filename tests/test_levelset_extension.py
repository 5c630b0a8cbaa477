"""Closest-point extension of boundary values to the grid: exact for values linear along the boundary
polygon and constant along normals; second order when the boundary is the contour of psi."""

from __future__ import annotations

import numpy as np
import pytest

import fem_cell  # noqa: F401
from fem_cell.levelset import Grid, extend_from_boundary, zero_contours
from fem_cell.levelset.exact import circle_distance
from fem_cell.levelset.extension import closest_point_values

from conftest import table_bound

HS = [0.1, 0.05, 0.025, 0.0125]
C0 = (0.0137, -0.0071)


def observed_rate(hs, errs) -> float:
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def f(theta):
    return np.cos(theta) + 0.5 * np.sin(2 * theta)


def test_square_exact():
    """Values linear along each side of a square extend exactly (constant along the side's normal)."""
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    v = np.array([0.0, 1.0, 3.0, 2.0])
    q = np.array([[0.25, -0.3], [1.4, 0.5], [0.5, 1.2], [-0.1, 0.75], [0.5, 0.1]])
    # closest points: (0.25, 0) on side 0-1, (1, 0.5) on 1-2, (0.5, 1) on 2-3, (0, 0.75) on 3-0, (0.5, 0) on 0-1
    exact = [0.25, 2.0, 2.5, 1.5, 0.5]
    assert np.allclose(closest_point_values(q, sq, v), exact, rtol=0, atol=1e-14)


def test_circle_band_second_order():
    errs = []
    for h in HS:
        g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), h)
        X, Y = g.mesh()
        psi = circle_distance(X, Y, C0, 0.5)
        (p,) = zero_contours(psi, g)  # the boundary as the FE solver sees it
        vals = f(np.arctan2(p[:, 1] - C0[1], p[:, 0] - C0[0]))
        V = extend_from_boundary(g, psi, p, vals, band=3)
        band = np.abs(psi) <= 3 * h
        assert np.all(V[~band] == 0.0)
        errs.append(float(np.max(np.abs(V - f(np.arctan2(Y - C0[1], X - C0[0])))[band])))
    rate = observed_rate(HS, errs)
    # measured 2.0: the polygon's vertices are O(h^2) off the circle and the linear interpolation is O(h^2)
    assert rate >= 2.0 - 0.2, f"extension: observed rate {rate:.2f}; errors {errs}"
    # the finest level against the fitted model of the measured table (this test's levels: 7.437e-2, 2.211e-2,
    # 5.795e-3, 1.501e-3 at h = 0.1 ... 0.0125)
    bound = table_bound(HS, (7.437e-2, 2.211e-2, 5.795e-3, 1.501e-3), HS[-1])
    assert errs[-1] < bound, f"extension: finest error {errs[-1]:.2e}, bound {bound:.2e}"


def test_several_polygons_and_whole_grid():
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), 0.05)
    X, Y = g.mesh()
    psi = np.minimum(circle_distance(X, Y, (-0.5, 0), 0.3), circle_distance(X, Y, (0.5, 0), 0.3))
    a, b = zero_contours(psi, g)
    V = extend_from_boundary(g, psi, [a, b], [np.full(len(a), 1.0), np.full(len(b), 2.0)])
    assert np.all(V[X < -0.05] == 1.0 if a[:, 0].mean() < 0 else V[X < -0.05] == 2.0)
    assert set(np.unique(V)) == {1.0, 2.0}


def test_bad_input():
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), 0.1)
    psi = np.ones(g.shape)
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    with pytest.raises(ValueError, match="values"):
        extend_from_boundary(g, psi, sq, np.zeros(3))
    with pytest.raises(ValueError, match="band"):
        extend_from_boundary(g, psi, sq, np.zeros(4), band=-1)
    with pytest.raises(ValueError, match="psi"):
        extend_from_boundary(g, psi[:-1], sq, np.zeros(4))
    with pytest.raises(ValueError, match="non-finite"):
        extend_from_boundary(g, psi, sq, np.array([0, 1, np.nan, 0]))
