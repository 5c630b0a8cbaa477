"""The compiled periodic cubic spline (fem_cell.fe.spline) against scipy's and against exact curves."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from fem_cell.fe.spline import PeriodicSpline


def _knots(rng, n):
    x = np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 1.5, n))])
    y = rng.normal(size=(n + 1, 2))
    y[-1] = y[0]
    return x, y


@pytest.mark.parametrize("n", [3, 4, 7, 50, 400])
def test_equals_scipy_cubicspline(n):
    """The same interpolant as ``CubicSpline(bc_type="periodic")``: values and derivatives 0-3 at points
    inside and outside one period, vector and scalar data. The cyclic system is strictly diagonally
    dominant (condition number below 3 for these knot ratios), so the two solves agree to a few ulps of
    the data, scaled by ``1/h^nu`` for the ``nu``-th derivative."""
    rng = np.random.default_rng(n)
    x, y = _knots(rng, n)
    ref, ours = CubicSpline(x, y, bc_type="periodic"), PeriodicSpline.interpolate(x, y)
    s = np.linspace(-2.3 * x[-1], 3.1 * x[-1], 997)
    hmin = np.diff(x).min()
    for nu in range(4):
        scale = np.abs(ref(s, nu)).max() + np.abs(y).max() / hmin**nu
        assert np.abs(ours(s, nu) - ref(s, nu)).max() <= 1e-13 * scale, nu
    assert np.abs(ours.c - ref.c).max() <= 1e-13 * np.abs(ref.c).max()
    # scalar values, and the shapes scipy gives
    ref1, ours1 = CubicSpline(x, y[:, 0], bc_type="periodic"), PeriodicSpline.interpolate(x, y[:, 0])
    assert np.abs(ours1(s) - ref1(s)).max() <= 1e-13 * np.abs(y).max()
    assert ours1(0.3).shape == () and ours(0.3).shape == (2,) and ours(s.reshape(1, -1)).shape == (1, len(s), 2)


def test_derivatives_at_once_equal_the_calls():
    """``derivatives(s, nu_max)`` is the stack of ``spline(s, nu)``, bitwise (vector and scalar values), and
    refuses a fourth derivative."""
    rng = np.random.default_rng(4)
    x, y = _knots(rng, 30)
    s = np.linspace(-1.7 * x[-1], 2.2 * x[-1], 301)
    for sp in (PeriodicSpline.interpolate(x, y), PeriodicSpline.interpolate(x, y[:, 1])):
        d = sp.derivatives(s, 3)
        assert d.shape == (4,) + sp(s).shape
        assert all(np.array_equal(d[nu], sp(s, nu)) for nu in range(4))
        assert np.array_equal(sp.derivatives(s, 1), d[:2])
    with pytest.raises(ValueError, match="nu_max"):
        PeriodicSpline.interpolate(x, y).derivatives(s, 4)


def test_interpolates_and_is_periodic():
    """The knots are reproduced and the spline and its first two derivatives are continuous across the
    period's end."""
    x, y = _knots(np.random.default_rng(0), 20)
    sp = PeriodicSpline.interpolate(x, y)
    assert np.abs(sp(x) - y).max() <= 1e-14 * (1 + np.abs(y).max())
    for nu in range(3):
        lo, hi = sp(np.array([x[0] + 1e-13]), nu), sp(np.array([x[-1] - 1e-13]), nu)
        assert np.abs(lo - hi).max() <= 1e-9 * (1 + np.abs(sp(x, nu)).max()), nu


def test_fourth_order_on_an_ellipse():
    """Interpolating an ellipse at uneven parameter values: the error falls as ``h^4`` (the rate of a
    cubic spline), the first derivative's as ``h^3``."""
    def curve(t, nu=0):
        c = np.column_stack([np.cos(t), 0.6 * np.sin(t)])
        return [c, np.column_stack([-c[:, 1] / 0.6, 0.6 * c[:, 0]])][nu]

    errs = {0: [], 1: []}
    ns = [16, 32, 64, 128]
    for n in ns:
        t = np.linspace(0, 2 * np.pi, n + 1)
        t[1:-1] += 0.2 * (2 * np.pi / n) * np.sin(3 * t[1:-1])  # uneven, smoothly varying spacing
        sp = PeriodicSpline.interpolate(t, curve(t))
        tf = np.linspace(0, 2 * np.pi, 4001)
        for nu in errs:
            errs[nu].append(np.abs(sp(tf, nu) - curve(tf, nu)).max())
    for nu, expected in ((0, 4.0), (1, 3.0)):
        rate = -np.polyfit(np.log(ns), np.log(errs[nu]), 1)[0]
        assert rate >= expected - 0.2, (nu, rate, errs[nu])


def test_refuses_bad_input():
    x, y = _knots(np.random.default_rng(2), 6)
    with pytest.raises(ValueError, match="first and last values"):
        PeriodicSpline.interpolate(x, y + np.arange(len(y))[:, None])
    with pytest.raises(ValueError, match="strictly increasing"):
        PeriodicSpline.interpolate(x[::-1], y)
    with pytest.raises(ValueError, match="at least 4 knots"):
        PeriodicSpline.interpolate(x[:3], np.vstack([y[:2], y[:1]]))
