"""Zero contours: closed CCW polygons, sub-cell accurate (second order; fourth with the cubic refinement),
components, holes, the grid edge."""

from __future__ import annotations

import math

import numpy as np
import pytest

import fem_cell  # noqa: F401
from fem_cell.levelset import Grid, contour_set, signed_distance, zero_contours
from fem_cell.levelset.contour import polygon_signed_area, refine_contour
from fem_cell.levelset.exact import circle_distance, ellipse_distance
from fem_cell.shapes import shape_polygon

HS = [0.1, 0.05, 0.025, 0.0125]
CENTER = (0.0137, -0.0071)


def observed_rate(hs, errs) -> float:
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def test_circle_contour_closed_ccw_and_second_order():
    errs = []
    for h in HS:
        g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), h)
        X, Y = g.mesh()
        cs = contour_set(ellipse_distance(X, Y, CENTER, 0.4, 0.7), g)
        assert cs.n_components == 1 and cs.n_holes == 0 and not cs.touches_edge
        (p,) = cs.polygons
        assert polygon_signed_area(p) > 0, "outer boundary must be counter-clockwise"
        assert not np.allclose(p[0], p[-1]), "the first vertex must not be repeated"
        assert np.all(np.linalg.norm(np.diff(p, axis=0), axis=1) > 0), "duplicate consecutive vertices"
        errs.append(float(np.max(np.abs(ellipse_distance(p[:, 0], p[:, 1], CENTER, 0.4, 0.7)))))
    rate = observed_rate(HS, errs)
    # linear interpolation along grid edges: error h^2 |psi''| / 8 (measured 1.9-2.0)
    assert rate >= 2.0 - 0.2, f"contour vertex error: observed rate {rate:.2f}; errors {errs}"
    assert errs[-1] < 1e-4, f"finest contour error {errs[-1]:.2e}"


def test_refined_contour_is_fourth_order_and_unbiased():
    """The cubic root along each vertex's grid edge: interpolation error O(h^4 |psi''''|), so order 4 on the
    ellipse (measured 3.9 on a circle over h = 1/10 .. 1/160). Marching squares' linear roots lie inside a
    convex cell (psi is convex along any grid line through it: the chord's root is where psi <= 0); the
    refined vertices' mean signed error is of their O(h^4) size, not the O(h^2) inward bias."""
    errs, bias_lin, bias_cub = [], [], []
    for h in HS:
        g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), h)
        X, Y = g.mesh()
        psi = ellipse_distance(X, Y, CENTER, 0.4, 0.7)
        (p,) = contour_set(psi, g).polygons
        q = refine_contour(p, psi, g)
        assert q.shape == p.shape and polygon_signed_area(q) > 0
        d_lin = ellipse_distance(p[:, 0], p[:, 1], CENTER, 0.4, 0.7)
        d_cub = ellipse_distance(q[:, 0], q[:, 1], CENTER, 0.4, 0.7)
        assert d_lin.max() <= 1e-14, f"h = {h}: a linear root outside the convex cell ({d_lin.max():.2e})"
        errs.append(float(np.abs(d_cub).max()))
        bias_lin.append(float(-d_lin.mean()))
        bias_cub.append(float(abs(d_cub.mean())))
    rate = observed_rate(HS, errs)
    assert rate >= 4.0 - 0.2, f"refined contour vertex error: observed rate {rate:.2f}; errors {errs}"
    assert observed_rate(HS, bias_lin) >= 2.0 - 0.2, bias_lin
    assert all(c < e for c, e in zip(bias_cub, errs)), (bias_cub, errs)


def test_refined_contour_is_exact_for_cubics_along_grid_lines():
    """psi = (x - a)^2 + (y - b)^2 - R^2 is quadratic along every grid line, so the cubic through four nodes is
    psi itself there and the refined vertices lie on the circle to round-off (the linear ones by O(h^2))."""
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), 0.1)
    X, Y = g.mesh()
    R = 0.55
    psi = (X - CENTER[0]) ** 2 + (Y - CENTER[1]) ** 2 - R**2
    (p,) = contour_set(psi, g).polygons
    q = refine_contour(p, psi, g)
    r_lin = np.hypot(p[:, 0] - CENTER[0], p[:, 1] - CENTER[1])
    r_cub = np.hypot(q[:, 0] - CENTER[0], q[:, 1] - CENTER[1])
    assert np.abs(r_lin - R).max() > 1e-3
    assert np.abs(r_cub - R).max() < 1e-13, np.abs(r_cub - R).max()


