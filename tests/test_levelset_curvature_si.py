"""Curve-shortening flow V = -C2 kappa of a circle, R(t) = sqrt(R0^2 - 2 C2 t): the explicit normal-motion
scheme (second order, dt ~ h^2) and the semi-implicit splitting (first order in time, dt ~ h).

``python tests/test_levelset_curvature_si.py`` prints the tables of ``docs/levelset.md``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import fem_cell  # noqa: F401
from conftest import table_bound
from fem_cell.levelset import (
    Grid,
    SemiImplicitCurvature,
    advect_normal,
    area_subcell,
    curvature,
    reinitialize,
    zero_contours,
)
from fem_cell.levelset.exact import circle_distance

R0, C2, T = 0.5, 1.0, 0.08
R_EXACT = math.sqrt(R0**2 - 2 * C2 * T)
C0 = (0.013, -0.007)
HS = [0.1, 0.05, 0.025, 0.0125]
#: Explicit step, in units of h^2 / C2 (measured: stable at 0.8, unstable at 1.0 -- see _table()).
EXPLICIT_C = 0.2


def observed_rate(hs, errs) -> float:
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def grid(h):
    g = Grid.from_extent((-0.7, 0.7, -0.7, 0.7), h)
    X, Y = g.mesh()
    return g, circle_distance(X, Y, C0, R0)


def errors(psi, g):
    R = math.sqrt(area_subcell(psi, g) / math.pi)
    p = zero_contours(psi, g)[0]
    return abs(R - R_EXACT), float(np.max(np.abs(np.hypot(p[:, 0] - C0[0], p[:, 1] - C0[1]) - R_EXACT)))


def run_explicit(h, c=EXPLICIT_C, t_end=T):
    g, psi = grid(h)
    n = math.ceil(t_end / (c * h * h / C2))
    dt = t_end / n
    for _ in range(n):
        psi = advect_normal(psi, -C2 * curvature(psi, g, clip=True), h, dt, "eno2")
    return psi, g


def run_si(h, dt, band=20, stages=2, scheme="heun", reinit=True):
    """Semi-implicit steps, reinitialised after each (a distance function: the case of the solvers)."""
    g, psi = grid(h)
    n = round(T / dt)
    stepper = SemiImplicitCurvature(g, T / n, C2, stages=stages, scheme=scheme, order=2, transport="eno2")
    for _ in range(n):
        psi = stepper.step(psi)
        if reinit:
            psi = reinitialize(psi, g, band=band)
    return psi, g


@pytest.fixture(scope="module")
def explicit():
    return np.array([errors(*run_explicit(h)) for h in HS])


@pytest.mark.parametrize("k, name", [(0, "radius"), (1, "contour max")])
def test_explicit_curve_shortening_second_order(explicit, k, name):
    errs = explicit[:, k]
    rate = observed_rate(HS, errs)
    assert rate >= 2.0 - 0.2, f"explicit curve shortening {name}: observed rate {rate:.2f}; errors {errs}"
    hs, col = TABLES[f"explicit {name}"]
    finest = table_bound(hs, col, HS[-1])  # the fitted model of the measured five-level table
    assert errs[-1] < finest, f"explicit {name}: finest error {errs[-1]:.2e} >= {finest:.2e} (rate {rate:.2f})"


DTS = [0.004, 0.002, 0.001, 0.0005]
DT_REF = 0.000125
#: The semi-implicit steps of the table against the exact radius at h = 0.0125.
SI_DTS = (0.016, 0.008, *DTS)

#: The measured tables of docs/levelset.md ("Curve shortening"), made by ``python tests/test_levelset_curvature_si.py``
#: (its ``_table``): levels and errors. The tests bound their finest level by ``conftest.table_bound`` of these.
TABLES = {
    "explicit radius": ((*HS, 0.00625), (1.33e-02, 2.83e-03, 4.71e-04, 1.56e-04, 3.65e-05)),
    "explicit contour max": ((*HS, 0.00625), (1.21e-02, 2.80e-03, 4.59e-04, 1.51e-04, 3.47e-05)),
    # temporal self-convergence at h = 0.025 against dt = DT_REF: "heun" reinitialised, "corrected" not
    "heun temporal": (DTS, (6.11e-03, 3.13e-03, 1.38e-03, 5.34e-04)),
    "corrected temporal": (DTS, (3.96e-04, 8.60e-05, 1.81e-05, 3.69e-06)),
    # against the exact circle at h = 0.0125, reinitialised after every step
    "heun radius": (SI_DTS, (1.01e-02, 4.85e-03, 3.83e-03, 3.28e-03, 1.79e-03, 9.24e-04)),
    "heun contour max": (SI_DTS, (1.06e-02, 5.38e-03, 3.97e-03, 3.32e-03, 1.80e-03, 9.32e-04)),
    "corrected radius": (SI_DTS, (2.00e-02, 1.20e-02, 4.50e-03, 6.00e-05, 1.30e-04, 1.75e-05)),
}


def test_semi_implicit_first_order_in_time():
    """Temporal self-convergence at h = 0.025 against dt = 1.25e-4 (removes the spatial error), and the error
    against the exact radius at h = 0.0125."""
    ref = errors_signed(*run_si(0.025, DT_REF))
    errs = [abs(errors_signed(*run_si(0.025, dt)) - ref) for dt in DTS]
    rate = observed_rate(DTS, errs)
    assert rate >= 1.0 - 0.2, f"semi-implicit: temporal rate {rate:.2f}; errors {errs}"
    bound = table_bound(*TABLES["heun temporal"], DTS[-1])
    assert errs[-1] < bound, f"semi-implicit: temporal error {errs[-1]:.2e} >= {bound:.2e} at dt = {DTS[-1]}"
    # against the exact solution: the fitted model of the measured dt table at h = 0.0125
    e, bound = errors(*run_si(0.0125, 0.001))[0], table_bound(*TABLES["heun radius"], 0.001)
    assert e < bound, f"semi-implicit: radius error {e:.2e} >= {bound:.2e} at h = 0.0125, dt = 0.001"


def errors_signed(psi, g):
    return math.sqrt(area_subcell(psi, g) / math.pi) - R_EXACT


def test_corrected_scheme_second_order_in_time():
    """scheme="corrected" preconditions only the correction to the predictor: second order in time (temporal
    self-convergence at h = 0.025, no reinitialisation; measured 2.25), smaller errors than "heun" with it."""
    ref = errors_signed(*run_si(0.025, DT_REF, scheme="corrected", reinit=False))
    errs = [abs(errors_signed(*run_si(0.025, dt, scheme="corrected", reinit=False)) - ref) for dt in DTS]
    rate = observed_rate(DTS, errs)
    assert rate >= 2.0 - 0.2, f"corrected: temporal rate {rate:.2f}; errors {errs}"
    bound = table_bound(*TABLES["corrected temporal"], DTS[-1])
    assert errs[-1] < bound, f"corrected: temporal error {errs[-1]:.2e} >= {bound:.2e} at dt = {DTS[-1]}"
    # with reinitialisation after every step, against the exact radius: the fitted model of the measured dt
    # table at h = 0.0125 (its errors change sign between dt = 4e-3 and 2e-3, where the spatial and the
    # temporal error cancel, so the model's scatter, not its slope, sets this bound)
    e, bound = errors(*run_si(0.0125, 0.001, scheme="corrected"))[0], table_bound(*TABLES["corrected radius"], 0.001)
    assert e < bound, f"corrected: radius error {e:.2e} >= {bound:.2e} at h = 0.0125, dt = 0.001"


def test_semi_implicit_allows_advective_steps():
    """dt = 1.3 h, 100x the measured explicit limit ~0.8 h^2/C2 at h = 0.0125: stable, error ~ dt."""
    h, dt = 0.0125, 0.016
    psi, g = run_si(h, dt)
    e_rad, e_cont = errors(psi, g)
    # the first-order splitting error at this large step: the fitted model of the measured dt tables
    b_rad, b_cont = table_bound(*TABLES["heun radius"], dt), table_bound(*TABLES["heun contour max"], dt)
    assert e_rad < b_rad and e_cont < b_cont, f"dt = {dt}: radius error {e_rad:.2e} (bound {b_rad:.2e}), " \
                                              f"contour {e_cont:.2e} (bound {b_cont:.2e})"
    # the explicit scheme at 1.5x its limit blows up within 200 steps
    g, psi = grid(h)
    with np.errstate(all="ignore"):
        for _ in range(200):
            psi = advect_normal(psi, -C2 * curvature(psi, g, clip=True), h, 1.5 * h * h / C2, "eno2")
    assert not np.all(np.abs(psi) < 10.0)


def test_plane_is_a_fixed_point_and_moves_with_constant_speed():
    g = Grid.from_extent((0.0, 1.0, 0.0, 1.0), 0.02)
    X, Y = g.mesh()
    psi = 0.6 * X - 0.8 * Y + 0.1
    dt = 0.0004  # sqrt(dt C2) = one cell
    stepper = SemiImplicitCurvature(g, dt, 1.0, order=2, transport="eno2")
    assert np.max(np.abs(stepper.step(psi) - psi)) < 1e-12
    # with V_rest the constant-extrapolation ghosts of the Godunov term perturb the edge nodes, and the implicit
    # solve spreads that: the 1-D Green's function of I - a L_h (a = dt C2 / h^2) falls by
    # r = 1 + 1/(2a) - sqrt(1/a + 1/(4a^2)) per cell (modes that vary along the edge fall faster), and Heun's two
    # solves compose two of them, ~ (1 + d) r^d at d cells. So beyond d cells from the edge the error is at most
    # the error beyond d0 cells times (1 + d)/(1 + d0) r^(d - d0): from the edge (d0 = 0) to 5 cells, and from 5
    # cells (past the ENO2 stencils that carry the source) to 15 and 20 (r = 0.38 here: 1e-6 and 1e-8)
    err = np.abs(stepper.step(psi, 0.7) - (psi - 0.7 * dt)) / (0.7 * dt)
    a = dt * 1.0 / g.h**2
    r = 1 + 1 / (2 * a) - math.sqrt(1 / a + 1 / (4 * a * a))

    def beyond(d):
        return np.max(err[d:err.shape[0] - d, d:err.shape[1] - d])

    for d0, d in ((0, 5), (5, 15), (5, 20)):
        bound = beyond(d0) * (1 + d) / (1 + d0) * r ** (d - d0)
        assert beyond(d) < bound, f"{d} cells from the edge: {beyond(d):.2e} >= {bound:.2e} (r = {r:.3f})"


@pytest.mark.parametrize("order", [2, 4])
def test_kappa_grad_norm_order_on_a_circle(order):
    """``kappa |grad psi|`` of a signed distance to a circle (R = 0.4, centres at random sub-cell offsets), at
    the nodes within h of it, against ``1 / r``: the observed order is the stencil's. The second-order stencil
    errs low by ``c (kappa h)^2`` on average, c measured 0.16 at these levels: a contour that moves with it has
    too little curvature, which shows in a settled cell's area and speed."""
    from fem_cell.levelset.curvature_si import kappa_grad_norm

    R, ns = 0.4, (20, 30, 40, 60)
    rng = np.random.default_rng(0)
    worst, mean = [], []
    for n in ns:
        h = 1.0 / n
        g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), h)
        X, Y = g.mesh()
        w, m = 0.0, []
        for _ in range(4):
            cx, cy = rng.uniform(0.0, h, 2)
            r = np.hypot(X - cx, Y - cy)
            near = np.abs(r - R) < h
            rel = kappa_grad_norm(r - R, h, order)[near] * r[near] - 1.0
            w, m = max(w, float(np.abs(rel).max())), m + [float(rel.mean())]
        worst.append(w)
        mean.append(float(np.mean(m)))
    rate = -observed_rate(ns, worst)
    assert rate >= order - 0.2, f"order {order}: observed rate {rate:.2f}, errors {worst}"
    if order == 2:
        c = [-e / (h_ / R) ** 2 for e, h_ in zip(mean, (1.0 / n for n in ns))]
        assert np.all((np.array(c) > 0.14) & (np.array(c) < 0.18)), f"mean deficit / (kappa h)^2: {c}"


