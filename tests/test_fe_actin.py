"""The actin solver: Newton, time schemes, transfer between meshes, convergence to exact solutions.

Rates and error bounds come from the tables of ``docs/fe_solver.md``
(``python -m fem_cell.fe.verify``), copied into :data:`TABLES`: the finest level's
bound is the fitted model of its table at that level (``conftest.table_bound``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fem_cell.fe.actin import ActinSolver, solve_steady
from fem_cell.fe.exact import circle
from fem_cell.fe.verify import STEADY_HS, moving_disk_errors, observed_rate, steady_disk_errors
from fem_cell.model import ModelParams
from fem_cell.fe.meshing import mesh_polygon

from conftest import table_bound
from fe_tables import TABLES

def _bound(table: str, field: str, h: float) -> float:
    hs, cols = TABLES[table]
    return table_bound(hs, cols[field], h)


def _rate(rows, field):
    return observed_rate([r.h for r in rows], [getattr(r, field) for r in rows])


@pytest.fixture(scope="module")
def disk_geo(meshes_dir):
    """meshes/disk.geo: the exact circle the disk tests mesh (at the radius they give)."""
    return meshes_dir / "disk.geo"


@pytest.fixture(scope="module")
def steady_p1(disk_geo):
    return [steady_disk_errors(h, 1, 1, geo=disk_geo) for h in STEADY_HS]


@pytest.fixture(scope="module")
def steady_p2_curved(disk_geo):
    return [steady_disk_errors(h, 2, 2, geo=disk_geo) for h in STEADY_HS]


def test_steady_disk_p1_b_second_order(steady_p1):
    rate = _rate(steady_p1, "b_l2")
    assert rate >= 2 - 0.2, f"observed L2 rate {rate:.2f}: {steady_p1}"
    assert steady_p1[-1].b_l2 < _bound("steady P1", "b_l2", STEADY_HS[-1]), steady_p1[-1]


def test_steady_disk_p1_flux_first_order(steady_p1):
    """Straight-sided meshes: the boundary flux is first order (pointwise), its integral second."""
    for field, expected in (("flux_max", 1), ("flux_rms", 1), ("flux_int", 2)):
        rate = _rate(steady_p1, field)
        assert rate >= expected - 0.2, f"{field}: observed rate {rate:.2f}: {steady_p1}"
        assert getattr(steady_p1[-1], field) < _bound("steady P1", field, STEADY_HS[-1]), f"{field}: {steady_p1[-1]}"


def test_steady_disk_p2_curved(steady_p2_curved):
    """P2 on order-2 meshes: b third order in L2, flux second order."""
    rows = steady_p2_curved
    for field, expected in (("b_l2", 3), ("flux_max", 2), ("flux_rms", 2)):
        rate = _rate(rows, field)
        assert rate >= expected - 0.2, f"{field}: observed rate {rate:.2f}: {rows}"
        assert getattr(rows[-1], field) < _bound("steady P2 curved", field, STEADY_HS[-1]), f"{field}: {rows[-1]}"


def test_moving_disk_p2_curved_bdf2_second_order(disk_geo):
    """Exact shrinking disk, remeshed every step, dt = h/2: second order in b and in the flux."""
    hs = (0.2, 0.1, 0.05, 0.025)
    rows = [moving_disk_errors(h, 2 * 2**i, degree=2, order=2, scheme="bdf2", geo=disk_geo, mesh_motion="remesh")
            for i, h in enumerate(hs)]
    for field in ("b_l2", "flux_max"):
        rate = _rate(rows, field)
        assert rate >= 2 - 0.2, f"{field}: observed rate {rate:.2f}: {rows}"
        assert getattr(rows[-1], field) < _bound("moving P2 curved BDF2", field, hs[-1]), f"{field}: {rows[-1]}"


#: P1 BDF2, dt = h, on the exact shrinking disk (``python -m fem_cell.fe.verify --disks``'s case), the b_l2 and
#: flux-integral errors by transfer rule (``moving_disk_errors(h, 2 * 2**i, scheme="bdf2", transfer=...)``):
#:   h        interpolate           recovered
#:   0.1      1.247e-03  1.223e-01  1.791e-03  1.820e-01
#:   0.05     2.169e-04  1.715e-02  4.904e-04  5.050e-02
#:   0.025    4.020e-05  6.248e-03  1.119e-04  1.142e-02
#:   0.0125   4.693e-05  6.355e-03  2.660e-05  2.751e-03
#: The plain evaluation's O(h^2) error per remesh, h / dt = 1 remeshes per unit h, stalls at 0.0125; the
#: recovered transfer's is O(h^3) inside and the run converges at order 2 (1.87, 2.13, 2.07 in b).
MOVING_P1_BDF2_HS = (0.1, 0.05, 0.025)


def test_moving_disk_p1_bdf2_recovered_transfer_second_order(disk_geo):
    """P1 BDF2, dt = h, the default (recovered) transfer: second order in b and in the flux integral
    (least-squares 2.0 and 2.0 over these levels, the table above)."""
    hs = MOVING_P1_BDF2_HS
    rows = [moving_disk_errors(h, 2 * 2**i, scheme="bdf2", geo=disk_geo, transfer="recovered", mesh_motion="remesh")
            for i, h in enumerate(hs)]
    for field in ("b_l2", "flux_int"):
        rate = _rate(rows, field)
        assert rate >= 2 - 0.2, f"{field}: observed rate {rate:.2f}: {rows}"


@pytest.mark.slow
def test_moving_disk_p1_bdf2_plain_transfer_stalls_where_recovered_converges(disk_geo):
    """One level further (h = 0.0125) the plain P1 evaluation stalls (its per-remesh O(h^2) error, h/dt
    remeshes) while the recovered transfer keeps order 2: the last level's rate in b."""
    hs = MOVING_P1_BDF2_HS + (0.0125,)
    last = {}
    for rule in ("interpolate", "recovered"):
        rows = [moving_disk_errors(h, 2 * 2**i, scheme="bdf2", geo=disk_geo, transfer=rule, mesh_motion="remesh")
                for i, h in enumerate(hs)]
        last[rule] = math.log(rows[-2].b_l2 / rows[-1].b_l2) / math.log(hs[-2] / hs[-1])
    assert last["recovered"] >= 2 - 0.2, last
    assert last["interpolate"] < 1.0, last


