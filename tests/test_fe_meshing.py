"""Remeshing: spline resampling of contours and gmsh meshes built into DOLFINx."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fem_cell.fe import dolfinx_compat as compat
from fem_cell.fe.exact import circle
from fem_cell.fe.verify import observed_rate
from fem_cell.fe.meshing import boundary_moments, mesh_polygon, resample_polygon
from fem_cell.shapes import polygon_area, polygon_perimeter, shape_polygon

EPS = math.sqrt(np.finfo(float).eps)


def test_resample_uniform_ccw_and_on_the_curve():
    # A clockwise input comes back counter-clockwise, with equal spacing.
    poly = circle(0.5, 400)[::-1]
    rb = resample_polygon(poly, 0.05)
    assert polygon_area(rb.points) > 0
    chords = np.linalg.norm(np.diff(np.vstack([rb.points, rb.points[:1]]), axis=0), axis=1)
    assert chords.std() / chords.mean() < 1e-3, chords
    assert len(rb.points) == math.ceil(rb.length / 0.05)
    r = np.hypot(*rb.points.T)
    assert np.abs(r - 0.5).max() < 1e-8
    assert rb.length == pytest.approx(math.pi, rel=1e-8)


def test_resample_spline_converges_at_fourth_order():
    """Midpoints of a resampled coarse polygon of a circle: cubic spline, error O(h^4)."""
    ns = [16, 32, 64, 128]
    errs = []
    for n in ns:
        rb = resample_polygon(circle(1.0, n), 2 * math.pi / n, min_points=n)
        errs.append(np.abs(np.hypot(*rb.midpoints.T) - 1.0).max())
    rate = observed_rate([1 / n for n in ns], errs)
    assert rate >= 4 - 0.2, f"observed rate {rate:.2f}, errors {errs}"
    assert errs[-1] < 1e-7


def test_boundary_moments_of_the_spline_converge_at_fourth_order():
    """Area and centroid of the spline through n vertices of an off-centre ellipse: the spline's O(h^4) error
    (measured 4.2 in area), where the vertices' polygon has the chords' O(h^2) deficit; exact quadrature of
    the spline itself (a polygon's spline still encloses the polygon's area to O(h^4) only)."""
    a, b, c = 0.5, 0.3, (0.3, -0.2)
    ns = [20, 40, 80, 160]
    err_area, err_poly, err_c = [], [], []
    for n in ns:
        th = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
        pts = np.column_stack([c[0] + a * np.cos(th), c[1] + b * np.sin(th)])
        area, xc, yc = boundary_moments(resample_polygon(pts, 0.5 * a * 2 * math.pi / n))
        err_area.append(abs(area / (math.pi * a * b) - 1.0))
        err_poly.append(abs(polygon_area(pts) / (math.pi * a * b) - 1.0))
        err_c.append(math.hypot(xc - c[0], yc - c[1]))
    hs = [1 / n for n in ns]
    rate, rate_poly = observed_rate(hs, err_area), observed_rate(hs, err_poly)
    assert rate >= 4 - 0.2, f"spline area: observed rate {rate:.2f}, errors {err_area}"
    assert rate_poly >= 2 - 0.2 and all(e < p for e, p in zip(err_area, err_poly)), (err_area, err_poly)
    assert max(err_c) < 1e-12  # the symmetric samples: the centroid is exact


def test_resample_drops_repeated_vertices_and_closing_point():
    poly = circle(0.5, 64)
    dup = np.vstack([poly[:10], poly[9:10], poly[10:], poly[:1]])
    a, b = resample_polygon(poly, 0.1), resample_polygon(dup, 0.1)
    assert np.allclose(a.points, b.points, atol=1e-12)


@pytest.mark.parametrize("bad, match", [(np.zeros((2, 2)), "at least 3"), (np.zeros((5, 3)), r"\(N, 2\)"),
                                        (np.full((5, 2), np.nan), "non-finite")])
def test_resample_bad_polygon(bad, match):
    with pytest.raises(ValueError, match=match):
        resample_polygon(bad, 0.1)


def test_resample_bad_size():
    with pytest.raises(ValueError, match="size"):
        resample_polygon(circle(0.5), -1.0)


def _resample_numpy(polygon, size, min_points=12, thin=0.0):
    """resample_polygon as first written, in numpy (the code its compiled passes replaced): the reference for
    their values. Returns the samples, the length and the arc-length spline's coefficients."""
    from fem_cell.fe.spline import PeriodicSpline

    pts = np.asarray(polygon, dtype=float)
    if np.allclose(pts[0], pts[-1]):
        pts = pts[:-1]
    if polygon_area(pts) < 0:
        pts = pts[::-1]
    chord = np.linalg.norm(np.diff(np.vstack([pts, pts[:1]]), axis=0), axis=1)
    pts = pts[chord > 1e-12 * max(chord.max(), 1e-300)]
    if thin > 0 and len(pts) > 6:
        close = np.linalg.norm(pts - np.roll(pts, 1, axis=0), axis=1) < thin
        close[0] = False
        if (~close).sum() >= 6:
            pts = pts[~close]
    chord = np.linalg.norm(np.diff(np.vstack([pts, pts[:1]]), axis=0), axis=1)
    u = np.concatenate([[0.0], np.cumsum(chord)])
    sp_u = PeriodicSpline.interpolate(u, np.vstack([pts, pts[:1]]))
    uf = np.linspace(0.0, u[-1], 8 * len(pts) + 1)
    speed = np.linalg.norm(sp_u(uf, 1), axis=1)
    s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(uf))])
    m = max(min_points, int(math.ceil(s[-1] / size)))
    s_targets = np.linspace(0.0, s[-1], 2 * m + 1)[:-1]
    samples = sp_u(np.interp(s_targets, s, uf))
    spline = PeriodicSpline.interpolate(np.concatenate([s_targets, [s[-1]]]), np.vstack([samples, samples[:1]]))
    return samples, s[-1], spline.c


