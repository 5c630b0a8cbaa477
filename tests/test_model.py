"""The physics in one place: V_n of (2.6) and its exact integral identities."""

import math

import numpy as np
import pytest

from fem_cell.model import ModelParams, area_rate, normal_speed, protrusion_coefficients


def test_paper_defaults():
    p = ModelParams()
    assert (p.b0, p.beta, p.C2, p.gamma) == (20.0, 5.0, 1.0, 1.0)
    assert p.Vd == pytest.approx(2 * 5 / math.pi**2, rel=1e-15)
    assert ModelParams.paper(beta=3.0).Vd == pytest.approx(6 / math.pi**2, rel=1e-15)
    assert p.diffusion_factor == 1.0 and p.with_(flux_form="full").diffusion_factor == 2.0


def test_front_and_rear_protrusion():
    # V_p(0) = A + B = 2 beta/s0^2 and V_p(pi) = A - B = -Vd (section 2)
    p = ModelParams(terms=("protrusion",))
    P = 3.7
    s0 = P / 2
    v = normal_speed(p, np.array([0.0, np.pi]), np.zeros(2), P)
    assert v[0] == pytest.approx(2 * p.beta / s0**2, rel=1e-14)
    assert v[1] == pytest.approx(-p.Vd, rel=1e-14)


def test_terms_switch():
    p = ModelParams()
    phi, kappa, g = np.array([0.3]), np.array([2.0]), np.array([0.25])
    a, b = protrusion_coefficients(p, 3.0)
    full = normal_speed(p, phi, kappa, 3.0, g)
    assert full[0] == pytest.approx(a + b * math.cos(0.3) - 2.0 - 0.25, rel=1e-14)
    no_flux = normal_speed(p.with_(terms=("protrusion", "curvature")), phi, kappa, 3.0)
    assert no_flux[0] == pytest.approx(full[0] + 0.25, rel=1e-14)
    with pytest.raises(ValueError, match="grad_b is required"):
        normal_speed(p, phi, kappa, 3.0)
    with pytest.raises(ValueError, match="unknown V_n term"):
        ModelParams(terms=("protrusion", "flow"))


def test_area_rate_matches_quadrature_on_a_circle():
    # dA/dt = integral of V_n ds exactly: check against a trapezoid quadrature
    # (spectrally accurate for periodic integrands) on a circle of radius R.
    p = ModelParams()
    R, g = 0.6, 0.3
    theta = np.linspace(0, 2 * np.pi, 256, endpoint=False)
    v = normal_speed(p, theta, np.full_like(theta, 1 / R), 2 * np.pi * R, np.full_like(theta, g))
    quad = v.mean() * 2 * np.pi * R
    assert area_rate(p, 2 * np.pi * R, g * 2 * np.pi * R) == pytest.approx(quad, rel=1e-13)
