"""Field step of the traveling domain: the disk at rest against the 1D radial solution, meshers, paper gradient."""

import math
from dataclasses import replace

import numpy as np
import pytest

import fem_cell  # noqa: F401
from conftest import table_bound
from fem_cell.errors import SolverFailure
from fem_cell.fe.exact import radial_steady
from fem_cell.model import ModelParams
from fem_cell.shapes import polygon_area
from fem_cell.traveling.fieldstep import (DiskMap, FieldSolver, arclength_boundary, fe_boundary_flux, fold_angle,
                                          paper_gradient)
from fem_cell.traveling.shooting import solve_shape

PARAMS = ModelParams()
SIZES = [0.08, 0.04, 0.02, 0.01]


def rate(hs, errs) -> float:
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def _disk():
    """The circle of g = 0.2 from the shape step, with the speed set to 0 (the disk at rest)."""
    sh = solve_shape(lambda p: np.full_like(p, 0.2), PARAMS, n=1000)
    return replace(sh, k=0.0)


def _reference(shape):
    return radial_steady(shape.s0 / math.pi, PARAMS.b0, PARAMS.gamma, PARAMS.diffusion_factor)


@pytest.fixture(scope="module")
def disk_shape():
    return _disk()


@pytest.fixture(scope="module")
def disk_reference(disk_shape):
    return _reference(disk_shape)


#: docs/traveling.md ("Field step on a disk at rest"), ``python tests/test_traveling_fieldstep.py``: the relative
#: |grad b| errors at SIZES (rms over the boundary for the consistent flux, max for the paper gradient).
DISK_TABLE = {"P1 consistent": (5.95e-03, 2.03e-03, 7.20e-04, 3.39e-04),
              "P2 curved consistent": (1.98e-03, 5.16e-04, 1.30e-04, 3.19e-05),
              "P1 paper": (1.37e-01, 7.02e-02, 3.47e-02, 1.74e-02)}


def _disk_flux_errors(shape, ref, degree, curved, mesher="mapped"):
    errs = []
    for h in SIZES:
        fs = FieldSolver(PARAMS, h, degree=degree, curved=curved, mesher=mesher)
        res = fs.solve(shape)
        assert res.newton.converged
        phi, g, w = fe_boundary_flux(fs)
        errs.append(float(np.sqrt(np.dot(w, (g / ref.grad_b - 1.0) ** 2) / w.sum())))
        fs.close()
    return errs


def test_disk_at_rest_p1_flux_first_order(disk_shape, disk_reference):
    """P1 on the mapped (straight-sided) disk mesh: the consistent flux converges at first order."""
    errs = _disk_flux_errors(disk_shape, disk_reference, 1, False)
    r = rate(SIZES, errs)
    assert r >= 1.0 - 0.2, f"observed order {r:.2f}, errors {errs}"
    # the finest level against the fitted model of its measured table (order 1.39)
    assert errs[-1] < table_bound(SIZES, DISK_TABLE["P1 consistent"], SIZES[-1]), errs


def test_disk_at_rest_p2_curved_flux_second_order(disk_shape, disk_reference):
    """P2 on the curved mapped mesh: second order (as the FE core's own disk test)."""
    errs = _disk_flux_errors(disk_shape, disk_reference, 2, True)
    r = rate(SIZES, errs)
    assert r >= 2.0 - 0.2, f"observed order {r:.2f}, errors {errs}"
    # the finest level against the fitted model of its measured table (order 1.99)
    assert errs[-1] < table_bound(SIZES, DISK_TABLE["P2 curved consistent"], SIZES[-1]), errs


def test_disk_at_rest_b_matches_radial_profile(disk_shape, disk_reference):
    fs = FieldSolver(PARAMS, 0.02, degree=2, curved=True)
    res = fs.solve(disk_shape)
    x = res.b.function_space.tabulate_dof_coordinates()[:, :2]
    r = np.minimum(np.hypot(x[:, 0], x[:, 1]), disk_reference.R)
    assert np.max(np.abs(res.b.x.array - disk_reference.b(r))) < 1e-6 * PARAMS.b0


def test_paper_gradient_first_order_on_the_disk(disk_shape, disk_reference):
    """(b0 - b(Q_i))/h is a one-sided difference: first order in h (b'' = O(1) at the boundary)."""
    errs = _paper_errors(disk_shape, disk_reference)
    r = rate(SIZES, errs)
    assert r >= 1.0 - 0.2, f"observed order {r:.2f}, errors {errs}"
    # the finest level against the fitted model of its measured table (max relative, order 1.00)
    assert errs[-1] < table_bound(SIZES, DISK_TABLE["P1 paper"], SIZES[-1]), errs