@pytest.mark.parametrize("seed", range(3))
def test_resample_compiled_passes_equal_the_numpy_form(seed):
    """resample_polygon's compiled vertex clean-up and arc length give the numpy form's samples, length and
    spline, bitwise: random star-shaped polygons either way round, with repeated vertices, close pairs (the
    thinning), a repeated closing point."""
    rng = np.random.default_rng(seed)
    for k in range(40):
        n = int(rng.integers(8, 200))
        th = np.sort(rng.uniform(0, 2 * np.pi, n))
        r = 0.5 * (1 + 0.3 * np.sin(3 * th + rng.uniform(0, 6)))
        p = np.c_[r * np.cos(th), r * np.sin(th)]
        p[2] = p[1]
        p[5] = p[4] + rng.uniform(1e-5, 1e-2, 2)
        if k % 2:
            p = p[::-1]
        if k % 3 == 0:
            p = np.vstack([p, p[:1]])
        size, thin = rng.uniform(0.01, 0.2), [0.0, 0.005, 0.02][k % 3]
        rb = resample_polygon(p, size, thin=thin)
        samples, length, c = _resample_numpy(p, size, thin=thin)
        assert np.array_equal(rb.points, samples[0::2]) and np.array_equal(rb.midpoints, samples[1::2])
        assert rb.length == length and np.array_equal(rb.spline.c, c)


def test_mesh_straight_area_is_polygon_area():
    cm = mesh_polygon(shape_polygon("peanut", 800), 0.05)
    from dolfinx import fem
    import ufl

    from fem_cell.fe import dolfinx_compat as compat

    area = fem.assemble_scalar(compat.form(fem.Constant(cm.mesh, 1.0) * ufl.dx(domain=cm.mesh)))
    assert area == pytest.approx(polygon_area(cm.boundary), rel=EPS)
    assert len(cm.facets) == len(cm.boundary)
    # boundary vertices are mesh nodes
    x = cm.mesh.geometry.x[:, :2]
    d = np.min(np.linalg.norm(x[None, :, :] - cm.boundary[:, None, :], axis=2), axis=1)
    assert d.max() < 1e-12
    # chords are shorter than the arcs they span, by O(h^2 kappa^2) relatively
    assert 0 < cm.resampled.length - polygon_perimeter(cm.boundary) < 0.01 * cm.resampled.length


