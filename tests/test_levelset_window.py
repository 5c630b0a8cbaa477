"""The moving window: whole-cell shifts keep node values exactly; new nodes extend psi linearly; a long
translation on a small window matches the exact motion."""

from __future__ import annotations

import math

import numpy as np
import pytest

import fem_cell  # noqa: F401
from fem_cell.levelset import (
    Grid,
    advect_eno2,
    area_subcell,
    centroid_area,
    cfl_dt,
    contour_set,
    recenter,
    reinitialize,
    shift_array,
    signed_distance,
)
from fem_cell.levelset.exact import circle_distance
from fem_cell.shapes import shape_polygon

from conftest import table_bound


def test_shift_keeps_values_and_extrapolates_planes():
    g = Grid.from_extent((0.0, 2.0, 0.0, 1.0), 0.1)
    X, Y = g.mesh()
    plane = 0.3 * X - 0.7 * Y + 0.2
    g2, (moved,), (di, dj) = recenter(g, plane, (1.62, 0.33), fill="linear")
    assert (di, dj) == (6, -2) and g2.x0 == pytest.approx(0.6) and g2.y0 == pytest.approx(-0.2)
    X2, Y2 = g2.mesh()
    assert np.max(np.abs(moved - (0.3 * X2 - 0.7 * Y2 + 0.2))) < 1e-13  # "linear" fill is exact for a plane
    assert np.array_equal(shift_array(plane, 3, 0, "edge")[-1], plane[-1])
    assert np.all(shift_array(plane, 0, -2, 7.0)[:, :2] == 7.0)


def test_node_values_near_the_cell_unchanged():
    g = Grid.from_extent((-1.5, 1.5, -1.0, 1.0), 0.05)
    poly = shape_polygon("ellipse", (0.3, -0.1), 2000)
    psi = signed_distance(g, poly)
    b = np.full(g.shape, 20.0)
    g2, (p2, b2), (di, dj) = recenter(g, psi, b, centroid=(0.3, -0.1))
    assert (di, dj) == (6, -2)
    exact = signed_distance(g2, poly)
    old = (slice(0, g.nx - di), slice(-dj, None))  # the nodes that were on the old grid keep their values
    assert np.max(np.abs(p2 - exact)[old]) < 1e-14
    # the entering nodes get the distance to the marching-squares contour, which differs from the exact
    # distance by at most the contour's distance to the curve: a contour vertex is off by the linear
    # interpolation error of psi along its grid edge, h^2/8 max psi'' (psi'' <= kappa / (1 - kappa h) within h
    # of the curve), a chord (<= sqrt(2) h) by its sagitta kappa h^2/4; kappa_max = b/a^2 for this ellipse
    # (a = 0.4, b = 0.7). Measured 1.5e-3 against the bound 5.3e-3.
    kappa = 0.7 / 0.4**2
    bound = 3 / 8 * kappa * g.h**2 / (1 - kappa * g.h)
    assert np.max(np.abs(p2 - exact)) < bound, (np.max(np.abs(p2 - exact)), bound)
    assert np.all(b2 == 20.0)


def test_no_shift_below_threshold():
    g = Grid.from_extent((0.0, 1.0, 0.0, 1.0), 0.1)
    a = np.zeros(g.shape)
    g2, (a2,), s = recenter(g, a, (0.54, 0.46))
    assert s == (0, 0) and g2 == g and a2 is a


def translate(g, R, U, T, follow):
    X, Y = g.mesh()
    psi = circle_distance(X, Y, (0.0, 0.0), R)
    n = math.ceil(T / cfl_dt(g.h, 1.0))
    dt = T / n
    for k in range(n):
        psi = advect_eno2(psi, U[0], U[1], g.h, dt)
        if (k + 1) % 10 == 0:
            psi = reinitialize(psi, g, band=8)
            if follow:
                g, (psi,), _ = recenter(g, psi, centroid_area(psi, g))
    return g, psi


def test_long_translation_on_a_small_window():
    """A circle travels 6 units (three window widths) at U = (1, 0.25); the window follows it and gives the
    same answer as a fixed grid large enough for the whole path."""
    h, R, U, T = 0.05, 0.4, (1.0, 0.25), 6.0
    g, psi = translate(Grid.from_extent((-1.0, 1.0, -1.0, 1.0), h), R, U, T, follow=True)
    gb, psib = translate(Grid.from_extent((-1.0, 7.0, -1.0, 2.5), h), R, U, T, follow=False)
    assert g.x0 > 4.0  # the window moved
    c, cb = np.array(centroid_area(psi, g)), np.array(centroid_area(psib, gb))
    assert np.linalg.norm(c - cb) < 1e-4, f"window vs fixed grid: centroids differ by {np.linalg.norm(c - cb):.2e}"
    assert abs(area_subcell(psi, g) - area_subcell(psib, gb)) < 1e-4
    assert contour_set(psi, g).n_components == 1
    # the scheme's own error after 240 steps and 24 reinitialisations at R/h = 8: the fitted model of the same
    # run's measured table over h (:data:`TRANSLATION`)
    err, bound = np.linalg.norm(c - np.array(U) * T), table_bound(*TRANSLATION, h)
    assert err < bound, (err, bound)


#: docs/levelset.md ("Moving window"), ``python tests/test_levelset_window.py``: the distance of the following
#: window's area centroid from the exact U T after the translation of the test above, against h.
TRANSLATION = ((0.1, 0.08, 0.05, 0.04, 0.025), (3.299e-02, 2.724e-02, 9.480e-03, 6.599e-03, 2.478e-03))


def test_bad_input():
    g = Grid.from_extent((0.0, 1.0, 0.0, 1.0), 0.1)
    a = np.zeros(g.shape)
    with pytest.raises(ValueError, match="centroid"):
        recenter(g, a, (np.nan, 0.0))
    with pytest.raises(ValueError, match="array 0"):
        recenter(g, a[:-1], (0.5, 0.5))
    with pytest.raises(ValueError, match="fill"):
        recenter(g, a, (0.9, 0.5), fill="cubic")
    with pytest.raises(ValueError, match="fill"):
        shift_array(a, 1, 0, fill="distance")  # needs the grid: only recenter can do it
    with pytest.raises(ValueError, match="centroid"):
        recenter(g)


def _table() -> None:
    """Print the translation table of docs/levelset.md (:data:`TRANSLATION`)."""
    R, U, T = 0.4, (1.0, 0.25), 6.0
    hs, errs = TRANSLATION[0], []
    print("| h | R/h | steps | abs(centroid - U T) |\n|---|---|---|---|")
    for h in hs:
        g, psi = translate(Grid.from_extent((-1.0, 1.0, -1.0, 1.0), h), R, U, T, follow=True)
        errs.append(float(np.linalg.norm(np.array(centroid_area(psi, g)) - np.array(U) * T)))
        print(f"| {h:g} | {R / h:g} | {math.ceil(T / cfl_dt(h, 1.0))} | {errs[-1]:.3e} |")
    print(f"| lsq rate | | | {float(np.polyfit(np.log(hs), np.log(errs), 1)[0]):.2f} |")


if __name__ == "__main__":
    _table()