def test_contour_through_nodes_has_no_duplicates():
    """A square whose sides lie on grid lines: psi = 0 exactly at nodes."""
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), 0.1)
    X, Y = g.mesh()
    psi = np.maximum(np.abs(X), np.abs(Y)) - 0.5
    (p,) = zero_contours(psi, g)
    assert np.all(np.linalg.norm(np.diff(np.vstack([p, p[:1]]), axis=0), axis=1) > 1e-9)
    assert polygon_signed_area(p) == pytest.approx(1.0, rel=1e-12)


def _circle_area_bound(R: float, h: float) -> float:
    """A-priori bound on |area of the marching-squares contour - pi R^2| for a circle's distance function.

    A contour vertex is off the circle by the linear interpolation error of psi along its grid edge, at most
    h^2/8 max psi'' with psi'' <= kappa / (1 - kappa h) within h of it; a chord (<= sqrt(2) h) by its sagitta
    kappa h^2/4. The contour is within H = 3 kappa h^2 / (8 (1 - kappa h)) of the circle, so the areas differ by
    at most perimeter x H.
    """
    kappa = 1.0 / R
    return 2 * math.pi * R * 3 * kappa * h**2 / (8 * (1 - kappa * h))


def test_two_components_and_a_hole():
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), 0.025)
    X, Y = g.mesh()
    two = np.minimum(circle_distance(X, Y, (-0.5, 0.0), 0.3), circle_distance(X, Y, (0.45, 0.05), 0.2))
    cs = contour_set(two, g)
    assert (cs.n_components, cs.n_holes) == (2, 0)
    assert abs(cs.areas[0] - math.pi * 0.09) <= _circle_area_bound(0.3, g.h)  # largest first
    assert abs(cs.areas[1] - math.pi * 0.04) <= _circle_area_bound(0.2, g.h)
    outer = shape_polygon("circle", CENTER, 4000, radius=0.6)
    hole = shape_polygon("circle", CENTER, 4000, radius=0.25)[::-1]
    cs = contour_set(signed_distance(g, [outer, hole]), g)
    assert (cs.n_components, cs.n_holes) == (1, 1)
    assert cs.areas[1] < 0 and polygon_signed_area(cs.polygons[1]) < 0, "a hole is clockwise"
    # the 4000-gons are within 0.6 (2 pi / 4000)^2 / 8 < 1e-6 of their circles
    bound = _circle_area_bound(0.6, g.h) + _circle_area_bound(0.25, g.h)
    assert abs(cs.areas.sum() - math.pi * (0.36 - 0.0625)) <= bound


def test_touching_the_edge():
    g = Grid.from_extent((0.0, 1.0, 0.0, 1.0), 0.05)
    X, Y = g.mesh()
    psi = circle_distance(X, Y, (0.0, 0.5), 0.3)  # cut by the left edge
    with pytest.raises(ValueError, match="grid edge"):
        zero_contours(psi, g, edge="raise")
    cs = contour_set(psi, g)
    assert cs.touches_edge and cs.n_components == 1
    p = cs.polygons[0]
    assert p[:, 0].min() == 0.0  # closed along the edge, clipped onto it
    assert cs.areas[0] == pytest.approx(0.5 * math.pi * 0.09, rel=1e-2)
    with pytest.raises(ValueError, match="edge"):
        contour_set(psi, g, edge="ignore")
    with pytest.raises(ValueError, match="shape"):
        contour_set(psi[:-1], g)


def test_empty():
    g = Grid.from_extent((0.0, 1.0, 0.0, 1.0), 0.1)
    cs = contour_set(np.ones(g.shape), g)
    assert cs.polygons == [] and cs.n_components == 0 and not cs.touches_edge


