"""Meshes of meshes/*.geo into DOLFINx (fem_cell.fe.meshing.mesh_geo): nodes on gmsh's exact curves."""

from __future__ import annotations

import math

import numpy as np
import pytest
import ufl
from dolfinx import fem

from fem_cell.errors import GeoFileError
from fem_cell.fe import dolfinx_compat as compat
from fem_cell.fe.actin import ActinSolver
from fem_cell.fe.flux import ordered_boundary_points
from fem_cell.fe.meshing import mesh_geo
from fem_cell.fe.verify import observed_rate
from fem_cell.model import ModelParams
from fem_cell.shapes import polygon_area


def _area(cm) -> float:
    return float(fem.assemble_scalar(compat.form(fem.Constant(cm.mesh, 1.0) * ufl.dx(domain=cm.mesh))))


def test_disk_nodes_on_the_circle_and_curved_area_fourth_order(meshes_dir):
    """Order 2: vertices and mid-edge nodes on the exact circle; the area of the quadratic cells is O(h^4)."""
    hs = [0.2, 0.1, 0.05, 0.025]
    errs = []
    for h in hs:
        cm = mesh_geo(meshes_dir / "disk.geo", h, order=2, R=0.5)
        assert np.abs(np.hypot(*cm.boundary.T) - 0.5).max() < 1e-15
        assert np.abs(np.hypot(*cm.boundary_mid.T) - 0.5).max() < 1e-15
        assert len(cm.facets) == len(cm.boundary) and polygon_area(cm.boundary) > 0
        errs.append(abs(_area(cm) - math.pi * 0.25))
    rate = observed_rate(hs, errs)
    assert rate >= 4 - 0.2, f"observed rate {rate:.2f}, errors {errs}"
    assert errs[-1] < 2e-8  # measured 9.5e-9 (the polygon route of test_fe_meshing: 1.01e-8)


def test_parameters_move_and_resize_the_disk(meshes_dir):
    cm = mesh_geo(meshes_dir / "disk.geo", 0.1, R=0.3, xc=1.0, yc=-0.5)
    assert np.abs(np.hypot(cm.boundary[:, 0] - 1.0, cm.boundary[:, 1] + 0.5) - 0.3).max() < 1e-15
    # size is the target triangle size along the boundary: ceil(arc / size) edges on each quarter arc
    assert len(cm.boundary) == 4 * math.ceil(0.5 * math.pi * 0.3 / 0.1)


def test_boundary_normals_follow_gmsh_spacing(meshes_dir):
    """The ellipse's arcs get different spacings: the normals (from the boundary spline at the nodes' own arc
    positions) converge to the exact ones at the spline's O(h^3) or better. Measured (degrees) at h = 0.2 ...
    0.025: P1 1.3, 1.0e-1, 4.8e-3, 3.1e-4; P2 (vertices and mid-edge nodes) 1.0e-1, 4.8e-3, 2.8e-4, 1.9e-5.
    At uniform positions they would stay 1-2 degrees off. Bounds: twice the finest measured."""
    a, b = 0.4, 0.7
    hs = [0.2, 0.1, 0.05, 0.025]
    for order, bound in ((1, 6e-4), (2, 4e-5)):
        errs = []
        for h in hs:
            cm = mesh_geo(meshes_dir / "ellipse.geo", h, order=order)
            pts, n, _ = ordered_boundary_points(cm, order)
            assert np.abs((pts[:, 0] / a) ** 2 + (pts[:, 1] / b) ** 2 - 1).max() < 1e-14
            exact = np.column_stack([pts[:, 0] / a**2, pts[:, 1] / b**2])
            exact /= np.linalg.norm(exact, axis=1)[:, None]
            errs.append(float(np.degrees(np.arccos(np.clip(np.sum(n * exact, axis=1), -1, 1))).max()))
        rate = observed_rate(hs, errs)
        assert rate >= 3 - 0.2, f"order {order}: observed rate {rate:.2f}, errors {errs}"
        assert errs[-1] < bound, errs


def test_flux_on_a_spline_shape_balances(meshes_dir):
    """P2 on the curved petal mesh: the boundary dofs are found at gmsh's (uneven) nodes, and the residual flux
    balances depolymerisation exactly: f b0 integral of db/dn = gamma integral of b (the steady equation)."""
    p = ModelParams()
    cm = mesh_geo(meshes_dir / "petal.geo", 0.05, order=2)
    solver = ActinSolver(p, degree=2)
    solver.set_mesh(cm)
    assert solver.solve_steady().converged
    fl = solver.flux()
    mass = float(fem.assemble_scalar(compat.form(solver.b * ufl.dx(domain=cm.mesh))))
    assert fl.integral * p.diffusion_factor * p.b0 == pytest.approx(p.gamma * mass, rel=1e-8)
    assert len(fl.points) == 2 * len(cm.boundary)
    solver.close()


def test_bad_arguments(meshes_dir, tmp_path):
    with pytest.raises(ValueError, match="order"):
        mesh_geo(meshes_dir / "disk.geo", 0.1, order=3)
    with pytest.raises(ValueError, match="size"):
        mesh_geo(meshes_dir / "disk.geo", 0.0)
    with pytest.raises(GeoFileError, match="unknown parameter 'r'"):
        mesh_geo(meshes_dir / "disk.geo", 0.1, r=1.0)
    with pytest.raises(GeoFileError, match="not found"):
        mesh_geo(meshes_dir / "nothing.geo", 0.1)
    # gmsh's 2D meshers do not return on a self-intersecting boundary: it is refused after the 1D mesh
    bow = tmp_path / "bow.geo"
    bow.write_text("Point(1) = {0, 0, 0}; Point(2) = {1, 1, 0}; Point(3) = {1, 0, 0}; Point(4) = {0, 1, 0};\n"
                   "Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};\n"
                   "Curve Loop(1) = {1 : 4}; Plane Surface(1) = {1};\n")
    with pytest.raises(GeoFileError, match="intersects itself"):
        mesh_geo(bow, 0.1)


def test_many_meshes_do_not_grow(meshes_dir):
    import gmsh

    for i in range(5):
        mesh_geo(meshes_dir / "disk.geo", 0.2, R=0.5 + 0.01 * i)
    assert len(gmsh.model.list()) <= 1