def _paper_errors(shape, ref):
    errs = []
    for h in SIZES:
        fs = FieldSolver(PARAMS, h)
        res = fs.solve(shape)
        phi, g = paper_gradient(res, shape, h, PARAMS.b0)
        assert phi.shape == (len(shape.polygon),) and np.all((phi >= 0) & (phi <= math.pi))
        errs.append(float(np.abs(g / ref.grad_b - 1.0).max()))
    return errs


def test_mapped_and_gmsh_meshers_agree(disk_reference):
    """A non-circular shape, moving: the two meshers give the same flux to discretisation accuracy."""
    sh = solve_shape(lambda p: 0.2 + 0.05 * np.cos(p), PARAMS, n=1000)
    out = {}
    for mesher in ("mapped", "gmsh"):
        fs = FieldSolver(PARAMS, 0.02, degree=2, curved=True, mesher=mesher)
        res = fs.solve(sh)
        assert res.newton.converged
        # the mesh covers the shape: area of the boundary polygon vs the ODE area
        assert polygon_area(res.cell_mesh.boundary) == pytest.approx(sh.area, rel=1e-3)
        phi, g, w = fe_boundary_flux(fs)
        out[mesher] = np.dot(w, g) / w.sum()
    assert out["mapped"] == pytest.approx(out["gmsh"], rel=1e-4)


def test_mapped_mesh_boundary_is_the_shape():
    sh = solve_shape(lambda p: 0.2 + 0.05 * np.cos(p), PARAMS, n=1000)
    disk = DiskMap(64)
    cm = disk.map_to(arclength_boundary(sh, 0.0, segments=64))
    s = np.linspace(0.0, 2 * sh.s0, 65)[:-1]
    assert np.allclose(cm.boundary, cm.resampled.spline(s), atol=1e-9)
    # the rightmost point first, on the x-axis, at the shape's x extent
    assert cm.boundary[0, 1] == pytest.approx(0.0, abs=1e-12)
    assert cm.boundary[0, 0] == pytest.approx(sh.polygon[:, 0].max(), abs=1e-9)


def test_fold_angle():
    phi = np.array([0.0, 1.0, math.pi, -1.0, 2 * math.pi - 1.0, -math.pi])
    assert np.allclose(fold_angle(phi), [0.0, 1.0, math.pi, 1.0, 1.0, math.pi])


def test_bad_arguments():
    with pytest.raises(ValueError, match="mesher"):
        FieldSolver(PARAMS, 0.05, mesher="delaunay")
    with pytest.raises(ValueError, match="mesh_size"):
        FieldSolver(PARAMS, -1.0)
    with pytest.raises(ValueError, match="curved"):
        FieldSolver(PARAMS, 0.05, degree=1, curved=True)


def test_paper_gradient_q_outside_is_reported(disk_shape):
    fs = FieldSolver(PARAMS, 0.05)
    res = fs.solve(disk_shape)
    with pytest.raises(SolverFailure, match="outside"):
        paper_gradient(res, disk_shape, 2.0, PARAMS.b0)  # h larger than the cell


def test_full_flux_form_is_half_form_with_half_speed_and_rate():
    """Laplacian(b^2) + k b_x - gamma b = 0 is Laplacian(b^2/2) + (k/2) b_x - (gamma/2) b = 0: same b."""
    sh = solve_shape(lambda p: 0.2 + 0.05 * np.cos(p), PARAMS, n=1000)
    full = FieldSolver(PARAMS.with_(flux_form="full"), 0.04)
    b_full = full.solve(sh).b.x.array.copy()
    half = FieldSolver(PARAMS.with_(gamma=PARAMS.gamma / 2), 0.04)
    b_half = half.solve(replace(sh, k=sh.k / 2)).b.x.array.copy()
    assert np.max(np.abs(b_full - b_half)) < 1e-9 * PARAMS.b0
    # |grad b| is the same field, so the flux term of V_n is too
    assert np.allclose(fe_boundary_flux(full)[1], fe_boundary_flux(half)[1], rtol=1e-7)


def _table() -> None:
    """Print the disk-at-rest table of docs/traveling.md (the three error columns of the tests above)."""
    shape = _disk()
    ref = _reference(shape)
    cols = [_disk_flux_errors(shape, ref, 1, False), _disk_flux_errors(shape, ref, 2, True), _paper_errors(shape, ref)]
    print("| h | P1 consistent | P2 curved consistent | P1 paper `(b0 - b(Q))/h` |\n|---|---|---|---|")
    for i, h in enumerate(SIZES):
        print(f"| {h:g} | " + " | ".join(f"{c[i]:.2e}" for c in cols) + " |")
    print("| order (least squares) | " + " | ".join(f"{rate(SIZES, c):.2f}" for c in cols) + " |")


if __name__ == "__main__":
    _table()
