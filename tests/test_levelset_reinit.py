"""Reinitialisation: psi of a circle and an ellipse, far from a distance function, becomes one in the band
(|grad psi| -> 1, psi -> exact signed distance) while the zero contour moves far less than h, in one call and
over many.

``python tests/test_levelset_reinit.py`` prints the table of ``docs/levelset.md``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import fem_cell  # noqa: F401
from fem_cell.levelset import Grid, area_subcell, interface_displacement, reinitialize
from fem_cell.levelset.exact import circle_distance, ellipse_distance
from fem_cell.levelset.advect import _M, _hamiltonian
from fem_cell.levelset.geometry import gradient
from fem_cell.levelset.reinit import _minmod

from conftest import table_bound

# h = 0.1 (R/6) is pre-asymptotic for the rates; its numbers are in the table of docs/levelset.md
HS = [0.05, 0.025, 0.0125, 0.00625]
CENTER = (0.013, 0.007)
BAND = 20
#: docs/levelset.md, ``python tests/test_levelset_reinit.py``: the levels of the table (h = 0.1 and HS) and, per
#: shape and subcell fix, the columns of :func:`case`: the contour's displacement by one call, max |psi - d| and
#: max ||grad psi| - 1|. A level's bound is the fitted model of its column (``conftest.table_bound``).
TABLE_HS = (0.1, *HS)
TABLE = {
    ("circle", True): ((2.319e-03, 7.493e-04, 2.143e-04, 5.599e-05, 1.451e-05),
                       (4.788e-03, 5.603e-04, 1.325e-04, 2.860e-05, 6.943e-06),
                       (7.122e-02, 9.355e-03, 1.700e-03, 3.744e-04, 8.730e-05)),
    ("ellipse", True): ((2.325e-03, 6.375e-04, 1.892e-04, 4.607e-05, 1.216e-05),
                        (8.908e-03, 2.236e-03, 2.498e-04, 2.365e-05, 5.620e-06),
                        (9.283e-01, 7.160e-02, 9.121e-03, 1.609e-03, 3.406e-04)),
    ("circle", "rs"): ((4.794e-03, 1.634e-03, 4.635e-04, 1.166e-04, 3.005e-05),),
    ("ellipse", "rs"): ((3.354e-03, 1.418e-03, 4.213e-04, 9.315e-05, 2.518e-05),),
}


def bounds(shape: str, subcell, column: int, hs) -> np.ndarray:
    """The fitted model of a :data:`TABLE` column at the levels ``hs``."""
    return np.array([table_bound(TABLE_HS, TABLE[shape, subcell][column], h) for h in hs])


def observed_rate(hs, errs) -> float:
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def case(shape: str, h: float, subcell=True):
    """Displacement, max |psi - d| (|d| < 4h), max ||grad psi| - 1| (h < |d| < 4h)."""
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
    return disp, float(np.max(np.abs(psi - d)[near])), float(np.max(np.abs(np.hypot(gx, gy) - 1)[shell]))


def drift(h: float, calls: int, **kw) -> float:
    """Mean normal displacement (area change / perimeter) of a circle after repeated calls, in units of h."""
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), h)
    X, Y = g.mesh()
    psi = circle_distance(X, Y, CENTER, 0.5)
    a0 = area_subcell(psi, g)
    for _ in range(calls):
        psi = reinitialize(psi, g, band=6, **kw)
    return (area_subcell(psi, g) - a0) / (math.pi * h)


@pytest.fixture(scope="module", params=["circle", "ellipse"])
def results(request):
    return request.param, np.array([case(request.param, h) for h in HS])


def test_contour_moves_much_less_than_h(results):
    shape, res = results
    disp = res[:, 0]
    # O(h^2) (0.023 h at h = R/6, 0.015 h at R/12, then halving with h): each level below its table's model
    bound = bounds(shape, True, 0, HS)
    assert np.all(disp < bound), f"{shape}: displacement / h = {disp / np.array(HS)}, bound / h {bound / HS}"
    rate = observed_rate(HS, disp)
    assert rate >= 2.0 - 0.2, f"{shape}: displacement rate {rate:.2f}; disp {disp}"


def test_becomes_signed_distance(results):
    shape, res = results
    err, grad = res[:, 1], res[:, 2]
    # measured rates: |psi - d| 2.6-3.1 (third order near the interface, the Dirichlet treatment is second
    # order in the gradient); ||grad psi| - 1| 1.2 (circle) and 2.0 (ellipse) -- the max over the shell sees
    # the first-order Godunov corners; expected 2 and 1
    rate = observed_rate(HS, err)
    assert rate >= 2.0 - 0.2, f"{shape}: |psi - d| rate {rate:.2f}; errors {err}"
    bound = bounds(shape, True, 1, HS[-1:])[0]
    assert err[-1] < bound, f"{shape}: finest |psi - d| {err[-1]:.2e} >= {bound:.2e} (rate {rate:.2f})"
    rate = observed_rate(HS, grad)
    assert rate >= 1.0 - 0.2, f"{shape}: ||grad psi| - 1| rate {rate:.2f}; errors {grad}"
    bound = bounds(shape, True, 2, HS[-1:])[0]
    assert grad[-1] < bound, f"{shape}: finest ||grad psi| - 1| {grad[-1]:.2e} >= {bound:.2e}"


@pytest.mark.parametrize("shape", ["circle", "ellipse"])
def test_russo_smereka_option(shape):
    hs = HS[:3]
    disp = np.array([case(shape, h, subcell="rs")[0] for h in hs])
    bound = bounds(shape, "rs", 0, hs)
    assert np.all(disp < bound), f"rs {shape}: displacement / h = {disp / np.array(hs)}, bound / h {bound / hs}"
    rate = observed_rate(hs, disp)
    assert rate >= 1.8 - 0.2, f"rs {shape}: displacement rate {rate:.2f} (measured 1.8); disp {disp}"


def test_plain_sso_drifts_more():
    """Without a subcell fix the contour moves by O(h) (a few % of h); with either fix by O(h^2)."""
    h = 0.00625
    plain = case("ellipse", h, subcell=False)[0]
    for sub in (True, "rs"):
        fixed = case("ellipse", h, subcell=sub)[0]
        assert plain > 4 * fixed, f"plain SSO moved {plain / h:.4f} h, subcell={sub!r} {fixed / h:.4f} h"


def test_repeated_calls_do_not_drift():
    """20 calls on a circle: without the area constraint the contour drifts by ~5e-5 h per call at R/h = 20
    (measured, docs/levelset.md); with it, by less than 1e-8 h per call."""
    h = 0.025
    free = drift(h, 20, preserve_area=False)
    kept = drift(h, 20)
    assert abs(free) > 5e-4, f"expected the documented drift without the constraint, got {free:.2e} h"
    assert abs(kept) < 20 * 1e-8, f"drift with preserve_area: {kept:.2e} h after 20 calls"


def test_band_is_respected_and_distance_kept():
    g = Grid.from_extent((-1.5, 1.5, -1.5, 1.5), 0.05)
    X, Y = g.mesh()
    d = circle_distance(X, Y, CENTER, 0.6)
    psi0 = 2.0 * d
    psi = reinitialize(psi0, g, band=5, preserve_area=False)
    outside = np.abs(psi0) > 5 * g.h
    assert np.array_equal(psi[outside], psi0[outside])
    # an exact signed distance is nearly a fixed point: the change is the scheme's truncation error
    again = reinitialize(d, g, band=10)
    assert np.max(np.abs(again - d)[np.abs(d) < 0.3]) < 2e-3


def square(h):
    """psi0 = 3 x the max-norm distance to the square [-0.5, 0.5]^2 (its sides on grid lines), reinitialised
    over a band of 1.5 (area free); returns (grid, d, psi, the corner error beyond (0.5, 0.5))."""
    g = Grid.from_extent((-1.0, 1.0, -1.0, 1.0), h)
    X, Y = g.mesh()
    d = np.maximum(np.abs(X), np.abs(Y)) - 0.5  # exact inside; outside the corners it is the max-norm
    psi = reinitialize(3.0 * d, g, band=round(1.5 / h), preserve_area=False)
    corner = (X > 0.55) & (Y > 0.55) & (X < 0.8) & (Y < 0.8)
    return g, d, psi, float(np.max(np.abs(psi - np.hypot(X - 0.5, Y - 0.5))[corner]))


#: docs/levelset.md, ``python tests/test_levelset_reinit.py`` (its last table): the corner error of
#: :func:`square` at h = 0.1 ... 0.0125.
SQUARE_CORNER = ((0.1, 0.05, 0.025, 0.0125), (2.335e-02, 1.318e-02, 6.979e-03, 3.598e-03))


def test_zero_nodes_and_square():
    """A square with its sides on grid lines: psi0 = 0 at nodes; those stay zero and the contour stays put."""
    g, d, psi, err = square(0.05)
    assert np.all(psi[d == 0.0] == 0.0)
    assert interface_displacement(d, psi, g) < 1e-12
    # outside the corners it becomes the Euclidean distance to the square; the corner is a kink of the
    # interface, where the scheme is first order: the fitted model of the measured table (0.23-0.29 h)
    bound = table_bound(*SQUARE_CORNER, g.h)
    assert err < bound, f"corner error {err / g.h:.3f} h >= {bound / g.h:.3f} h"


def test_bad_input():
    with pytest.raises(ValueError, match="band"):
        reinitialize(np.ones((5, 5)), 0.1, band=0)
    with pytest.raises(ValueError, match="cfl"):
        reinitialize(np.ones((5, 5)), 0.1, cfl=0.9)
    with pytest.raises(ValueError, match="non-finite"):
        reinitialize(np.full((5, 5), np.nan), 0.1)
    with pytest.raises(ValueError, match="subcell"):
        reinitialize(np.ones((5, 5)), 0.1, subcell="fast")


def _table():
    hs = [0.1] + HS
    for shape in ("circle", "ellipse"):
        for sub in (True, "rs", False):
            res = [case(shape, h, sub) for h in hs]
            print(f"{shape}, subcell={sub!r}, h = {hs}")
            for k, name in ((0, "displacement"), (1, "max |psi - d|, |d|<4h"), (2, "max ||grad|-1|, h<|d|<4h")):
                errs = [r[k] for r in res]
                print(f"| {name:26s} | " + " | ".join(f"{e:.2e}" for e in errs)
                      + f" | {observed_rate(hs, errs):.2f} |")
            print("| displacement / h           | " + " | ".join(f"{r[0] / h:.4f}" for r, h in zip(res, hs)) + " |")
    print("mean drift per call (units of h), 20 calls on a circle R = 0.5:")
    for h in (0.05, 0.025, 0.0125):
        row = [drift(h, 20, subcell=s, preserve_area=pa) / 20 for s in (True, "rs") for pa in (False, True)]
        print(f"| {h} | " + " | ".join(f"{v:.1e}" for v in row) + " |")
    print("square, corner error beyond (0.5, 0.5):")
    for h in SQUARE_CORNER[0]:
        err = square(h)[3]
        print(f"| {h} | {err:.3e} | {err / h:.3f} |")


if __name__ == "__main__":
    _table()


def _rhs_dmg_reference(psi, S, frac, zero, active, h, out):
    """The second-order subcell right-hand side as first written (every node's fractions read, then the
    branch): the reference for the compiled pass that sorts the nodes once (``_node_kinds``)."""
    nx, ny = psi.shape
    for i in range(nx):
        im, ip, im2, ip2 = max(i - 1, 0), min(i + 1, nx - 1), max(i - 2, 0), min(i + 2, nx - 1)
        for j in range(ny):
            if not active[i, j] or zero[i, j]:
                out[i, j] = 0.0
                continue
            jm, jp, jm2, jp2 = max(j - 1, 0), min(j + 1, ny - 1), max(j - 2, 0), min(j + 2, ny - 1)
            p = psi[i, j]
            c = psi[ip, j] - 2.0 * p + psi[im, j]
            cm = p - 2.0 * psi[im, j] + psi[im2, j]
            cp = psi[ip2, j] - 2.0 * psi[ip, j] + p
            fxp, fxm, fyp, fym = frac[0, i, j], frac[1, i, j], frac[2, i, j], frac[3, i, j]
            a = (p / (fxm * h) + 0.5 * fxm * _minmod(c, cm) / h if fxm > 0.0
                 else (p - psi[im, j] + 0.5 * _M(cm, c)) / h)
            b = (-p / (fxp * h) - 0.5 * fxp * _minmod(c, cp) / h if fxp > 0.0
                 else (psi[ip, j] - p - 0.5 * _M(c, cp)) / h)
            c = psi[i, jp] - 2.0 * p + psi[i, jm]
            cm = p - 2.0 * psi[i, jm] + psi[i, jm2]
            cp = psi[i, jp2] - 2.0 * psi[i, jp] + p
            cc = (p / (fym * h) + 0.5 * fym * _minmod(c, cm) / h if fym > 0.0
                  else (p - psi[i, jm] + 0.5 * _M(cm, c)) / h)
            d = (-p / (fyp * h) - 0.5 * fyp * _minmod(c, cp) / h if fyp > 0.0
                 else (psi[i, jp] - p - 0.5 * _M(c, cp)) / h)
            s = S[i, j]
            if fxp > 0.0 or fxm > 0.0 or fyp > 0.0 or fym > 0.0:
                s = 1.0 if p > 0.0 else -1.0
            out[i, j] = s * (1.0 - _hamiltonian(a, b, cc, d, s))


@pytest.mark.parametrize("shape", ["circle", "ellipse"])
def test_compiled_iteration_equals_the_first_form(shape):
    """The second-order subcell iteration (nodes sorted once, Heun's stages as loops) gives the values of the
    form it replaced (the right-hand side above, Heun with numpy temporaries), bitwise: a distorted distance
    with nodes exactly at 0 and a band that cuts the grid."""
    from numba import njit

    from fem_cell.levelset.reinit import _iterate_dmg, _setup_dmg

    rhs = njit(_rhs_dmg_reference)
    h, band, iterations, cfl = 0.05, 6.0, 14, 0.5
    X, Y = Grid.from_extent((-1.5, 1.5, -1.5, 1.5), h).mesh()
    d = circle_distance(X, Y, CENTER, 0.6) if shape == "circle" else ellipse_distance(X, Y, CENTER, 0.7, 0.4)
    psi0 = np.ascontiguousarray(d * (1.0 + 0.6 * np.sin(3 * X + 1) * np.cos(2 * Y)))
    psi0[np.abs(psi0) < 0.05 * h] = 0.0
    S, frac, zero, active = _setup_dmg(psi0, h, band)
    m = np.ones(psi0.shape)
    for k in range(4):
        m = np.minimum(m, np.where(frac[k] > 0.0, frac[k], 1.0))
    dtau = cfl * h * m
    psi = psi0.copy()
    l0, l1 = np.empty_like(psi), np.empty_like(psi)
    for _ in range(iterations):
        rhs(psi, S, frac, zero, active, h, l0)
        star = psi + dtau * l0
        rhs(star, S, frac, zero, active, h, l1)
        psi += 0.5 * dtau * (l0 + l1)
    assert zero.any() and not active.all()
    assert np.array_equal(_iterate_dmg(psi0, h, band, iterations, cfl), psi)