def test_fourth_order_curvature_keeps_a_plane_and_a_moving_plane():
    """The five-point stencil with its oddly reflected ghosts: a plane's curvature term is 0 to round-off up to
    the grid's edge, so a plane is a fixed point of the semi-implicit step and moves with a constant speed."""
    g = Grid.from_extent((0.0, 1.0, 0.0, 1.0), 0.02)
    X, Y = g.mesh()
    psi = 0.6 * X - 0.8 * Y + 0.1
    stepper = SemiImplicitCurvature(g, 0.0004, 1.0, order=4)
    assert np.max(np.abs(stepper.step(psi) - psi)) < 1e-12
    from fem_cell.levelset.curvature_si import kappa_grad_norm

    assert np.max(np.abs(kappa_grad_norm(psi, g.h, 4))) < 1e-9


def test_bad_input():
    g = Grid.from_extent((0.0, 1.0, 0.0, 1.0), 0.1)
    with pytest.raises(ValueError, match="order must be one of"):
        SemiImplicitCurvature(g, 0.1, 1.0, order=3)
    with pytest.raises(ValueError, match="dt"):
        SemiImplicitCurvature(g, 0.0, 1.0)
    with pytest.raises(ValueError, match="C2"):
        SemiImplicitCurvature(g, 0.1, -1.0)
    with pytest.raises(ValueError, match="stages"):
        SemiImplicitCurvature(g, 0.1, 1.0, stages=3)
    with pytest.raises(ValueError, match="scheme"):
        SemiImplicitCurvature(g, 0.1, 1.0, scheme="bdf2")
    with pytest.raises(ValueError, match="psi"):
        SemiImplicitCurvature(g, 0.1, 1.0).step(np.zeros((4, 4)))


