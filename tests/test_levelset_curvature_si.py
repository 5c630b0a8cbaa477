"""Curve-shortening flow V = -C2 kappa of a circle, R(t) = sqrt(R0^2 - 2 C2 t): the explicit normal-motion
scheme (second order, dt ~ h^2) and the semi-implicit splitting (first order in time, dt ~ h).

``python tests/test_levelset_curvature_si.py`` prints the tables of ``docs/levelset.md``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import fem_cell  # noqa: F401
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
        psi = advect_normal(psi, -C2 * curvature(psi, g, clip=True), h, dt)
    return psi, g


def run_si(h, dt, band=20, stages=2, scheme="heun", reinit=True):
    """Semi-implicit steps, reinitialised after each (a distance function: the case of the solvers)."""
    g, psi = grid(h)
    n = round(T / dt)
    stepper = SemiImplicitCurvature(g, T / n, C2, stages=stages, scheme=scheme)
    for _ in range(n):
        psi = stepper.step(psi)
        if reinit:
            psi = reinitialize(psi, g, band=band)
    return psi, g


@pytest.fixture(scope="module")
def explicit():
    return np.array([errors(*run_explicit(h)) for h in HS])


@pytest.mark.parametrize("k, name, finest", [(0, "radius", 2.5e-4), (1, "contour", 2.5e-4)])
def test_explicit_curve_shortening_second_order(explicit, k, name, finest):
    errs = explicit[:, k]
    rate = observed_rate(HS, errs)
    assert rate >= 2.0 - 0.2, f"explicit curve shortening {name}: observed rate {rate:.2f}; errors {errs}"
    assert errs[-1] < finest, f"explicit {name}: finest error {errs[-1]:.2e} (rate {rate:.2f})"


DTS = [0.004, 0.002, 0.001, 0.0005]
DT_REF = 0.000125


def test_semi_implicit_first_order_in_time():
    """Temporal self-convergence at h = 0.025 against dt = 1.25e-4 (removes the spatial error), and the error
    against the exact radius at h = 0.0125."""
    ref = errors_signed(*run_si(0.025, DT_REF))
    errs = [abs(errors_signed(*run_si(0.025, dt)) - ref) for dt in DTS]
    rate = observed_rate(DTS, errs)
    assert rate >= 1.0 - 0.2, f"semi-implicit: temporal rate {rate:.2f}; errors {errs}"
    assert errs[-1] < 1.5e-3, f"semi-implicit: temporal error {errs[-1]:.2e} at dt = {DTS[-1]}"
    # against the exact solution (measured 1.8e-3 at dt = 0.001, h = 0.0125)
    e = errors(*run_si(0.0125, 0.001))[0]
    assert e < 2.5e-3, f"semi-implicit: radius error {e:.2e} at h = 0.0125, dt = 0.001"


def errors_signed(psi, g):
    return math.sqrt(area_subcell(psi, g) / math.pi) - R_EXACT


def test_corrected_scheme_second_order_in_time():
    """scheme="corrected" preconditions only the correction to the predictor: second order in time (temporal
    self-convergence at h = 0.025, no reinitialisation; measured 2.25), smaller errors than "heun" with it."""
    ref = errors_signed(*run_si(0.025, DT_REF, scheme="corrected", reinit=False))
    errs = [abs(errors_signed(*run_si(0.025, dt, scheme="corrected", reinit=False)) - ref) for dt in DTS]
    rate = observed_rate(DTS, errs)
    assert rate >= 2.0 - 0.2, f"corrected: temporal rate {rate:.2f}; errors {errs}"
    assert errs[-1] < 1e-5, f"corrected: temporal error {errs[-1]:.2e} at dt = {DTS[-1]}"
    # with reinitialisation after every step, against the exact radius (measured 1.4e-4 vs 1.8e-3 for "heun")
    e = errors(*run_si(0.0125, 0.001, scheme="corrected"))[0]
    assert e < 3e-4, f"corrected: radius error {e:.2e} at h = 0.0125, dt = 0.001"


def test_semi_implicit_allows_advective_steps():
    """dt = 1.3 h, 100x the measured explicit limit ~0.8 h^2/C2 at h = 0.0125: stable, error ~ dt."""
    h, dt = 0.0125, 0.016
    psi, g = run_si(h, dt)
    e_rad, e_cont = errors(psi, g)
    # measured 1.01e-2 and 1.06e-2 (docs/levelset.md): the first-order splitting error at this large step
    assert e_rad < 1.5e-2 and e_cont < 1.5e-2, f"dt = {dt}: radius error {e_rad:.2e}, contour {e_cont:.2e}"
    # the explicit scheme at 1.5x its limit blows up within 200 steps
    g, psi = grid(h)
    with np.errstate(all="ignore"):
        for _ in range(200):
            psi = advect_normal(psi, -C2 * curvature(psi, g, clip=True), h, 1.5 * h * h / C2)
    assert not np.all(np.abs(psi) < 10.0)


def test_plane_is_a_fixed_point_and_moves_with_constant_speed():
    g = Grid.from_extent((0.0, 1.0, 0.0, 1.0), 0.02)
    X, Y = g.mesh()
    psi = 0.6 * X - 0.8 * Y + 0.1
    dt = 0.0004  # sqrt(dt C2) = one cell
    stepper = SemiImplicitCurvature(g, dt, 1.0)
    assert np.max(np.abs(stepper.step(psi) - psi)) < 1e-12
    # with V_rest the constant-extrapolation ghosts of the Godunov term perturb the edge nodes, and the implicit
    # solve spreads that like exp(-distance / sqrt(dt C2)): measured 8e-7 (relative) at 15 cells from the edge
    err = np.abs(stepper.step(psi, 0.7) - (psi - 0.7 * dt)) / (0.7 * dt)
    assert np.max(err[15:-15, 15:-15]) < 2e-6
    assert np.max(err[20:-20, 20:-20]) < 2e-8


def test_bad_input():
    g = Grid.from_extent((0.0, 1.0, 0.0, 1.0), 0.1)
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
        errs = [errors(*run_si(0.0125, dt, stages=stages, scheme=scheme))[0] for dt in [0.016, 0.008] + DTS]
        print(f"semi-implicit stages={stages} {scheme}, h = 0.0125, dt = {[0.016, 0.008] + DTS}: radius errors")
        print("| " + " | ".join(f"{e:.2e}" for e in errs) + " |")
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
                psi = advect_normal(psi, -C2 * curvature(psi, g0, clip=True), h, c * h * h / C2)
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
