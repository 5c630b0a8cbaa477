"""The narrow band (fem_cell.levelset.band): the level-set work on the band's block gives the values of the
same operations on the whole grid inside the band, and leaves psi clamped outside it."""

from __future__ import annotations

import numpy as np
import pytest

import fem_cell  # noqa: F401
from fem_cell.levelset import Grid, advect_normal, contour_set, extend_from_boundary, reinitialize, signed_distance
from fem_cell.levelset.band import NarrowBand, si_margin
from fem_cell.levelset.curvature_si import SemiImplicitCurvature
from fem_cell.shapes import shape_polygon

WIDTH = 20.0


@pytest.fixture(scope="module")
def setup():
    """A peanut on the paper's 6 x 3 grid (h = 1/30), psi clamped at 20 h, a speed on its contour."""
    g = Grid.from_extent((-1.5, 4.5, -1.5, 1.5), 1 / 30)
    lim = WIDTH * g.h
    psi = np.clip(signed_distance(g, shape_polygon("peanut", (0.3, 0.1), 400)), -lim, lim)
    poly = contour_set(psi, g).polygons[0]
    th = np.arctan2(poly[:, 1] - 0.1, poly[:, 0] - 0.3)
    V = 2.0 + np.cos(th) + 0.3 * np.sin(3 * th)
    return g, psi, poly, V, 0.5 * g.h / 3.3


def test_block_is_the_band_and_follows_the_cell(setup):
    g, psi, *_ = setup
    nb = NarrowBand(g, WIDTH)
    blk = nb.block(psi)
    inband = np.abs(psi) < nb.limit
    outside = np.ones(g.shape, dtype=bool)
    outside[blk.slices] = False
    assert not inband[outside].any()
    assert blk.shape[0] < 0.6 * g.nx  # the cell covers a small part of the grid
    moved = np.roll(psi, 30, axis=0)  # one unit to the right
    assert nb.block(moved).i0 == blk.i0 + 30


def test_transport_equals_the_whole_grid_in_the_band(setup):
    g, psi, poly, V, dt = setup
    nb = NarrowBand(g, WIDTH)
    out, blk = nb.advance(psi, poly, V, dt, transport="eno2", curvature_order=2)
    ref = advect_normal(psi, extend_from_boundary(g, psi, poly, V), g.h, dt, "eno2")
    band = np.abs(psi) < nb.limit
    # round-off: the closest boundary vertex of a node on the medial axis is a tie, decided by the query order
    assert np.abs(out - ref)[band].max() < 1e-14
    outside = np.ones(g.shape, dtype=bool)
    outside[blk.slices] = False
    assert np.array_equal(out[outside], psi[outside])  # still clamped


def test_curvature_motion_equals_the_whole_grid_in_the_band(setup):
    g, psi, poly, V, dt = setup
    nb = NarrowBand(g, WIDTH)
    out, blk = nb.advance(psi, poly, V, dt, C2=1.0, transport="eno2", curvature_order=2)
    ref = advect_normal(psi, extend_from_boundary(g, psi, poly, V), g.h, dt, "eno2")
    ref = SemiImplicitCurvature(g, dt, 1.0, order=2).step(ref)
    band = np.abs(psi) < nb.limit
    # the implicit solve is cut si_margin cells beyond the block: 1e-13 relative by construction (measured 5e-15)
    assert np.abs(out - ref)[band].max() < 1e-13
    assert si_margin(dt / g.h**2) > 0 and si_margin(0.0) == 0


def test_reinit_equals_the_whole_grid_in_the_band(setup):
    g, psi, poly, V, dt = setup
    nb = NarrowBand(g, WIDTH)
    lim = nb.limit
    X, Y = g.mesh()
    distorted = nb.clamp(psi * (1.0 + 0.3 * np.sin(3 * X + 1) * np.cos(2 * Y)))
    out = nb.reinit(distorted)
    ref = np.clip(reinitialize(distorted, g.h, band=WIDTH), -lim, lim)
    band = np.abs(distorted) < lim
    # round-off: the area-preserving constant sums over the block instead of the whole grid
    assert np.abs(out - ref)[band].max() < 1e-14
    # beyond the band the whole-grid reinitialisation grows the clamped nodes, and the clamp takes them back
    assert np.abs(out - ref).max() < 1e-14
    outside = np.ones(g.shape, dtype=bool)
    outside[nb.block(distorted).slices] = False
    assert np.all(np.abs(out[outside]) == lim)


