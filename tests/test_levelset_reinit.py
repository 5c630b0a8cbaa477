"""Reinitialisation: psi of a circle and an ellipse, far from a distance function, becomes one in the band
(|grad psi| -> 1, psi -> exact signed distance) while the zero contour moves far less than h.

``python tests/test_levelset_reinit.py`` prints the table of ``docs/levelset.md``.
"""

from __future__ import annotations

import numpy as np
import pytest

import fem_cell  # noqa: F401
from fem_cell.levelset import Grid, interface_displacement, reinitialize
from fem_cell.levelset.exact import circle_distance, ellipse_distance
from fem_cell.levelset.geometry import gradient

# h = 0.1 (R/6) is pre-asymptotic for the rates; its numbers are in the table of docs/levelset.md
HS = [0.05, 0.025, 0.0125, 0.00625]
CENTER = (0.013, 0.007)
BAND = 20


def observed_rate(hs, errs) -> float:
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def case(shape: str, h: float, subcell: bool = True):
    """Displacement, max |psi - d| (|d| < 4h), max ||grad psi| - 1| (h < |d| < 4h, off the medial axis)."""
    g = Grid.from_extent((-1.5, 1.5, -1.5, 1.5), h)
    X, Y = g.mesh()
    if shape == "circle":
        d = circle_distance(X, Y, CENTER, 0.6)
    else:
        d = ellipse_distance(X, Y, CENTER, 0.7, 0.4)
    psi0 = d * (1.0 + 0.6 * np.sin(3 * X + 1) * np.cos(2 * Y))  # same zero set, |grad psi0| in [0.4, 1.6]
    psi = reinitialize(psi0, g, band=BAND, subcell=subcell)
    disp = interface_displacement(psi0, psi, g)
    near = np.abs(d) < 4 * h
    gx, gy = gradient(psi, g)
    shell = near & (np.abs(d) > h)
    return disp, float(np.max(np.abs(psi - d)[near])), float(np.max(np.abs(np.hypot(gx, gy) - 1)[shell])), psi0, psi


@pytest.fixture(scope="module", params=["circle", "ellipse"])
def results(request):
    return request.param, [case(request.param, h) for h in HS]


def test_contour_moves_much_less_than_h(results):
    shape, res = results
    disp = np.array([r[0] for r in res])
    # stated bound (docs/levelset.md): the zero contour moves by less than 0.08 h per call (measured 0.077 h at
    # h = R/6, 0.050 h at R/12, then halving with h: O(h^2), the order of the Russo-Smereka distance estimate)
    assert np.all(disp < 0.08 * np.array(HS)), f"{shape}: displacement / h = {disp / np.array(HS)}"
    assert disp[-1] < 0.01 * HS[-1], f"{shape}: finest displacement {disp[-1] / HS[-1]:.4f} h"
    rate = observed_rate(HS, disp)
    assert rate >= 2.0 - 0.2, f"{shape}: displacement rate {rate:.2f}; disp {disp}"


def test_becomes_signed_distance(results):
    shape, res = results
    err = np.array([r[1] for r in res])
    grad = np.array([r[2] for r in res])
    # measured rates (docs/levelset.md): |psi - d| 1.8-1.9, ||grad psi| - 1| 1.2 (circle) and 2.0 (ellipse);
    # expected: 1.8 and 1 (the max over the shell includes the first-order Godunov kinks)
    rate = observed_rate(HS, err)
    assert rate >= 1.8 - 0.2, f"{shape}: |psi - d| rate {rate:.2f}; errors {err}"
    assert err[-1] < 2.5e-4, f"{shape}: finest |psi - d| {err[-1]:.2e} (rate {rate:.2f})"
    rate = observed_rate(HS, grad)
    assert rate >= 1.0 - 0.2, f"{shape}: ||grad psi| - 1| rate {rate:.2f}; errors {grad}"
    assert grad[-1] < 5e-3, f"{shape}: finest ||grad psi| - 1| {grad[-1]:.2e}"


def test_subcell_fix_beats_plain_sso():
    """Without the Russo-Smereka fix the contour drifts by O(h) (a few % of h); with it by O(h^2)."""
    h = 0.00625
    with_fix = case("ellipse", h, subcell=True)[0]
    plain = case("ellipse", h, subcell=False)[0]
    assert plain > 4 * with_fix, f"plain SSO moved {plain / h:.3f} h, with the fix {with_fix / h:.3f} h"


def test_band_is_respected_and_distance_kept():
    g = Grid.from_extent((-1.5, 1.5, -1.5, 1.5), 0.05)
    X, Y = g.mesh()
    d = circle_distance(X, Y, CENTER, 0.6)
    psi0 = 2.0 * d
    psi = reinitialize(psi0, g, band=5)
    outside = np.abs(psi0) > 5 * g.h
    assert np.array_equal(psi[outside], psi0[outside])
    # an exact signed distance is (nearly) a fixed point: changes are of the scheme's O(h^2) truncation error
    again = reinitialize(d, g, band=10)
    assert np.max(np.abs(again - d)[np.abs(d) < 0.3]) < 0.2 * g.h**2 / 0.6 * 10


def test_bad_input():
    with pytest.raises(ValueError, match="band"):
        reinitialize(np.ones((5, 5)), 0.1, band=0)
    with pytest.raises(ValueError, match="cfl"):
        reinitialize(np.ones((5, 5)), 0.1, cfl=0.9)
    with pytest.raises(ValueError, match="non-finite"):
        reinitialize(np.full((5, 5), np.nan), 0.1)


def _table():
    hs = [0.1] + HS
    for shape in ("circle", "ellipse"):
        for sub in (True, False):
            res = [case(shape, h, sub) for h in hs]
            print(f"{shape}, subcell={sub}, h = {hs}")
            for k, name in ((0, "displacement"), (1, "max |psi - d|, |d|<4h"), (2, "max ||grad|-1|, h<|d|<4h")):
                errs = [r[k] for r in res]
                print(f"| {name:26s} | " + " | ".join(f"{e:.2e}" for e in errs)
                      + f" | {observed_rate(hs, errs):.2f} |")
            print("| displacement / h           | " + " | ".join(f"{r[0] / h:.4f}" for r, h in zip(res, hs)) + " |")


if __name__ == "__main__":
    _table()
