"""The level-set stages of the FE step (``fem_cell.fe.motion``): the reinitialisation keeps the area of the
contour the mesh is built on."""

from __future__ import annotations

import numpy as np
import pytest

import fem_cell  # noqa: F401
from fem_cell.fe.motion import LevelSetMotion, cubic_contour_area
from fem_cell.levelset import Grid, area_subcell
from fem_cell.model import ModelParams


@pytest.mark.parametrize("h", [0.05, 0.025])
def test_reinit_keeps_the_area_of_its_contour(h):
    """An ellipse's implicit function, not a distance (|grad psi| from 0.8 to 2.2 on the contour): the band
    reinitialisation keeps the sub-cell area (the linear-root contour's; one Newton step on a constant shift)
    but moves the cubic-root contour's area by O(h^2); with ``area = "contour"`` its constant shift restores
    that area (a Newton and a secant step on the shift): both residuals are far below the O(h^2) change."""
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), h)
    X, Y = g.mesh()
    psi = 0.4 * ((X / 0.45) ** 2 + (Y / 0.7) ** 2 - 1.0)
    motion = LevelSetMotion(ModelParams(), semi_implicit=True)
    a0 = cubic_contour_area(psi, g)[0]
    plain = motion.reinit(psi, h)
    kept = motion.reinit(psi, h, area="contour")
    moved = abs(cubic_contour_area(plain, g)[0] - a0)
    left = abs(cubic_contour_area(kept, g)[0] - a0)
    assert moved > 1e-2 * h**2, moved  # the shape change around the interface moves the cubic contour
    assert abs(area_subcell(plain, g) - area_subcell(psi, g)) < 1e-2 * moved
    assert left < 1e-2 * moved, (left, moved)
    # against the ellipse's own area: the cubic-root spline of psi is its zero set to O(h^4) (measured 7e-7
    # relative at h = 0.05), so the shift keeps the true area and the plain reinitialisation does not
    exact = np.pi * 0.45 * 0.7
    assert abs(a0 - exact) < 1e-2 * moved
    assert abs(cubic_contour_area(kept, g)[0] - exact) < 1e-2 * abs(cubic_contour_area(plain, g)[0] - exact)
    assert np.abs(kept - plain).max() == pytest.approx(np.abs(kept - plain).min())  # a constant shift
