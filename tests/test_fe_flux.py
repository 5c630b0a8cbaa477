"""Residual-based boundary flux: layout of the result and its consistency."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fem_cell.fe.actin import solve_steady
from fem_cell.fe.exact import radial_steady
from fem_cell.model import ModelParams
from fem_cell.fe.meshing import mesh_geo, mesh_polygon
from fem_cell.shapes import polygon_area, polygon_perimeter, shape_polygon

from conftest import table_bound
from fe_tables import TABLES

EPS = math.sqrt(np.finfo(float).eps)

#: ``python tests/test_fe_flux.py`` (docs/fe_solver.md): the petal's curved P2 mesh at h, |sum of the flux weights /
#: the boundary spline's length - 1| (the quadratic arcs' length deficit; pre-asymptotic at the petal's tips,
#: local rates 0.7, 1.9, 2.6, 3.1 from h = 0.16 down).
CURVED_LENGTH = ((0.16, 0.08, 0.04, 0.02, 0.01), (8.397e-03, 5.324e-03, 1.396e-03, 2.365e-04, 2.745e-05))


def curved_length_error(h: float) -> float:
    """|sum of the P2 flux weights on the curved petal mesh of size h / the spline's length - 1|."""
    cm = mesh_polygon(shape_polygon("petal", 1000), h, order=2)
    b, _ = solve_steady(cm, ModelParams(), degree=2)
    return abs(b.solver.flux().weights.sum() / cm.resampled.length - 1)


@pytest.mark.parametrize("degree, order", [(1, 1), (2, 1), (2, 2)])
def test_flux_layout(degree, order):
    cm = mesh_polygon(shape_polygon("petal", 1000), 0.08, order=order)
    b, info = solve_steady(cm, ModelParams(), degree=degree)
    assert info.converged
    fl = b.solver.flux()
    k = len(cm.boundary) * degree
    assert fl.points.shape == (k, 2) and fl.normals.shape == (k, 2) and fl.grad_b.shape == (k,)
    assert polygon_area(fl.points) > 0  # counter-clockwise
    assert np.allclose(np.linalg.norm(fl.normals, axis=1), 1.0)
    # outward: the normals point away from the boundary's interior side
    tang = np.roll(fl.points, -1, axis=0) - np.roll(fl.points, 1, axis=0)
    assert np.all(tang[:, 0] * fl.normals[:, 1] - tang[:, 1] * fl.normals[:, 0] < 0)
    assert np.all(np.diff(fl.arclength) > 0)
    # weights integrate 1 over the mesh boundary: the perimeter (exact for the straight polygon)
    if order == 1:
        assert fl.weights.sum() == pytest.approx(polygon_perimeter(cm.boundary), rel=EPS)
    else:  # curved: the quadratic arcs' length, short of the spline's by the fitted model of CURVED_LENGTH
        assert fl.weights.sum() == pytest.approx(cm.resampled.length, rel=table_bound(*CURVED_LENGTH, 0.08))
    # the consistent integral is the weighted sum of the pointwise values
    assert fl.integral == pytest.approx(float(np.dot(fl.weights, fl.dbdn)), rel=EPS)
    assert fl.abs_integral == pytest.approx(fl.integral, rel=EPS)  # b <= b0: d b/d n >= 0
    assert np.all(fl.dbdn > 0)


def test_flux_balances_the_steady_mass(meshes_dir):
    """Steady disk: f b0 integral(d b/d n) ds = gamma integral(b) dx (the mass identity at rest)."""
    p = ModelParams()
    cm = mesh_geo(meshes_dir / "disk.geo", 0.05, order=2)
    b, _ = solve_steady(cm, p, degree=2)
    fl = b.solver.flux()
    assert p.diffusion_factor * p.b0 * fl.integral == pytest.approx(p.gamma * b.solver.mass(), rel=1e-9)


def test_flux_close_to_radial_reference_on_a_coarse_mesh(meshes_dir):
    p = ModelParams()
    ref = radial_steady(0.5, p.b0, p.gamma)
    cm = mesh_geo(meshes_dir / "disk.geo", 0.1, order=2)  # the mesh of the table's levels
    b, _ = solve_steady(cm, p, degree=2)
    # the P2 curved steady-disk table's flux_max column (the same computation at h = 0.1 ... 0.0125), at h = 0.1
    hs, cols = TABLES["steady P2 curved"]
    assert np.abs(b.solver.flux().grad_b / ref.grad_b - 1).max() < table_bound(hs, cols["flux_max"], 0.1)


def test_flux_bad_arguments(meshes_dir):
    from fem_cell.fe.flux import boundary_flux, ordered_boundary_points

    cm = mesh_geo(meshes_dir / "disk.geo", 0.2)
    b, _ = solve_steady(cm, ModelParams())
    s = b.solver
    with pytest.raises(ValueError, match="b0"):
        boundary_flux(s.F_form, s._bmass_form, b, cm, 0.0)
    with pytest.raises(ValueError, match="degree"):
        ordered_boundary_points(cm, 3)


if __name__ == "__main__":
    errs = [curved_length_error(h) for h in CURVED_LENGTH[0]]
    print("| h | " + " | ".join(f"{h:g}" for h in CURVED_LENGTH[0]) + " |")
    print("| abs(weights sum / spline length - 1) | " + " | ".join(f"{e:.3e}" for e in errs) + " |")
    print("| local rate | | " + " | ".join(f"{np.log(a / b) / np.log(2):.2f}" for a, b in zip(errs, errs[1:])) + " |")
