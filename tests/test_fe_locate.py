"""CellLocator: the same cells and values as DOLFINx's point evaluation, exact for polynomials of the degree."""

from __future__ import annotations

import numpy as np
import pytest
from dolfinx import fem

import fem_cell  # noqa: F401
from fem_cell.fe import dolfinx_compat as compat
from fem_cell.fe.locate import CellLocator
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
    # round-off: a point on an edge shared by two cells may be given either (the function is continuous);
    # DOLFINx 0.9+ also takes a cell that the point lies up to about 1e-10 outside (its collision
    # tolerance), where the P2 interpolant continues with its gradient jump: 3.4e-10 measured on 0.9 and 0.11
    tol = 1e-13 if compat.DOLFINX_VERSION == (0, 5) else 1e-9
    assert np.abs(loc.evaluate(u.x.array, cells[inside], lam[inside]) - ref).max() < tol
    assert np.all(lam[inside] >= -1e-10) and np.allclose(lam[inside].sum(axis=1), 1.0)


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
