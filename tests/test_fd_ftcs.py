"""FTCS (3.1) with ghost values, and the paper's |grad b|, on a fixed disk against the steady radial solution.

The disk does not move, so b tends to the steady solution of
``Laplacian(b^2/2) = gamma b``, ``b(R) = b0`` (:mod:`fem_cell.fd.reference`,
scipy ``solve_bvp``). The disk is off the grid's nodes so that every boundary
fraction theta occurs. Measured (``python -m pytest tests/test_fd_ftcs.py -s``;
table in docs/fd_reference.md): max |b - b_ref| 2.3e-4, 7.4e-5, 1.7e-5, 4.8e-6
at h = R/8 .. R/64 (order 1.9), |grad b| at the nodes next to the boundary
2.2e-2 .. 2.9e-3 (order 1.0, the forward difference).
"""

import fem_cell  # noqa: F401
import numpy as np
from scipy.integrate import trapezoid  # numpy 2 dropped np.trapz
import pytest

from fem_cell.fd.ftcs import GHOSTS, ftcs_step, ghost_code, stable_dt_limit
from fem_cell.fd.gradb import grad_b_forward
from fem_cell.fd.reference import radial_steady_state

R, B0, GAMMA = 0.5, 20.0, 1.0
CENTER = (0.0123, -0.0371)
# slowest decay rate of the linearised problem ~ b0 (2.405/R)^2 = 463: exp(-463 T) 0.06 < 1e-8 at T = 0.03
T_STEADY = 0.03


def rate(hs, errs):
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def disk(N, ghost="snap", theta_min=0.25, f=1.0):
    h = R / N
    x = np.arange(-R - 4 * h - 0.05, R + 4 * h + 0.05, h)
    X, Y = np.meshgrid(x, x, indexing="ij")
    r = np.hypot(X - CENTER[0], Y - CENTER[1])
    psi = r - R
    b = np.full_like(psi, B0)
    out = np.empty_like(b)
    dt = h * h / (5.0 * f * B0)
    n = int(np.ceil(T_STEADY / dt))
    for _ in range(n):
        out, bmax, bad = ftcs_step(b, psi, h, dt, B0, GAMMA, f, ghost=ghost, theta_min=theta_min, out=out)
        b, out = out, b
        assert bad == 0 and bmax <= B0
    return h, r, psi, b


@pytest.fixture(scope="module")
def ref():
    return radial_steady_state(R, B0, GAMMA)


@pytest.fixture(scope="module")
def levels():
    return [disk(N) for N in (8, 16, 32, 64)]


def test_reference_is_the_ode_solution(ref):
    # the radial ODE f (u'' + u'/r) = gamma sqrt(2u), checked by finite differences of the spline
    r = np.linspace(0.05, R, 50)
    u = 0.5 * ref.b(r) ** 2
    e = 1e-4
    up, um = 0.5 * ref.b(r + e) ** 2, 0.5 * ref.b(np.maximum(r - e, 0)) ** 2
    lap = (up - 2 * u + um) / e**2 + (up - um) / (2 * e * r)
    np.testing.assert_allclose(lap[:-1], GAMMA * ref.b(r[:-1]), rtol=1e-4)
    assert ref.b(R) == pytest.approx(B0, rel=1e-12)
    # grad b on the boundary from the integral balance: b0 |b'(R)| 2 pi R = gamma int b dA
    rr = np.linspace(0, R, 4001)
    mass = trapezoid(ref.b(rr) * 2 * np.pi * rr, rr)
    assert ref.grad_b(R) * B0 * 2 * np.pi * R == pytest.approx(GAMMA * mass, rel=1e-6)


def test_steady_disk_b_converges_at_second_order(levels, ref):
    hs, errs = [], []
    for h, r, psi, b in levels:
        inside = psi < 0
        hs.append(h)
        errs.append(np.abs(b - ref.b(np.minimum(r, R)))[inside].max())
    p = rate(hs, errs)
    print("FTCS steady disk, max |b - b_ref|:", dict(zip(hs, errs)), "rate", p)
    assert p >= 2.0 - 0.2, f"observed order {p:.2f} of b, errors {errs}"
    assert errs[-1] < 1e-5, f"finest error {errs[-1]:.3g}"


