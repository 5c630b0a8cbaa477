"""Transport of psi: the paper's ENO2/Heun scheme and the normal-motion form against exact solutions.

* translation of a circle at constant U: area, centroid and contour error at T;
* expanding circle V = 1: R(t) = R0 + t, with the ENO2 and the WENO5 one-sided differences;
* the Godunov |grad psi| of both against a smooth psi's (orders 2 and 5);
* exactness: a plane is transported exactly; a constant V moves a plane exactly.

``python tests/test_levelset_advect.py`` prints the convergence tables of ``docs/levelset.md``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import fem_cell  # noqa: F401
from fem_cell.levelset import (
    Grid,
    advect_eno2,
    advect_normal,
    area_subcell,
    centroid_area,
    cfl_dt,
    eno2_rhs,
    godunov_norm,
    zero_contours,
)
from fem_cell.levelset.exact import circle_distance

HS = [0.1, 0.05, 0.025, 0.0125]


def observed_rate(hs, errs) -> float:
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def run_translation(h, U=(1.0, 0.5), T=0.5, c0=(-0.3, -0.2), R=0.5):
    """Errors (area, centroid, contour) of a translated circle at time T."""
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), h)
    X, Y = g.mesh()
    psi = circle_distance(X, Y, c0, R)
    n = math.ceil(T / cfl_dt(h, max(abs(U[0]), abs(U[1]))))
    dt = T / n
    for _ in range(n):
        psi = advect_eno2(psi, U[0], U[1], h, dt)
    c = (c0[0] + U[0] * T, c0[1] + U[1] * T)
    e_area = abs(area_subcell(psi, g) - math.pi * R * R)
    e_cent = float(np.hypot(*(np.asarray(centroid_area(psi, g)) - c)))
    p = zero_contours(psi, g)[0]
    e_cont = float(np.max(np.abs(np.hypot(p[:, 0] - c[0], p[:, 1] - c[1]) - R)))
    return e_area, e_cent, e_cont


def run_expanding(h, R0=0.3, T=0.4, c0=(0.013, -0.007), scheme="eno2"):
    """Errors (radius from the area, contour) of a circle growing with V = 1 (``scheme`` of the transport)."""
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), h)
    X, Y = g.mesh()
    psi = circle_distance(X, Y, c0, R0)
    n = math.ceil(T / cfl_dt(h, 1.0))
    dt = T / n
    for _ in range(n):
        psi = advect_normal(psi, 1.0, h, dt, scheme)
    R = R0 + T
    e_rad = abs(math.sqrt(area_subcell(psi, g) / math.pi) - R)
    p = zero_contours(psi, g)[0]
    e_cont = float(np.max(np.abs(np.hypot(p[:, 0] - c0[0], p[:, 1] - c0[1]) - R)))
    return e_rad, e_cont


@pytest.fixture(scope="module")
def translation():
    return np.array([run_translation(h) for h in HS])


@pytest.fixture(scope="module")
def expanding():
    return np.array([run_expanding(h) for h in HS])


# Measured (docs/levelset.md): area 2.75, centroid 2.72, contour max-norm 1.56 -- the ENO choice M(a, b) clips
# at the extrema of psi along grid lines (where n_x or n_y = 0 on the contour), so the pointwise error there is
# of order 1.5, as for any limited second-order scheme; the integrated quantities keep order 2.
@pytest.mark.parametrize("k, name, expected, finest", [
    (0, "area", 2.0, 1e-4), (1, "centroid", 2.0, 1e-4), (2, "contour", 1.5, 2e-3)])
def test_translation_converges(translation, k, name, expected, finest):
    errs = translation[:, k]
    rate = observed_rate(HS, errs)
    assert rate >= expected - 0.2, f"translation {name}: observed rate {rate:.2f}; errors {errs}"
    assert errs[-1] < finest, f"translation {name}: finest error {errs[-1]:.3e} >= {finest:.1e} (rate {rate:.2f})"


@pytest.mark.parametrize("k, name, expected, finest", [(0, "radius", 2.0, 1e-4), (1, "contour", 2.0, 1.5e-4)])
def test_expanding_circle_converges(expanding, k, name, expected, finest):
    errs = expanding[:, k]
    rate = observed_rate(HS, errs)
    assert rate >= expected - 0.2, f"expanding circle {name}: observed rate {rate:.2f}; errors {errs}"
    assert errs[-1] < finest, f"expanding {name}: finest error {errs[-1]:.3e} >= {finest:.1e} (rate {rate:.2f})"


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_weno5_godunov_is_fifth_order(sign):
    """Godunov |grad psi| on WENO5 one-sided differences: O(h^5) where psi is smooth (Jiang & Peng: the three
    stencils' weights reach their ideal values; measured 4.95-5.0 over h = 1/16 .. 1/64), for motion either way;
    ENO2's on the same psi is second order."""
    errs, errs2, hs = [], [], []
    for n in (32, 64, 128):
        g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), 2.0 / n)
        X, Y = g.mesh()
        psi = np.sin(2 * X) * np.cos(Y) + 0.3 * X
        exact = np.hypot(2 * np.cos(2 * X) * np.cos(Y) + 0.3, -np.sin(2 * X) * np.sin(Y))
        inner = (slice(6, -6), slice(6, -6))  # off the constant-extrapolation ghosts of the edge
        hs.append(g.h)
        errs.append(float(np.abs(godunov_norm(psi, sign, g.h, "weno5") - exact)[inner].max()))
        errs2.append(float(np.abs(godunov_norm(psi, sign, g.h, "eno2") - exact)[inner].max()))
    rate, rate2 = observed_rate(hs, errs), observed_rate(hs, errs2)
    assert rate >= 5.0 - 0.2, f"WENO5 Godunov: observed rate {rate:.2f}; errors {errs}"
    assert rate2 >= 2.0 - 0.2, f"ENO2 Godunov: observed rate {rate2:.2f}; errors {errs2}"
    with pytest.raises(ValueError, match="scheme"):
        godunov_norm(psi, sign, g.h, "weno3")