def _table():
    hs = HS + [0.00625]
    ex = np.array([errors(*run_explicit(h)) for h in hs])
    print(f"explicit, dt = {EXPLICIT_C} h^2/C2, h = {hs}")
    for k, name in ((0, "radius"), (1, "contour max")):
        print(f"| {name} | " + " | ".join(f"{e:.2e}" for e in ex[:, k]) + f" | {observed_rate(hs, ex[:, k]):.2f} |")
    for stages, scheme in ((2, "heun"), (2, "corrected"), (1, "heun")):
        errs = np.array([errors(*run_si(0.0125, dt, stages=stages, scheme=scheme)) for dt in SI_DTS])
        print(f"semi-implicit stages={stages} {scheme}, h = 0.0125, dt = {list(SI_DTS)}: radius, contour max errors")
        for k in (0, 1):
            print("| " + " | ".join(f"{e:.2e}" for e in errs[:, k]) + " |")
    for scheme in ("heun", "corrected"):
        for reinit in (False, True):
            ref = errors_signed(*run_si(0.025, DT_REF, scheme=scheme, reinit=reinit))
            errs = [abs(errors_signed(*run_si(0.025, dt, scheme=scheme, reinit=reinit)) - ref) for dt in DTS]
            print(f"temporal self-convergence h = 0.025 {scheme} reinit={reinit}, dt = {DTS}: "
                  + " | ".join(f"{e:.2e}" for e in errs) + f" | rate {observed_rate(DTS, errs):.2f}")
    h = 0.0125
    g0, psi0 = grid(h)
    for c in (0.6, 0.8, 1.0, 1.5):
        psi = psi0.copy()
        with np.errstate(all="ignore"):
            for _ in range(200):
                psi = advect_normal(psi, -C2 * curvature(psi, g0, clip=True), h, c * h * h / C2, "eno2")
        print(f"explicit dt = {c} h^2/C2: max|psi| after 200 steps = {np.nanmax(np.abs(psi)):.3g}")


if __name__ == "__main__":
    _table()


@pytest.mark.parametrize("shape, a", [((181, 91), 3e-3), ((7, 5), 0.1), ((40, 64), 1e-4)])
def test_helmholtz_solver_equals_the_sparse_lu(shape, a):
    """The sine-transform + Thomas solve of (I - a L) u = f against SuperLU of the assembled matrix."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    from fem_cell.levelset.curvature_si import HelmholtzSolver, laplacian_matrix

    g = Grid(0.0, 0.0, 1 / 30, *shape)
    f = np.random.default_rng(3).standard_normal(shape)
    A = (sp.identity(g.nx * g.ny, format="csr") - a * laplacian_matrix(g)).tocsc()
    ref = splu(A).solve(f.ravel()).reshape(shape)
    u = HelmholtzSolver(shape, g.h, a).solve(f)
    # round-off: |u| ~ 1 and the divisor 1 - a (lambda_x + lambda_y) >= 1, so errors stay at eps times a few
    assert np.abs(u - ref).max() < 1e-13
    assert np.abs(A @ u.ravel() - f.ravel()).max() < 1e-12