def test_steady_disk_boundary_grad_b_first_order(levels, ref):
    hs, errs = [], []
    for h, r, psi, b in levels:
        g = grad_b_forward(b, psi, h, B0, outside="zero")
        inside = psi < 0
        near = inside & ((np.roll(psi, -1, 0) >= 0) | (np.roll(psi, 1, 0) >= 0)
                         | (np.roll(psi, -1, 1) >= 0) | (np.roll(psi, 1, 1) >= 0))
        hs.append(h)
        errs.append(np.abs(g - ref.grad_b(np.minimum(r, R)))[near].max())
    p = rate(hs, errs)
    print("boundary |grad b| (forward differences):", dict(zip(hs, errs)), "rate", p)
    assert p >= 1.0 - 0.2, f"observed order {p:.2f} of |grad b|, errors {errs}"
    assert errs[-1] < 5e-3 and errs[-1] < 0.02 * ref.grad_b(R), f"finest error {errs[-1]:.3g}"


def test_ftcs_keeps_a_constant_without_reaction():
    # gamma = 0 and b = b0: the discrete Laplacian of a constant with exact ghosts is 0
    x = np.linspace(-1, 1, 41)
    X, Y = np.meshgrid(x, x, indexing="ij")
    psi = np.hypot(X, Y) - 0.61
    b = np.full_like(psi, 3.0)
    for ghost in GHOSTS:
        out, bmax, bad = ftcs_step(b, psi, 0.05, 1e-4, 3.0, 0.0, ghost=ghost)
        np.testing.assert_allclose(out, 3.0, rtol=0, atol=1e-14)
        assert bmax == pytest.approx(3.0) and bad == 0


def test_ftcs_reaction_decays_exactly_away_from_boundary():
    # uniform b inside, far from the boundary: b^{n+1} = (1 - gamma dt) b
    x = np.linspace(-1, 1, 41)
    X, Y = np.meshgrid(x, x, indexing="ij")
    psi = np.hypot(X, Y) - 0.8
    b = np.full_like(psi, 2.0)
    out, _, _ = ftcs_step(b, psi, 0.05, 1e-3, 2.0, 0.5)
    centre = np.hypot(X, Y) < 0.5
    np.testing.assert_allclose(out[centre], 2.0 * (1 - 0.5e-3), rtol=1e-15)
    assert np.all(out[psi >= 0] == 2.0)


def test_ftcs_one_dimensional_exact_ghost():
    # b linear in x next to a straight boundary at x = 0.3 h beyond the last node: the ghost is exact
    h = 0.1
    x = np.arange(-2.0, 0.6, h)
    X, Y = np.meshgrid(x, np.arange(-1.0, 1.05, h), indexing="ij")
    xb = x[x < 0.0].max() + 0.3 * h
    psi = X - xb
    b0 = 5.0
    b = b0 + 0.7 * (X - xb)  # linear, b = b0 on the boundary
    # Laplacian(b^2/2) = b_x^2 = 0.49 for linear b: one step adds dt*0.49 (gamma = 0)
    dt = 1e-4
    out, _, _ = ftcs_step(b, psi, h, dt, b0, 0.0, ghost="linear", theta_min=0.25)
    inside = (psi < 0) & (np.abs(Y) < 0.85) & (X > x[0] + h / 2)  # not the grid-edge nodes
    np.testing.assert_allclose((out - b)[inside], dt * 0.49, rtol=1e-8)


def test_bad_arguments_are_named():
    psi = np.ones((5, 5))
    with pytest.raises(ValueError, match="ghost must be one of"):
        ghost_code("quadratic")
    with pytest.raises(ValueError, match="theta_min"):
        ftcs_step(psi, psi, 0.1, 1e-3, 1.0, 1.0, theta_min=0.0)
    with pytest.raises(ValueError, match="same shape"):
        ftcs_step(psi, np.ones((4, 5)), 0.1, 1e-3, 1.0, 1.0)
    with pytest.raises(ValueError, match="outside must be one of"):
        grad_b_forward(psi, psi, 0.1, 1.0, outside="mirror")
    assert stable_dt_limit(0.1, 20.0) == pytest.approx(0.01 / 80)