def test_moving_disk_p1_bdf1_first_order_preasymptotic(disk_geo):
    """P1 BDF1, dt = h: first order; at these coarse levels the measured rate is 0.77-0.84
    (the per-level rates rise 0.73, 0.84, 0.92 toward 1, docs/fe_solver.md), so 0.7 is asserted here
    and the asymptotic >= 0.8 on finer levels in the slow tier. The table is of the plain transfer, so
    these runs use it."""
    hs = (0.1, 0.05, 0.025, 0.0125)
    rows = [moving_disk_errors(h, 2 * 2**i, geo=disk_geo, transfer="interpolate", mesh_motion="remesh")
            for i, h in enumerate(hs)]
    for field in ("b_l2", "flux_max"):
        rate = _rate(rows, field)
        assert rate >= 0.7, f"{field}: observed rate {rate:.2f}: {rows}"
        assert getattr(rows[-1], field) < _bound("moving P1 BDF1", field, hs[-1]), f"{field}: {rows[-1]}"


@pytest.mark.slow
def test_moving_disk_p1_bdf1_first_order_asymptotic(disk_geo):
    hs = (0.05, 0.025, 0.0125, 0.00625)
    rows = [moving_disk_errors(h, 4 * 2**i, geo=disk_geo, transfer="interpolate", mesh_motion="remesh")
            for i, h in enumerate(hs)]
    for field in ("b_l2", "flux_max"):
        rate = _rate(rows, field)
        assert rate >= 1 - 0.2, f"{field}: observed rate {rate:.2f}: {rows}"
        assert getattr(rows[-1], field) < _bound("moving P1 BDF1", field, hs[-1]), f"{field}: {rows[-1]}"


