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

from conftest import MESHES, table_bound


def _area(cm) -> float:
    return float(fem.assemble_scalar(compat.form(fem.Constant(cm.mesh, 1.0) * ufl.dx(domain=cm.mesh))))


#: The levels of the two convergence tests below.
HS = (0.2, 0.1, 0.05, 0.025)
#: docs/fe_solver.md ("Disk meshes from meshes/disk.geo"), ``python tests/test_meshes_fe.py``: the area error of
#: the curved disk and the largest normal error (degrees) on the ellipse, P1 and P2, at HS.
TABLE = {"disk area": (3.873e-05, 2.429e-06, 1.520e-07, 9.499e-09),
         "normals 1": (1.263e+00, 1.015e-01, 4.790e-03, 3.142e-04),
         "normals 2": (1.014e-01, 4.798e-03, 2.755e-04, 1.926e-05)}


def disk_area_errors(meshes_dir) -> list[float]:
    """|area - pi R^2| of the order-2 disk.geo meshes at HS, checking that every node lies on the circle."""
    errs = []
    for h in HS:
        cm = mesh_geo(meshes_dir / "disk.geo", h, order=2, R=0.5)
        assert np.abs(np.hypot(*cm.boundary.T) - 0.5).max() < 1e-15
        assert np.abs(np.hypot(*cm.boundary_mid.T) - 0.5).max() < 1e-15
        assert len(cm.facets) == len(cm.boundary) and polygon_area(cm.boundary) > 0
        errs.append(abs(_area(cm) - math.pi * 0.25))
    return errs


def ellipse_normal_errors(meshes_dir, order: int) -> list[float]:
    """The largest angle (degrees) between the boundary spline's normals and the ellipse's at HS."""
    a, b = 0.4, 0.7
    errs = []
    for h in HS:
        cm = mesh_geo(meshes_dir / "ellipse.geo", h, order=order)
        pts, n, _ = ordered_boundary_points(cm, order)
        assert np.abs((pts[:, 0] / a) ** 2 + (pts[:, 1] / b) ** 2 - 1).max() < 1e-14
        exact = np.column_stack([pts[:, 0] / a**2, pts[:, 1] / b**2])
        exact /= np.linalg.norm(exact, axis=1)[:, None]
        errs.append(float(np.degrees(np.arccos(np.clip(np.sum(n * exact, axis=1), -1, 1))).max()))
    return errs


def test_disk_nodes_on_the_circle_and_curved_area_fourth_order(meshes_dir):
    """Order 2: vertices and mid-edge nodes on the exact circle; the area of the quadratic cells is O(h^4)."""
    errs = disk_area_errors(meshes_dir)
    rate = observed_rate(HS, errs)
    assert rate >= 4 - 0.2, f"observed rate {rate:.2f}, errors {errs}"
    bound = table_bound(HS, TABLE["disk area"], HS[-1])  # the fitted model of the measured table
    assert errs[-1] < bound, (errs, bound)


def test_parameters_move_and_resize_the_disk(meshes_dir):
    cm = mesh_geo(meshes_dir / "disk.geo", 0.1, R=0.3, xc=1.0, yc=-0.5)
    assert np.abs(np.hypot(cm.boundary[:, 0] - 1.0, cm.boundary[:, 1] + 0.5) - 0.3).max() < 1e-15
    # size is the target triangle size along the boundary: ceil(arc / size) edges on each quarter arc
    assert len(cm.boundary) == 4 * math.ceil(0.5 * math.pi * 0.3 / 0.1)


def test_boundary_normals_follow_gmsh_spacing(meshes_dir):
    """The ellipse's arcs get different spacings: the normals (from the boundary spline at the nodes' own arc
    positions) converge to the exact ones at the spline's O(h^3) or better (:data:`TABLE`: P1 order 4.0, P2
    (vertices and mid-edge nodes) 4.1 over h = 0.2 ... 0.025). At uniform positions they would stay 1-2 degrees
    off. The finest level is bounded by the fitted model of the measured table."""
    for order in (1, 2):
        errs = ellipse_normal_errors(meshes_dir, order)
        rate = observed_rate(HS, errs)
        assert rate >= 3 - 0.2, f"order {order}: observed rate {rate:.2f}, errors {errs}"
        bound = table_bound(HS, TABLE[f"normals {order}"], HS[-1])
        assert errs[-1] < bound, (errs, bound)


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


def _table() -> None:
    """Print the table of docs/fe_solver.md that :data:`TABLE` copies."""
    cols = {"disk area": disk_area_errors(MESHES), **{f"normals {o}": ellipse_normal_errors(MESHES, o) for o in (1, 2)}}
    print("| h | disk.geo P2 area error | ellipse.geo P1 normal error (deg) | P2 normal error (deg) |\n|---|---|---|---|")
    for i, h in enumerate(HS):
        print(f"| {h:g} | " + " | ".join(f"{c[i]:.3e}" for c in cols.values()) + " |")
    print("| lsq rate | " + " | ".join(f"{observed_rate(HS, c):.2f}" for c in cols.values()) + " |")


if __name__ == "__main__":
    _table()
