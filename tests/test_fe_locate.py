"""CellLocator: the same cells and values as DOLFINx's point evaluation, exact for polynomials of the degree."""

from __future__ import annotations

import numpy as np
import pytest
from dolfinx import fem

import fem_cell  # noqa: F401
from fem_cell.fe import dolfinx_compat as compat
from fem_cell.fe.locate import EPS, CellLocator
from fem_cell.fe.meshing import mesh_geo


@pytest.fixture(scope="module")
def meshes(meshes_dir):
    old = mesh_geo(meshes_dir / "disk.geo", 0.05, smoothing=0)
    # overlaps, sticks out on the right
    new = mesh_geo(meshes_dir / "disk.geo", 0.05, smoothing=0, R=0.51, xc=0.012, yc=-0.004)
    return old, new


@pytest.mark.parametrize("degree", [1, 2])
def test_same_cells_and_values_as_dolfinx(meshes, degree):
    old, new = meshes
    V = compat.function_space(old.mesh, "Lagrange", degree)
    u = fem.Function(V)
    u.interpolate(lambda x: np.sin(3 * x[0]) * np.cos(2 * x[1]) + x[0] ** 2)
    pts = compat.function_space(new.mesh, "Lagrange", degree).tabulate_dof_coordinates()[:, :2]
    ref_cells = compat.locate_cells(old.mesh, compat.bb_tree(old.mesh), pts)
    loc = CellLocator(V)
    cells, lam = loc.locate(pts)
    np.testing.assert_array_equal(cells >= 0, ref_cells >= 0)
    assert (cells < 0).any() and (cells >= 0).any()
    inside = cells >= 0
    ref = compat.eval_function(u, pts[inside], ref_cells[inside])
    assert np.all(lam[inside] >= -EPS) and np.allclose(lam[inside].sum(axis=1), 1.0)
    # DOLFINx's cell and the point's barycentric coordinates in it: DOLFINx 0.9+ also takes a cell that the point
    # lies outside by up to its collision tolerance (squared distance < 1e-12), its polynomial continued there
    a = loc.aff[ref_cells[inside]]
    dx, dy = pts[inside, 0] - a[:, 0], pts[inside, 1] - a[:, 1]
    l1, l2 = a[:, 2] * dx + a[:, 3] * dy, a[:, 4] * dx + a[:, 5] * dy
    lam_ref = np.column_stack([1.0 - l1 - l2, l1, l2])
    x = old.mesh.geometry.x[:, :2]
    tri = x[compat.geometry_dofmap(old.mesh)[ref_cells[inside]]]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    twice_area = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    heights = twice_area[:, None] / np.linalg.norm(np.roll(tri, -1, axis=1) - np.roll(tri, -2, axis=1), axis=2)
    outside = np.maximum(-lam_ref * heights, 0.0).max(axis=1)  # the distance outside DOLFINx's cell
    assert np.all(outside < 1e-6), outside.max()
    # the same polynomial evaluated two ways (basis values at most 1 in size, at most 6 terms, |u| <= 1.3, and the
    # pull-back through each cell's inverse affine map): round-off, a few eps each; 1e-13 is 450 eps
    values = loc.evaluate(u.x.array, ref_cells[inside], lam_ref)
    assert np.abs(values - ref).max() < 1e-13, np.abs(values - ref).max()
    # our own cell: where it is DOLFINx's, the same value to round-off; elsewhere the point lies on the edge the
    # two cells share up to the distance d outside DOLFINx's cell, where the two polynomials agree and differ by
    # at most d times the jump of the interpolant's gradient, < 2 x 5 (|grad u| <= 4.6 on this disk; with the
    # interpolation error of the gradient at h = 0.05, < 5)
    ours = loc.evaluate(u.x.array, cells[inside], lam[inside])
    same = cells[inside] == ref_cells[inside]
    assert np.abs(ours - ref)[same].max() < 1e-13
    assert np.all(np.abs(ours - ref) < 1e-13 + 10 * outside), (np.abs(ours - ref) - 10 * outside).max()


@pytest.mark.parametrize("degree", [1, 2])
def test_exact_for_polynomials_of_the_degree(meshes, degree):
    old, _ = meshes
    V = compat.function_space(old.mesh, "Lagrange", degree)
    f = (lambda x: 0.3 + 2 * x[0] - x[1]) if degree == 1 else (lambda x: 0.3 + 2 * x[0] * x[1] - x[1] ** 2)
    u = fem.Function(V)
    u.interpolate(f)
    rng = np.random.default_rng(0)
    r, t = 0.45 * np.sqrt(rng.random(500)), 2 * np.pi * rng.random(500)
    pts = np.column_stack([r * np.cos(t), r * np.sin(t)])
    loc = CellLocator(V)
    cells, lam = loc.locate(pts)
    assert np.all(cells >= 0)
    assert np.abs(loc.evaluate(u.x.array, cells, lam) - f(pts.T)).max() < 1e-13
    far, _ = loc.locate(np.array([[2.0, 0.0], [0.0, -0.7], [-5.0, 5.0]]))
    assert np.all(far == -1)


def test_curved_mesh_is_refused(meshes_dir):
    cm = mesh_geo(meshes_dir / "disk.geo", 0.1, order=2)
    with pytest.raises(ValueError, match="curved"):
        CellLocator(compat.function_space(cm.mesh, "Lagrange", 2))
