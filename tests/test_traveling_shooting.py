"""Shape step (4.3) of the traveling domain: exact circles, shooting vs quadrature, bad input."""

import math

import numpy as np
import pytest

import fem_cell  # noqa: F401
from fem_cell.errors import SolverFailure
from fem_cell.model import ModelParams, protrusion_coefficients
from fem_cell.shapes import polygon_area, polygon_perimeter
from fem_cell.traveling.shooting import circle_solution, even_extension, quadrature_guess, solve_shape

PARAMS = ModelParams()


@pytest.mark.parametrize("c", [0.0, 0.25, 1.0])
def test_constant_g_gives_the_circle(c):
    """g = c: k = beta/s0^2 + Vd/2 and 1/R = beta/s0^2 - Vd/2 - c, s0 = pi R, from a guess off by 20 %."""
    s0, k = circle_solution(PARAMS, c)
    a, b = protrusion_coefficients(PARAMS, 2 * s0)
    assert k == pytest.approx(b, abs=1e-14)
    assert math.pi / s0 == pytest.approx(a - c, rel=1e-13)  # 1/R = A - c with R = s0/pi
    sh = solve_shape(lambda p: np.full_like(p, c), PARAMS, n=400, guess=(1.2 * s0, 0.8 * k))
    radius = s0 / math.pi
    assert abs(sh.s0 - s0) < 1e-10 * s0
    assert abs(sh.k - k) < 1e-9 * k
    assert abs(sh.area - math.pi * radius**2) < 1e-9 * radius**2
    # every recovered point on the circle about the origin, equally spaced in arc length
    assert np.max(np.abs(np.hypot(sh.polygon[:, 0], sh.polygon[:, 1]) - radius)) < 1e-9 * radius
    assert np.allclose(sh.phi, sh.s / radius, atol=1e-9)


def test_circle_guess_from_quadrature_is_exact():
    """The quadrature form (phi as variable) is exact for a constant g as well."""
    s0, k = circle_solution(PARAMS, 0.4)
    gs, gk = quadrature_guess(lambda p: np.full_like(p, 0.4), PARAMS)
    assert gs == pytest.approx(s0, rel=1e-12) and gk == pytest.approx(k, rel=1e-12)


@pytest.mark.parametrize("g", [lambda p: 1.0 + p / np.pi, lambda p: 0.2 + 0.15 * np.cos(p) + 0.05 * np.cos(2 * p)])
def test_shooting_agrees_with_quadrature_form(g):
    """Two independent solutions of (4.3): shooting in s and Gauss-Legendre in phi."""
    sh = solve_shape(g, PARAMS, n=1000, guess=None)
    gs, gk = quadrature_guess(even_extension(g), PARAMS, nodes=400)
    # started from the quadrature root, the shooting must converge back to it (to the ODE tolerance)
    assert abs(sh.s0 - gs) < 1e-9 and abs(sh.k - gk) < 1e-8
    assert sh.shooting_residual < 1e-9
    # the recovered boundary: closed, symmetric, centred, the right length and area
    assert polygon_perimeter(sh.polygon) == pytest.approx(2 * sh.s0, rel=1e-5)  # chord error ~ (ds kappa)^2/24
    assert polygon_area(sh.polygon) == pytest.approx(sh.area, rel=1e-5)
    assert sh.polygon[:, 0].max() == pytest.approx(-sh.polygon[:, 0].min(), abs=1e-9)
    assert sh.phi[0] == 0.0 and sh.phi[-1] == pytest.approx(math.pi, abs=1e-9)
    # k cos(phi) = V_n along the solution: the ODE residual by finite differences of phi(s)
    a, b = protrusion_coefficients(PARAMS, 2 * sh.s0)
    kappa = np.gradient(sh.phi, sh.s, edge_order=2)
    vn = a + b * np.cos(sh.phi) - PARAMS.C2 * kappa - g(sh.phi)
    assert np.max(np.abs(vn - sh.k * np.cos(sh.phi))) < 1e-4


def test_shooting_rejects_impossible_g():
    """g far above the protrusion rate on the sides: no solution; one clear message naming both attempts."""
    with pytest.raises(SolverFailure, match="did not converge.*no convex solution"):
        solve_shape(lambda p: 20.0 * np.sin(p) ** 8, PARAMS, n=100)


def test_bad_arguments():
    with pytest.raises(ValueError, match="n must be"):
        solve_shape(lambda p: 0 * p, PARAMS, n=3)
    with pytest.raises(ValueError, match="curvature"):
        solve_shape(lambda p: 0 * p, PARAMS.with_(terms=("protrusion", "flux")), n=100)