@pytest.mark.parametrize("seed", range(4))
def test_contours_on_the_inside_box_equal_the_whole_grid(seed):
    """contour_set runs marching squares on the bounding box of psi <= 0 (one node wider): the polygons,
    their order and starting vertices are those of scikit-image on the whole grid, to round-off in the
    vertex coordinates. Random blobs (several components, holes, nodes exactly at 0), away from the edge."""
    from skimage import measure

    from fem_cell.levelset.contour import _clean

    rng = np.random.default_rng(seed)
    g = Grid.from_extent((-1.0, 2.0, -1.0, 1.0), 0.025)
    X, Y = g.mesh()
    psi = np.full(g.shape, 0.3)
    for _ in range(4):
        c = rng.uniform([-0.5, -0.5], [1.5, 0.5])
        psi = np.minimum(psi, np.hypot(X - c[0], Y - c[1]) - rng.uniform(0.05, 0.3))
    psi = np.maximum(psi, 0.08 - np.hypot(X - 0.5, Y))  # a hole, if a blob covers it
    psi[np.abs(psi) < 0.004] = 0.0  # vertices on nodes
    cs = contour_set(psi, g)
    ref = []
    for c in measure.find_contours(psi, 0.0, positive_orientation="low"):
        p = _clean(np.column_stack([g.x0 + c[:, 0] * g.h, g.y0 + c[:, 1] * g.h]), 1e-12 * g.h)
        if len(p) >= 3:
            ref.append(p)
    ref.sort(key=lambda p: -abs(polygon_signed_area(p)))
    assert cs.n_components + cs.n_holes == len(ref) >= 2
    for p, r in zip(cs.polygons, ref):
        assert p.shape == r.shape and np.abs(p - r).max() < 1e-14


def _fields(rng, n):
    """Fields for marching squares: noise (saddles, many small contours, open ones at the border), smooth
    waves and blobs, on boxes of 3 to 60 nodes a side."""
    for k in range(n):
        nx, ny = (int(v) for v in rng.integers(3, 60, 2))
        x, y = np.meshgrid(np.linspace(0, 1, nx), np.linspace(0, 1, ny), indexing="ij")
        kind = k % 3
        if kind == 0:
            yield rng.normal(size=(nx, ny))
        elif kind == 1:
            yield np.sin(rng.uniform(2, 20) * x + 1.0) * np.cos(rng.uniform(2, 20) * y) + rng.uniform(-0.5, 0.5)
        else:
            f = np.full((nx, ny), 1.0)
            for _ in range(3):
                c = rng.uniform(0, 1, 2)
                f = np.minimum(f, np.hypot(x - c[0], y - c[1]) - rng.uniform(0.05, 0.4))
            yield f


def test_compiled_marching_squares_is_scikit_images():
    """The compiled contours (segments and their assembly) are ``skimage.measure.find_contours``' at level 0
    with ``positive_orientation="low"``, bitwise: the same contours in the same order from the same first
    point, open ones at the border included; a node exactly at 0 hands over to find_contours (None)."""
    from skimage import measure

    from fem_cell.levelset.contour import _find_contours

    rng = np.random.default_rng(11)
    compared = n_contours = 0
    for f in _fields(rng, 150):
        got = _find_contours(f)
        ref = measure.find_contours(f, 0.0, positive_orientation="low")
        assert got is not None, "no node is exactly at 0 in these fields"
        assert len(got) == len(ref) and all(np.array_equal(a, b) for a, b in zip(got, ref))
        compared += 1
        n_contours += len(ref)
    assert n_contours > 1000, n_contours
    f = next(_fields(rng, 1))
    f[1, 1] = 0.0
    assert _find_contours(f) is None


@pytest.mark.parametrize("seed", range(3))
def test_contour_set_compiled_equals_its_find_contours_path(seed, monkeypatch):
    """contour_set with the compiled contours gives the polygons, areas and topology of its find_contours
    path, bitwise (blobs with holes away from the grid edge)."""
    import fem_cell.levelset.contour as contour

    rng = np.random.default_rng(seed)
    g = Grid.from_extent((-1.0, 2.0, -1.0, 1.0), 0.025)
    X, Y = g.mesh()
    psi = np.full(g.shape, 0.3)
    for _ in range(5):
        c = rng.uniform([-0.5, -0.5], [1.5, 0.5])
        psi = np.minimum(psi, np.hypot(X - c[0], Y - c[1]) - rng.uniform(0.05, 0.3))
    psi = np.maximum(psi, 0.08 - np.hypot(X - 0.5, Y))
    got = contour_set(psi, g)
    monkeypatch.setattr(contour, "_find_contours", lambda field: None)
    ref = contour_set(psi, g)
    assert len(got.polygons) == len(ref.polygons) >= 2
    assert all(np.array_equal(a, b) for a, b in zip(got.polygons, ref.polygons))
    assert np.array_equal(got.areas, ref.areas) and got[2:] == ref[2:]