def test_expanding_circle_weno5_no_worse_than_eno2(expanding):
    """With WENO5 the expanding circle keeps order 2 (Heun in time at a fixed CFL number, and the contour's
    linear roots) and errs less than with ENO2 at every level (measured 3x less)."""
    weno = np.array([run_expanding(h, scheme="weno5") for h in HS])
    for k, name in enumerate(("radius", "contour")):
        rate = observed_rate(HS, weno[:, k])
        assert rate >= 2.0 - 0.2, f"expanding circle, WENO5 {name}: observed rate {rate:.2f}; errors {weno[:, k]}"
        assert np.all(weno[:, k] < expanding[:, k]), f"{name}: WENO5 {weno[:, k]} against ENO2 {expanding[:, k]}"


def test_plane_is_transported_exactly():
    """ENO on a linear function is exact, and so is Heun for a constant velocity."""
    g = Grid.from_extent((0.0, 1.0, 0.0, 1.0), 0.05)
    X, Y = g.mesh()
    a, b = 0.6, -0.8
    psi = a * X + b * Y - 0.1
    U = (0.7, -0.3)
    dt = 0.5 * cfl_dt(g.h, 0.7)
    out = advect_eno2(psi, U[0], U[1], g.h, dt)
    # nodes within 2 of the edge see the constant-extrapolation ghosts, within 4 after the two Heun stages
    inner = (slice(5, -5), slice(5, -5))
    exact = psi - dt * (U[0] * a + U[1] * b)
    assert np.max(np.abs(out - exact)[inner]) < 1e-14
    # normal motion of a unit-gradient plane: psi - V dt, for V of either sign and both one-sided differences
    # (WENO5's stencils reach 3 nodes: 6 from the edge after two stages)
    for scheme, cut in (("eno2", inner), ("weno5", (slice(7, -7), slice(7, -7)))):
        for V in (0.9, -0.9):
            out = advect_normal(psi, V, g.h, dt, scheme)
            assert np.max(np.abs(out - (psi - V * dt))[cut]) < 1e-14, scheme


def test_rhs_is_upwind_for_both_signs():
    """For U of either sign, L psi is -U . grad psi up to O(h^2) where psi is monotone (no ENO clipping).

    Second-order one-sided differences err by at most h^2 max|psi_xxx| / 3; the bound is h^2 e^1.5.
    """
    g = Grid.from_extent((0.0, 1.0, 0.0, 1.0), 0.01)
    X, Y = g.mesh()
    psi = np.exp(X + 0.5 * Y)
    for u in (1.0, -1.0):
        L = eno2_rhs(psi, u, -0.5 * u, g.h)
        ex = -(u - 0.25 * u) * psi
        assert np.max(np.abs(L - ex)[3:-3, 3:-3]) < g.h**2 * math.e**1.5


def test_cfl_dt_and_bad_input():
    assert cfl_dt(0.1, 2.0) == pytest.approx(0.025)
    assert cfl_dt(0.1, 0.0) == math.inf
    with pytest.raises(ValueError, match="cfl"):
        cfl_dt(0.1, 1.0, cfl=1.5)
    with pytest.raises(ValueError, match="umax"):
        cfl_dt(0.1, float("nan"))
    with pytest.raises(ValueError, match="U1"):
        advect_eno2(np.zeros((5, 5)), np.zeros((4, 5)), 0.0, 0.1, 0.01)
    with pytest.raises(ValueError, match="psi"):
        advect_normal(np.zeros(5), 1.0, 0.1, 0.01)


def _table():
    hs = HS + [0.00625]
    tr = np.array([run_translation(h) for h in hs])
    ex = np.array([run_expanding(h) for h in hs])
    print(f"h = {hs}")
    for name, errs in [("translation area", tr[:, 0]), ("translation centroid", tr[:, 1]),
                       ("translation contour (max)", tr[:, 2]), ("expanding radius", ex[:, 0]),
                       ("expanding contour (max)", ex[:, 1])]:
        print(f"| {name:28s} | " + " | ".join(f"{e:.2e}" for e in errs) + f" | {observed_rate(hs, errs):.2f} |")


if __name__ == "__main__":
    _table()
