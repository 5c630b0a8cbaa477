"""The level-set stages of the FE step (``fem_cell.fe.motion``): the reinitialisation keeps the area of the
contour the mesh is built on."""

from __future__ import annotations

import numpy as np
import pytest

import fem_cell  # noqa: F401
from fem_cell.fe.motion import REINIT_BAND, LevelSetMotion, cubic_contour_area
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
    plain = motion.reinit(psi, h, area="subcell")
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
    inner = np.abs(plain) < REINIT_BAND * h * (1 - 1e-3)
    assert np.ptp((kept - plain)[inner]) < 1e-14  # a constant shift in the band


def test_contour_reinit_leaves_the_clamp_outside_the_band():
    """The contour-area shift moves the band's nodes only: the clamped plateaus stay at +-REINIT_BAND h, so
    the band (``|psi| < REINIT_BAND h``, where the extension and the Godunov rate run) is the same set of
    nodes before and after it, away from the band's edge; a shifted plateau would put the whole outside of
    the cell into the band."""
    h = 0.05
    g = Grid.from_extent((-2.0, 2.0, -2.0, 2.0), h)
    X, Y = g.mesh()
    limit = REINIT_BAND * h
    psi = np.clip(0.4 * ((X / 0.45) ** 2 + (Y / 0.7) ** 2 - 1.0), -limit, limit)  # as the stepper keeps it
    motion = LevelSetMotion(ModelParams(), semi_implicit=True)
    plain = motion.reinit(psi, h, area="subcell")
    kept = motion.reinit(psi, h, area="contour")
    clamp = np.abs(plain) >= limit
    assert clamp.sum() > 0.3 * clamp.size  # the window's corners lie beyond the band
    c = (kept - plain)[np.abs(plain) < 0.5 * limit]
    assert abs(c.mean()) > 1e-6 * h and np.ptp(c) < 1e-14  # the shift happened, and is a constant
    assert np.array_equal(kept[clamp], plain[clamp])
    assert np.abs(kept).max() <= limit
    band_before, band_after = np.abs(plain) < limit, np.abs(kept) < limit
    edge = np.abs(np.abs(plain) - limit) <= abs(c.mean())
    assert np.array_equal(band_before[~edge], band_after[~edge])


@pytest.mark.parametrize("semi_implicit", [True, False])
def test_heun_stages_on_the_block_equal_the_whole_grid_in_the_band(semi_implicit):
    """Predictor and corrector run on the band's block (the implicit solve on the block widened by si_margin):
    inside the band they are the whole grid's Heun stages, ``psi* = psi + S^-1 dt E(psi)`` and
    ``psi* + S^-1 (psi + dt (E(psi) + E(psi*)) / 2 - psi*)``, to round-off; outside their blocks psi is left
    clamped. The speed: the closest-point extension of a speed that varies along a peanut's contour."""
    from fem_cell.levelset import contour_set, signed_distance
    from fem_cell.levelset.band import NarrowBand
    from fem_cell.levelset.curvature_si import SemiImplicitCurvature
    from fem_cell.fe.motion import REINIT_BAND
    from fem_cell.shapes import shape_polygon

    g = Grid.from_extent((-1.5, 4.5, -1.5, 1.5), 1 / 30)
    lim = REINIT_BAND * g.h
    psi = np.clip(signed_distance(g, shape_polygon("peanut", (0.3, 0.1), 400)), -lim, lim)
    dt = 0.5 * g.h / 3.3
    motion = LevelSetMotion(ModelParams(C2=1.0), semi_implicit=semi_implicit, transport="weno5")

    def speed(p):
        poly = contour_set(p, g).polygons[0]
        th = np.arctan2(poly[:, 1] - 0.1, poly[:, 0] - 0.3)
        return poly, 2.0 + np.cos(th) + 0.3 * np.sin(3 * th)

    Vg = motion.extend(g, psi, *speed(psi))
    pred = motion.predict(g, psi, Vg, dt)
    Vs = motion.extend(g, pred.psi, *speed(pred.psi))
    out = motion.correct(g, psi, pred, Vs)

    # the whole-grid stages, with the same extended speeds and curvature stencil
    si = SemiImplicitCurvature(g, dt, 1.0, order=motion.curvature_order)
    if semi_implicit:
        rate0 = si.explicit_rhs(psi, Vg, "weno5")
        star = psi + si.solve(dt * rate0)
        rate1 = si.explicit_rhs(pred.psi, Vs, "weno5")
        ref = pred.psi + si.solve(psi + 0.5 * dt * (rate0 + rate1) - pred.psi)
    else:
        from fem_cell.levelset.advect import normal_rhs

        rate0 = normal_rhs(psi, Vg, g.h, "weno5")
        star = psi + dt * rate0
        ref = psi + 0.5 * dt * (rate0 + normal_rhs(pred.psi, Vs, g.h, "weno5"))
    band = np.abs(psi) < lim
    # round-off: the solve is cut si_margin cells beyond the block (1e-13 relative by construction)
    assert np.abs(pred.psi - star)[band].max() < 1e-13
    assert np.abs(out - ref)[band].max() < 1e-13
    assert np.abs(pred.rate - rate0).max() < 1e-12
    nb = NarrowBand(g, REINIT_BAND)
    outside = np.ones(g.shape, dtype=bool)
    outside[nb.implicit_block(pred.block.union(nb.block(pred.psi)), dt, motion.C2).slices] = False
    assert np.all(np.abs(out[outside]) == lim)
    assert outside.any() or semi_implicit  # (the implicit block: the whole grid at this dt)