@pytest.mark.slow
def test_moving_disk_p2_curved_bdf2_fine(disk_geo):
    hs = (0.1, 0.05, 0.025, 0.0125)
    rows = [moving_disk_errors(h, 4 * 2**i, degree=2, order=2, scheme="bdf2", geo=disk_geo, mesh_motion="remesh")
            for i, h in enumerate(hs)]
    for field in ("b_l2", "flux_max"):
        rate = _rate(rows, field)
        assert rate >= 2 - 0.2, f"{field}: observed rate {rate:.2f}: {rows}"


@pytest.fixture(scope="module")
def disk_mesh():
    return mesh_polygon(circle(0.5), 0.1)


def _time_run(scheme, disk_mesh, n, T=0.2):
    """Fixed mesh, b(0) = b0 - a bump, ``n`` steps of ``scheme`` to T: b's dof values at T."""
    p = ModelParams()
    s = ActinSolver(p, 1, scheme)
    s.set_mesh(disk_mesh)
    s.b1.interpolate(lambda x: p.b0 - 5.0 * (0.25 - x[0] ** 2 - x[1] ** 2))
    for _ in range(n):
        info = s.step(T / n)
        assert info.converged, info
        s.advance_levels()
    out = s.b.x.array.copy()
    s.close()
    return out


@pytest.fixture(scope="module")
def time_reference(disk_mesh):
    """The 512-step BDF2 run that both schemes' errors are measured against."""
    return _time_run("bdf2", disk_mesh, 512)


@pytest.mark.parametrize("scheme, expected", [("bdf1", 1), ("bdf2", 2)])
def test_time_order_on_fixed_mesh(scheme, expected, disk_mesh, time_reference):
    steps = [8, 16, 32, 64]
    errs = [np.abs(_time_run(scheme, disk_mesh, n) - time_reference).max() for n in steps]
    rate = observed_rate([1 / n for n in steps], errs)
    assert rate >= expected - 0.2, f"{scheme}: observed rate {rate:.2f}, errors {errs}"


def test_newton_converges_quickly_and_reports(disk_mesh):
    p = ModelParams()
    b, info = solve_steady(disk_mesh, p)
    assert info.converged and info.reason == "converged" and info.iterations <= 4, info
    assert np.all(b.x.array <= p.b0 + 1e-12) and b.x.array.min() > 19.9
    s = ActinSolver(p, 1, max_it=1)
    s.set_mesh(disk_mesh)
    bad = s.solve_steady()
    assert not bad.converged and bad.reason == "max_it"


def test_full_flux_form_is_half_with_half_gamma(disk_mesh):
    """f Laplacian(b^2/2) = gamma b: f = 2 ("full") with gamma equals f = 1 with gamma / 2."""
    b_full, _ = solve_steady(disk_mesh, ModelParams(flux_form="full", gamma=1.0))
    b_half, _ = solve_steady(disk_mesh, ModelParams(flux_form="half", gamma=0.5))
    assert np.abs(b_full.x.array - b_half.x.array).max() < 1e-10
    # the flux is |grad b| (not f b0 |grad b|): the same in both
    assert np.allclose(b_full.solver.flux().grad_b, b_half.solver.flux().grad_b, rtol=1e-8)


def test_advection_term_carries_depletion_to_the_rear(disk_mesh):
    """f div(b grad b) + k b_x - gamma b = 0: in the frame moving with +k the actin flows
    toward -x, so the depleted region (b0 - b) lies behind (x < 0), mirrored for -k."""
    import ufl
    from dolfinx import fem

    from fem_cell.fe import dolfinx_compat as compat

    p = ModelParams()

    def deficit_centroid(k):
        b, info = solve_steady(disk_mesh, p, k=k)
        assert info.converged, info
        x = ufl.SpatialCoordinate(disk_mesh.mesh)
        d = p.b0 - b
        return fem.assemble_scalar(compat.form(d * x[0] * ufl.dx)) / fem.assemble_scalar(compat.form(d * ufl.dx))

    assert abs(deficit_centroid(0.0)) < 2e-3
    cp, cm = deficit_centroid(20.0), deficit_centroid(-20.0)
    # the sign is the point; the size, about 0.0100, varies by 0.4 % between gmsh meshes of the disk (the
    # interior nodes change with the last bits of the boundary points, i.e. with numpy/scipy): half of it
    assert cp < -0.005 and cm > 0.005, (cp, cm)
    assert cp == pytest.approx(-cm, rel=0.05)