def test_bad_input():
    g = Grid.from_extent((0.0, 1.0, 0.0, 1.0), 0.1)
    with pytest.raises(ValueError, match="width"):
        NarrowBand(g, 0.0)
    with pytest.raises(ValueError, match="no node in the band"):
        NarrowBand(g, 2.0).block(np.ones(g.shape))


def test_dilation_is_scipys():
    """The compiled city-block dilation of the extension's band is scipy's binary_dilation (cross, iterated)."""
    from scipy.ndimage import binary_dilation

    from fem_cell.levelset.band import _dilate

    rng = np.random.default_rng(3)
    for k in range(12):
        mask = rng.random((20 + 3 * k, 31)) < 0.02 * (k % 6 + 1)
        for r in (1, 3, 5):
            assert np.array_equal(_dilate(mask, r), binary_dilation(mask, iterations=r)), (k, r)


def test_extension_is_the_closest_point_rule_on_the_widened_band(setup):
    """:meth:`NarrowBand.extend` (one compiled pass over the block's nodes) gives, bitwise, the closest-point
    values of those nodes listed by ``np.nonzero`` (the query array it replaced), 0 elsewhere; the band there
    is scipy's dilation of ``|psi| < width h`` by 3 nodes."""
    from scipy.ndimage import binary_dilation

    from fem_cell.levelset.extension import closest_point_values

    g, psi, poly, V, _ = setup
    nb = NarrowBand(g, WIDTH)
    blk = nb.block(psi)
    got = nb.extend(psi, blk, poly, V)
    mask = binary_dilation(np.abs(psi[blk.slices]) < nb.limit, iterations=3)
    ii, jj = np.nonzero(mask)
    bg = blk.grid(g)
    ref = np.zeros(mask.shape)
    ref[ii, jj] = closest_point_values(np.column_stack([bg.x0 + ii * bg.h, bg.y0 + jj * bg.h]), poly, V)
    assert np.array_equal(got, ref)


def test_band_box_is_the_bounding_box_of_the_band():
    """The compiled bounding box of ``|psi| < limit`` is numpy's (rows and columns with a node in the band),
    on random fields of sparse to dense bands, and (-1, ...) for none."""
    from fem_cell.levelset.band import _band_box

    rng = np.random.default_rng(7)
    for k in range(200):
        psi = rng.normal(size=(5 + k % 40, 3 + 2 * (k % 37))) * (1 + k % 7) * (1 + 20 * (k % 3 == 0))
        inband = np.abs(psi) < 0.3
        rows, cols = np.flatnonzero(inband.any(axis=1)), np.flatnonzero(inband.any(axis=0))
        expected = (rows[0], rows[-1] + 1, cols[0], cols[-1] + 1) if len(rows) else (-1, -1, -1, -1)
        assert _band_box(psi, 0.3) == expected, k
    assert _band_box(np.ones((4, 4)), 0.5) == (-1, -1, -1, -1)


@pytest.mark.parametrize("transport, order", [("eno2", 2), ("weno5", 2), ("weno5", 4)])
def test_rate_is_the_composition_of_its_terms(setup, transport, order):
    """:meth:`NarrowBand.rate` (one compiled call) is ``C2 kappa_grad_norm - V godunov_norm`` and ``-V
    godunov_norm`` composed in numpy, bitwise, for both orders of ``kappa_grad_norm``."""
    from fem_cell.levelset.advect import godunov_norm
    from fem_cell.levelset.curvature_si import kappa_grad_norm

    g, psi, poly, V, _ = setup
    nb = NarrowBand(g, WIDTH)
    blk = nb.block(psi)
    Vb = nb.extend(psi, blk, poly, V)
    sub = psi[blk.slices]
    gn = godunov_norm(sub, Vb, g.h, transport, moving=True)
    assert np.array_equal(nb.rate(psi, blk, Vb, 0.7, transport, order),
                          0.7 * kappa_grad_norm(sub, g.h, order) - Vb * gn)
    assert np.array_equal(nb.rate(psi, blk, Vb, 0.0, transport, order), -Vb * gn)
    with pytest.raises(ValueError, match="transport"):
        nb.rate(psi, blk, Vb, 0.7, "eno3")
    with pytest.raises(ValueError, match="curvature_order"):
        nb.rate(psi, blk, Vb, 0.7, transport, 3)