def _quadratic_arcs_area_error(R: float, n: int) -> float:
    """Area enclosed by n quadratic Lagrange arcs through equally spaced points of a circle (ends and angle
    midpoints) minus pi R^2: the a-priori geometry error of an order-2 mesh of the disk, O(h^4)."""
    th = 2 * math.pi / n
    s, w = np.polynomial.legendre.leggauss(8)
    pts = R * np.array([[math.cos(a), math.sin(a)] for a in (-th / 2, 0.0, th / 2)])
    shape = np.array([s * (s - 1) / 2, 1 - s**2, s * (s + 1) / 2])
    dshape = np.array([s - 0.5, -2 * s, s + 0.5])
    (x, y), (dx, dy) = pts.T @ shape, pts.T @ dshape
    return n * 0.5 * float(np.sum(w * (x * dy - y * dx))) - math.pi * R * R


def test_mesh_curved_area_converges_at_fourth_order():
    """Order-2 boundary nodes on the spline: the area of a disk is O(h^4) accurate, and is the area of
    quadratic arcs through the circle's points, an a-priori value (-3.87e-5, -2.43e-6, -1.62e-7, -1.01e-8 at
    h = 0.2 ... 0.025); what the spline of the 4000-gon and gmsh's node placement add is asserted below 2 %."""
    from dolfinx import fem
    import ufl

    from fem_cell.fe import dolfinx_compat as compat

    hs = [0.2, 0.1, 0.05, 0.025]
    errs, expected = [], []
    for h in hs:
        cm = mesh_polygon(circle(0.5), h, order=2)
        a = fem.assemble_scalar(compat.form(fem.Constant(cm.mesh, 1.0) * ufl.dx(domain=cm.mesh)))
        errs.append(a - math.pi * 0.25)
        expected.append(_quadratic_arcs_area_error(0.5, math.ceil(math.pi / h)))
    rate = observed_rate(hs, np.abs(errs))
    assert rate >= 4 - 0.2, f"observed rate {rate:.2f}, errors {errs}"
    np.testing.assert_allclose(errs, expected, rtol=0.02)


def test_mesh_size_and_quality():
    """A mesh that meets its size target s is a unit mesh in the metric of s: its edges have lengths in
    [s / sqrt(2), sqrt(2) s] (the definition used by metric-based meshers, gmsh's among them), so their
    median is there whatever the gmsh version."""
    s = 0.05
    cm = mesh_polygon(circle(0.5), s)
    x = cm.mesh.geometry.x[:, :2]
    cells = compat.geometry_dofmap(cm.mesh)
    e = [np.linalg.norm(x[cells[:, i]] - x[cells[:, (i + 1) % 3]], axis=1) for i in range(3)]
    edges = np.concatenate(e)
    assert s / math.sqrt(2) <= np.median(edges) <= math.sqrt(2) * s, np.median(edges)
    # minimum angle by the law of cosines
    a, b, c = e
    ang = np.arccos(np.clip((b**2 + c**2 - a**2) / (2 * b * c), -1, 1))
    assert np.degrees(ang).min() > 20


def test_mesh_bad_order():
    with pytest.raises(ValueError, match="order"):
        mesh_polygon(circle(0.5), 0.1, order=3)


def test_many_remeshes_do_not_grow():
    """gmsh models are removed after use; the model list stays empty."""
    import gmsh

    for i in range(20):
        mesh_polygon(circle(0.5 + 0.001 * i), 0.1)
    assert len(gmsh.model.list()) <= 1  # only gmsh's default model