def test_transfer_same_mesh_is_exact(disk_mesh):
    p = ModelParams()
    s = ActinSolver(p, 1)
    s.set_mesh(disk_mesh)
    s.b1.interpolate(lambda x: p.b0 - x[0] - 2 * x[1] ** 2)
    s.advance_levels()  # b <- ... b1 is the "old" level
    s.b1.interpolate(lambda x: p.b0 - x[0] - 2 * x[1] ** 2)
    ti = s.set_mesh(mesh_polygon(circle(0.5), 0.1))
    assert ti.outside == 0
    assert abs(ti.mass_change) < 1e-10 * ti.mass_old


@pytest.mark.parametrize("outside", ["b0", "extrapolate"])
def test_transfer_grown_domain_sets_the_outside_rule(disk_mesh, outside):
    """The solver passes its outside rule to the transfer: b0 at the dofs the boundary passed, or the old
    boundary cells' linear polynomials continued there (exact for this linear-in-x b, up to round-off)."""
    p = ModelParams()
    s = ActinSolver(p, 1, outside=outside)
    s.set_mesh(disk_mesh)
    s.b1.interpolate(lambda x: p.b0 - 0.3 * x[0] + 0.1)
    ti = s.set_mesh(mesh_polygon(circle(0.6), 0.1))
    x = s.V.tabulate_dof_coordinates()
    out = np.hypot(x[:, 0], x[:, 1]) > 0.5 + 1e-9
    assert ti.outside >= out.sum() > 0
    want = p.b0 if outside == "b0" else p.b0 - 0.3 * x[out, 0] + 0.1
    assert np.allclose(s.b1.x.array[out], want, rtol=0, atol=1e-11)
    # mass change = about b0 * swept area (b is within 0.1 + 0.3 * 0.6 of b0 in the ring) + the interior change
    assert ti.area_new - ti.area_old == pytest.approx(math.pi * (0.36 - 0.25), rel=0.02)
    assert abs(ti.excess(p.b0)) < 0.02 * p.b0 * (ti.area_new - ti.area_old)


def test_bad_arguments():
    p = ModelParams()
    with pytest.raises(ValueError, match="degree"):
        ActinSolver(p, degree=3)
    with pytest.raises(ValueError, match="scheme"):
        ActinSolver(p, scheme="cn")
    s = ActinSolver(p)
    with pytest.raises(RuntimeError, match="set_mesh"):
        s.step(0.1)
    s.set_mesh(mesh_polygon(circle(0.5), 0.2))
    with pytest.raises(ValueError, match="dt"):
        s.step(-1.0)


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS"):
                return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS")  # pragma: no cover


def test_many_remeshes_do_not_leak():
    """Meshes live on COMM_SELF and PETSc objects are destroyed per mesh: no growth over hundreds of remeshes
    (the whole stepper's soak, ``benchmarks/soak.py``, docs/performance.md: 0.1 MB from step 9000 to 100 000,
    a constant count of live communicators; ``tests/test_soak.py`` runs 5000 in the slow tier)."""
    import gc

    s = ActinSolver(ModelParams(), 1)
    r0 = None
    for i in range(400):
        s.set_mesh(mesh_polygon(circle(0.5 + 1e-4 * (i % 50)), 0.15))
        assert s.step(0.003).converged
        s.advance_levels()
        if i == 100:
            gc.collect()
            r0 = _rss_mb()
    gc.collect()
    assert _rss_mb() - r0 < 5.0
    s.close()


