"""The flux-free model on a circle: V = A(P) + B(P) cos(phi) - C2 kappa with A = beta/s0^2 - Vd/2,
B = beta/s0^2 + Vd/2, s0 = P/2 (:func:`fem_cell.model.normal_speed`, terms protrusion + curvature).

A circle stays a circle, with R' = A(2 pi R) - C2/R and centre speed x_c' = B(2 pi R); the level set is
compared with that ODE solved by scipy (rtol 1e-12). This checks phi, kappa and the perimeter together.

``python tests/test_levelset_model_circle.py`` prints the table of ``docs/levelset.md``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import fem_cell  # noqa: F401
from fem_cell.levelset import (
    Grid,
    advect_normal,
    area_subcell,
    centroid_area,
    curvature,
    normal_angle,
    perimeter_contour,
    perimeter_div_n,
    reinitialize,
)
from fem_cell.levelset.exact import circle_distance
from fem_cell.model import ModelParams, normal_speed, protrusion_coefficients

PARAMS = ModelParams(terms=("protrusion", "curvature"))
R0, T = 0.5, 0.1
C0 = (0.0137, -0.0071)
HS = [0.1, 0.08, 0.05, 0.04, 0.025]
PERIMETERS = {"contour": perimeter_contour, "div_n": perimeter_div_n}


def observed_rate(hs, errs) -> float:
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def ode_solution(t_end=T):
    def rhs(t, y):
        a, b = protrusion_coefficients(PARAMS, 2.0 * math.pi * y[0])
        return [a - PARAMS.C2 / y[0], b]

    sol = solve_ivp(rhs, (0.0, t_end), [R0, C0[0]], rtol=1e-12, atol=1e-12)
    return sol.y[0, -1], sol.y[1, -1]


R_ODE, X_ODE = ode_solution()


def run(h, perimeter="contour", reinit_every=0, band=10):
    """Errors in R (from the sub-cell area) and x_c (area centroid) at T; explicit steps dt = 0.2 h^2 / C2."""
    g = Grid.from_extent((-0.8, 1.2, -0.8, 0.8), h)
    X, Y = g.mesh()
    psi = circle_distance(X, Y, C0, R0)
    n = math.ceil(T / (0.2 * h * h / PARAMS.C2))
    dt = T / n
    per_fn = PERIMETERS[perimeter]
    for k in range(n):
        V = normal_speed(PARAMS, normal_angle(psi, g), curvature(psi, g, clip=True), per_fn(psi, g))
        psi = advect_normal(psi, V, h, dt, "eno2")
        if reinit_every and (k + 1) % reinit_every == 0:
            psi = reinitialize(psi, g, band=band)
    R = math.sqrt(area_subcell(psi, g) / math.pi)
    return abs(R - R_ODE), abs(centroid_area(psi, g)[0] - X_ODE)


def test_ode_reference_is_sane():
    # the circle shrinks (A - C2/R < 0 at R = 0.5) and moves right at about B = 2.5
    assert 0.45 < R_ODE < 0.47 and 0.26 < X_ODE - C0[0] < 0.28


# measured (docs/levelset.md): rates 2.05-2.12 without reinitialisation, 1.75-1.88 with it every 10-20 steps
# (each call perturbs the shape by O(h^3), and a run makes O(1/h^2) calls)
CASES = [
    ("contour", 0, 2.0, 2.5e-4, 3.5e-4),
    ("div_n", 0, 2.0, 1e-4, 5e-4),
    ("contour", 10, 1.8, 3.5e-4, 4e-4),
]


@pytest.mark.parametrize("perimeter, reinit_every, expected, finest_R, finest_x", CASES)
def test_model_circle_converges(perimeter, reinit_every, expected, finest_R, finest_x):
    errs = np.array([run(h, perimeter, reinit_every) for h in HS])
    for k, name, finest in ((0, "R", finest_R), (1, "x_c", finest_x)):
        rate = observed_rate(HS, errs[:, k])
        label = f"model circle ({perimeter} perimeter, reinit every {reinit_every}) {name}"
        assert rate >= expected - 0.2, f"{label}: observed rate {rate:.2f}; errors {errs[:, k]}"
        assert errs[-1, k] < finest, f"{label}: finest error {errs[-1, k]:.2e} >= {finest:.1e} (rate {rate:.2f})"


@pytest.mark.slow
def test_model_circle_fine():
    hs = HS + [0.0125]
    errs = np.array([run(h, "contour", 10) for h in hs])
    for k, name in ((0, "R"), (1, "x_c")):
        rate = observed_rate(hs, errs[:, k])
        assert rate >= 1.8 - 0.2, f"model circle {name}: observed rate {rate:.2f}; errors {errs[:, k]}"
    assert errs[-1].max() < 1e-4


def _table():
    hs = HS + [0.0125]
    print(f"ODE: R(T) = {R_ODE:.10f}, x_c(T) = {X_ODE:.10f}; h = {hs}")
    for per, J in (("contour", 0), ("div_n", 0), ("contour", 10), ("contour", 20)):
        errs = np.array([run(h, per, J) for h in hs])
        for k, name in ((0, "R"), (1, "x_c")):
            print(f"| {per}, reinit {J:2d}, {name:3s} | " + " | ".join(f"{e:.2e}" for e in errs[:, k])
                  + f" | {observed_rate(hs, errs[:, k]):.2f} |")


if __name__ == "__main__":
    _table()