@pytest.mark.parametrize("degree", [1, 2])
def test_forms_on_a_later_mesh_equal_fresh_ones(degree):
    """From the second mesh on, set_mesh re-binds the compiled kernels without UFL (compat.rebind): the residual,
    Jacobian, mass and area on that mesh equal those of a solver that built its forms there from UFL."""
    from fem_cell.fe import dolfinx_compat as compat

    p = ModelParams()
    s = ActinSolver(p, degree)
    s.set_mesh(mesh_polygon(circle(0.5), 0.1))
    assert s.step(0.01).converged
    s.advance_levels()
    m2 = mesh_polygon(circle(0.52) + [0.01, 0.0], 0.1)
    s.set_mesh(m2)  # rebound forms
    fresh = ActinSolver(p, degree)
    fresh.set_mesh(m2)  # forms from UFL on this mesh
    for name in ("b", "b1", "b2"):
        getattr(fresh, name).x.array[:] = getattr(s, name).x.array
    for a, b in ((s, fresh), (fresh, s)):
        a.c_t.value, a.a0.value, a.a1.value, a.a2.value, a.k.value = 100.0, 1.5, -2.0, 0.5, 3.0
    Fs, Ff = compat.create_vector(s.F_form), compat.create_vector(fresh.F_form)
    compat.assemble_vector(Fs, s.F_form)
    compat.assemble_vector(Ff, fresh.F_form)
    assert np.abs(Fs.array - Ff.array).max() < 1e-12 * np.abs(Ff.array).max()
    As, Af = compat.create_matrix(s.J_form), compat.create_matrix(fresh.J_form)
    compat.assemble_matrix(As, s.J_form)
    compat.assemble_matrix(Af, fresh.J_form)
    assert (As - Af).norm() < 1e-12 * Af.norm()
    assert s.area == fresh.area and s.mass() == pytest.approx(fresh.mass(), rel=1e-14)
    assert s._mass(s.b1) == pytest.approx(fresh._mass(fresh.b1), rel=1e-14)


def test_growing_disk_bdf2_needs_the_extrapolated_transfer():
    """The exact disk while it grows (t in [0.05, 0.15], R 0.457 -> 0.538), P2 on straight-sided meshes,
    BDF2, remeshed every step: the boundary passes dofs of the old mesh every step. With their b
    continued from the old boundary cell ("extrapolate") the flux integral converges at order 2 in dt;
    with b = b0 there its error stalls at an O(h) level (measured at h = 0.03, 4/8/16/32 steps:
    1.23e-1, 3.14e-2, 7.5e-3, 1.5e-3 against 3.2e-2, 2.8e-2, 1.6e-2, 1.4e-2)."""
    steps = [4, 8, 16]
    rates = {}
    for rule in ("extrapolate", "b0"):
        errs = [moving_disk_errors(0.05, n, degree=2, order=1, scheme="bdf2", t0=0.05, t1=0.15,
                                   outside=rule, mesh_motion="remesh").flux_int for n in steps]
        rates[rule] = (observed_rate([1 / n for n in steps], errs), errs)
    rate, errs = rates["extrapolate"]
    assert rate >= 2 - 0.2, f"extrapolate: observed rate {rate:.2f}, errors {errs}"
    rate_b0, errs_b0 = rates["b0"]
    assert rate_b0 < 1.0, f"b0: observed rate {rate_b0:.2f}, errors {errs_b0} (expected to stall)"


def test_flux_is_kept_until_the_step_changes(disk_mesh):
    """flux() assembles the boundary flux once per state of b: after a step, the trial's flux, the accepted
    step's (advance_levels) and a fresh assembly before the levels move are the same values; the next step
    assembles again."""
    from fem_cell.fe.flux import boundary_flux

    p = ModelParams()
    s = ActinSolver(p, 1, "bdf2")
    s.set_mesh(disk_mesh)
    s.b1.interpolate(lambda x: p.b0 - 5.0 * (0.25 - x[0] ** 2 - x[1] ** 2))
    for _ in range(3):
        assert s.step(0.01).converged
        trial = s.flux()
        fresh = boundary_flux(s.F_form, s._bmass_form, s.b, s.cell_mesh, p.b0, p.diffusion_factor)
        assert np.array_equal(trial.grad_b, fresh.grad_b) and trial.integral == fresh.integral
        s.advance_levels()
        assert s.flux() is trial
    assert s.step(0.01).converged and s.flux() is not trial
    s.close()
