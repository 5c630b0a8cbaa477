"""The map T and its iteration: fixed point from two starts, paper mode, fits, outputs, bad input."""

import json
import math

import numpy as np
import pytest

import fem_cell  # noqa: F401
from fem_cell.model import ModelParams
from fem_cell.scene import load_scene, scene_from_dict
from fem_cell.shapes import polygon_area, read_polygon_file
from fem_cell.traveling import TravelingSettings, iterate, run_traveling
from fem_cell.traveling.fits import CosineSeries, cosine_fit, polyfit_shift

from conftest import table_bound

PARAMS = ModelParams()
EPS = math.sqrt(np.finfo(float).eps)
COARSE = dict(mesh_size=0.05, n=400)
#: docs/traveling.md, ``python -m fem_cell.traveling.convergence --fit-noise``: mesh sizes and the rms over the
#: boundary dofs of (cosine fit / raw consistent flux - 1) at the fixed point (P1, mapped, n = 400).
FIT_NOISE = ((0.1, 0.07, 0.05, 0.035, 0.025), (3.247e-03, 3.041e-03, 4.102e-03, 1.248e-03, 1.181e-03))


@pytest.fixture(scope="module")
def two_starts():
    """Fixed-point mode on a coarse mesh from the paper's g = 1 + phi/pi and from g = 0.05 + 0.1 cos(phi)."""
    st = TravelingSettings(mode="fixed-point", tol=1e-8, **COARSE)
    a = iterate(PARAMS, st)
    b = iterate(PARAMS, st, g0=lambda p: 0.05 + 0.1 * np.cos(p))
    return st, a, b


def test_fixed_point_reaches_tolerance_from_two_starts(two_starts):
    st, a, b = two_starts
    for r in (a, b):
        assert r.converged, r.history[-1]
        # one more application of the map T from the answer, outside the loop: it moves g, s0 and k by less
        # than the tolerance (with contraction ~0.05, by about 0.05 tol)
        again = iterate(PARAMS, TravelingSettings(mode="fixed-point", iterations=1, **COARSE), g0=r.g_next)
        gphi = np.linspace(0, math.pi, 181)
        g_star, Tg = r.g_next(gphi), again.g_next(gphi)
        assert np.max(np.abs(Tg - g_star)) <= st.tol * np.max(np.abs(g_star))
        assert abs(again.s0 / r.s0 - 1) <= 10 * st.tol and abs(again.k / r.k - 1) <= 10 * st.tol
    # the same fixed point: with contraction c per step the distance to it is <= tol c/(1-c) per start
    for key in ("s0", "k", "area"):
        va, vb = getattr(a, key), getattr(b, key)
        assert abs(va - vb) <= 2 * st.tol * abs(va), (key, va, vb)
    gphi = np.linspace(0, math.pi, 101)
    assert np.max(np.abs(a.g(gphi) - b.g(gphi))) <= 2 * st.tol * np.max(np.abs(a.g(gphi)))


@pytest.fixture(scope="module")
def spectrum(two_starts):
    """The eigenvalues of DT_h at the fixed point: one difference Jacobian of F = T_h - I (the continuation's
    Newton, an independent route to the linearised map: 10 evaluations of T_h on the same mesh size)."""
    from fem_cell.traveling.fixedpoint_map import FixedPointMap
    from fem_cell.traveling.newton import newton_fixed_point

    _, a, _ = two_starts
    new = newton_fixed_point(FixedPointMap(PARAMS, TravelingSettings(mode="fixed-point", **COARSE)), a.g_next.a,
                             tol=0.0, max_it=1)
    return np.linalg.eigvals(new.jacobian + np.eye(len(new.a)))


def test_fixed_point_contracts(two_starts, spectrum):
    """Picard iteration near its fixed point is the power method of DT_h: the residual ratios tend to the
    spectral radius rho(DT_h), by a factor |lambda_2 / lambda_1| per step (measured: rho = 0.0501 from the
    mode lambda = -0.0501, the next |lambda| 0.026; ratios 0.0505, 0.0504, 0.0501, ...). So the last ratio
    is rho to 2 % (after five steps (0.026/0.05)^5 = 4 % of a subdominant part that starts below half), and
    no ratio is above rho by more than the first step's 2 % of that part."""
    _, a, _ = two_starts
    rho = float(np.abs(spectrum).max())
    c = [r["contraction"] for r in a.history[2:]]
    assert rho < 1 and c[-1] == pytest.approx(rho, rel=0.02), (rho, c)
    assert max(c) <= 1.02 * rho, (rho, c)


def test_fixed_point_is_a_fixed_point(two_starts):
    """At the end, T(g) = g and k cos(phi) = V_n with g = the smoothed flux of the last field step."""
    _, a, _ = two_starts
    gphi = np.linspace(0, math.pi, 201)
    assert np.max(np.abs(a.g_next(gphi) - a.g(gphi))) <= 1e-8 * np.max(a.g(gphi))
    # the smooth fit stays close to the raw consistent flux it was fitted to: their difference is the raw flux's
    # pointwise P1 error, bounded by the fitted model of its measured table over the mesh size (docs/traveling.md,
    # ``python -m fem_cell.traveling.convergence --fit-noise``, n = 400: rms at h = 0.1 ... 0.025, order 0.84)
    rel = a.g_next(a.raw_phi) / a.raw_grad - 1.0
    rms, bound = np.sqrt(np.mean(rel**2)), table_bound(*FIT_NOISE, COARSE["mesh_size"])
    assert rms < bound, (rms, bound)


def test_paper_mode_applies_the_shift():
    st = TravelingSettings(mode="paper", iterations=3, **COARSE)
    r = iterate(PARAMS, st)
    assert len(r.history) == 3
    assert not r.converged  # 3 of the paper's iterations do not reach its fixed point (residual ~1e-2)
    assert r.history[-1]["residual"] > st.tol
    # (4.4) against the raw flux of the last field step, fitted here by numpy: g = fit - (adjust - 1)/10 min(flux)
    shift = 0.45 * r.raw_grad.min()
    fit = np.polynomial.Polynomial.fit(r.raw_phi, r.raw_grad, st.fit_degree)
    x = np.linspace(0, math.pi, 101)
    assert np.max(np.abs(r.g_next(x) - (fit(x) - shift))) <= 1e-8 * np.abs(r.raw_grad).max()
    # the shift lowers g, so the paper's cell is larger than the fixed point's (measured: 0.515 vs 0.493)
    fp = iterate(PARAMS, TravelingSettings(mode="fixed-point", iterations=3, **COARSE))
    assert r.area > fp.area


def test_cosine_fit_reproduces_a_cosine_series():
    a = np.array([0.3, -0.1, 0.02, 0.005])
    phi = np.linspace(0, math.pi, 50) ** 1.3 / math.pi**0.3  # uneven points
    fit = cosine_fit(phi, CosineSeries(a)(phi), np.random.default_rng(1).uniform(0.5, 2, 50), modes=6)
    assert np.allclose(fit.a[:4], a, atol=EPS) and np.allclose(fit.a[4:], 0, atol=EPS)
    # even about 0 and pi
    x = np.linspace(0, math.pi, 7)
    assert np.allclose(fit(-x), fit(x)) and np.allclose(fit(2 * math.pi - x), fit(x))


def test_polyfit_shift_reproduces_a_degree_12_polynomial():
    rng = np.random.default_rng(2)
    coef = rng.normal(size=13) * 0.1 ** np.arange(13)
    phi = np.linspace(0, math.pi, 400)
    vals = np.polynomial.polynomial.polyval(phi, coef) + 1.0
    g, shift = polyfit_shift(phi, vals, 12, adjust=5.5)
    assert shift == pytest.approx(0.45 * vals.min(), rel=1e-14)
    assert np.max(np.abs(g(phi) + shift - vals)) < 1e3 * EPS * np.abs(vals).max()
    g1, s1 = polyfit_shift(phi, vals, 12, adjust=1.0)  # adjust = 1: no shift
    assert s1 == 0.0


def test_fit_bad_input():
    with pytest.raises(ValueError, match="fold"):
        cosine_fit(np.array([0.0, 4.0]), np.array([1.0, 1.0]))
    with pytest.raises(ValueError, match="same length"):
        polyfit_shift(np.array([0.0, 1.0]), np.array([1.0]))
    with pytest.raises(ValueError, match="modes"):
        cosine_fit(np.array([0.0, 1.0]), np.array([1.0, 1.0]), modes=0)


@pytest.mark.parametrize("bad, match", [(dict(mode="newton"), "mode"), (dict(damping=0.0), "damping"),
                                        (dict(curved=True, degree=1), "curved"), (dict(mesher="x"), "mesher"),
                                        (dict(n=2), "n = 2")])
def test_settings_bad_input(bad, match):
    with pytest.raises(ValueError, match=match):
        TravelingSettings(**bad)


def test_run_traveling_outputs(tmp_path):
    """Every output is written; the boundary file starts a time-dependent scene."""
    scene = load_scene(None, ["traveling.mesh_size=0.06", "traveling.n=300", "traveling.iterations=3"])
    out = tmp_path / "tw"
    r = run_traveling(scene, mode="paper", out_dir=out)
    for name in ("summary.json", "history.csv", "b.xdmf", "b.h5", "b_contour.png", "b_surface.png", "flux.png",
                 "boundary.txt", "boundary.vtu"):
        assert (out / name).is_file(), name
    summ = json.loads((out / "summary.json").read_text())
    for key in ("s0", "k", "area", "perimeter", "iterations", "residual_history", "settings"):
        assert key in summ
    assert summ["s0"] == pytest.approx(r.s0) and summ["iterations"] == 3 == len(summ["residual_history"])
    assert summ["settings"]["mesh_size"] == 0.06 and summ["settings"]["mode"] == "paper"
    poly = read_polygon_file(out / "boundary.txt")
    assert polygon_area(poly) == pytest.approx(r.area, rel=1e-4)
    s = scene_from_dict({"shape": {"kind": "polygon", "file": str(out / "boundary.txt"), "center": [0.0, 0.0]}})
    assert len(s.polygon) == len(poly)


def test_run_traveling_rejects_unknown_option():
    with pytest.raises(ValueError, match="unknown option"):
        run_traveling(None, mode="paper", out_dir=None, meshsize=0.1)


def _diff_rate(rows, key):
    """Least-squares order of the successive differences |q(h_i) - q(h_{i+1})| against h_i."""
    q = np.array([r[key] for r in rows])
    h = np.array([r["h"] for r in rows])
    d = np.abs(np.diff(q))
    return float(np.polyfit(np.log(h[:-1]), np.log(d), 1)[0]), d


#: d k = |k(h) - k(h/2)| at h = 0.04, 0.02, 0.01, P1 (docs/traveling.md, ``python -m
#: fem_cell.traveling.convergence --degree 1``, n = 2000).
DK_TABLE = {"fixed-point": (3.10e-04, 7.77e-05, 1.92e-05), "paper": (5.75e-03, 2.84e-03, 1.42e-03)}


@pytest.mark.parametrize("mode, expected", [
    ("fixed-point", 2.0),
    pytest.param("paper", 1.0, marks=pytest.mark.slow),  # 15 iterations per level: ~25 s
])
def test_mesh_convergence_p1(mode, expected):
    """s0, k, area against the mesh size (h = 0.08 ... 0.01, P1): fixed point order 2, paper mode order 1.

    Measured with n = 1000: d k = |k(h) - k(h/2)| ending at 7.8e-5 (fixed point, h = 0.02) and 2.8e-3
    (paper mode); the tables for h = 0.04 ... 0.005 are in docs/traveling.md. The finest difference of k is
    bounded by the fitted model of that table's d k column (:data:`DK_TABLE`) at h = 0.02.
    """
    from fem_cell.traveling.convergence import STUDY_TOL, study

    rows = study(mode, [0.08, 0.04, 0.02, 0.01], degree=1, n=1000, tol=STUDY_TOL)
    for key in ("s0", "k", "area"):
        r, d = _diff_rate(rows, key)
        assert r >= expected - 0.2, f"{mode} {key}: observed order {r:.2f}, differences {d}"
    _, dk = _diff_rate(rows, "k")
    bound = table_bound((0.04, 0.02, 0.01), DK_TABLE[mode], 0.02)
    assert dk[-1] < bound, (dk, bound)


#: d k = |k(h) - k(h/2)| at h = 0.04, 0.02, 0.01, P2 curved (docs/traveling.md, ``python -m
#: fem_cell.traveling.convergence --degree 2``, n = 2000).
DK_P2 = (3.31e-08, 2.07e-09, 1.27e-10)


@pytest.mark.slow
def test_mesh_convergence_p2_curved_fixed_point():
    """P2 on curved meshes: the fixed point converges at (measured) order 4 in s0, k, area; the finest difference
    of k (h = 0.02 against 0.01) below the fitted model of the measured d k column (:data:`DK_P2`)."""
    from fem_cell.traveling.convergence import study

    rows = study("fixed-point", [0.08, 0.04, 0.02, 0.01], degree=2, n=2000, tol=1e-11)
    for key in ("s0", "k", "area"):
        r, d = _diff_rate(rows, key)
        assert r >= 4.0 - 0.2, f"{key}: observed order {r:.2f}, differences {d}"
    _, dk = _diff_rate(rows, "k")
    bound = table_bound((0.04, 0.02, 0.01), DK_P2, 0.02)
    assert dk[-1] < bound, (dk, bound)


def test_run_traveling_quick_without_output():
    """quick = True (used by the long-time study): coarse, a few seconds; out_dir = None writes nothing."""
    r = run_traveling(None, mode="fixed-point", out_dir=None, quick=True)
    assert r.converged and r.settings.m == 40 and r.settings.n == 300
    # quick is within 1e-3 of the mesh limit: with order 2 in h (test_mesh_convergence_p1), the error of m = 40
    # is about 4/3 of its difference to m = 80
    fine = run_traveling(None, mode="fixed-point", out_dir=None, quick=True, m=80)
    for key in ("s0", "k", "area"):
        q, qf = getattr(r, key), getattr(fine, key)
        assert 4 / 3 * abs(q - qf) <= 1e-3 * abs(qf), (key, q, qf)


@pytest.mark.parametrize("mode", ["paper", "fixed-point"])
def test_without_flux_term_the_answer_is_the_circle_of_g_zero(mode):
    from fem_cell.traveling import circle_solution

    p = PARAMS.with_(terms=("protrusion", "curvature"))
    r = iterate(p, TravelingSettings(mode=mode, iterations=3, **COARSE))
    s0, k = circle_solution(p, 0.0)
    assert r.s0 == pytest.approx(s0, rel=1e-10) and r.k == pytest.approx(k, rel=1e-9)
    assert r.area == pytest.approx(s0**2 / math.pi, rel=1e-9)


def test_damping_converges_to_the_same_fixed_point(two_starts, spectrum):
    """omega = 0.5: the damped map (1 - omega) I + omega T_h has the eigenvalues mu = 1 - omega + omega lambda.
    A residual made of several modes falls by a factor between the smallest and the largest |mu| per step
    (exactly so in the eigenbasis norm; the residual is a sup norm of g: 0.01 of margin). Measured: mu from
    0.475 (lambda = -0.0501, the mode the constant start excites most) to 0.513; ratios 0.4758 ... 0.4769,
    rising as the mu = 0.513 mode takes over. The same fixed point to within tol / (1 - max mu)."""
    st, a, _ = two_starts
    omega = 0.5
    r = iterate(PARAMS, TravelingSettings(mode="fixed-point", tol=1e-8, damping=omega, **COARSE),
                g0=lambda p: 0.2 + 0.0 * p)
    assert r.converged
    mu = np.abs(1 - omega + omega * spectrum)
    c = [h["contraction"] for h in r.history[3:]]
    assert mu.min() - 0.01 <= min(c) and max(c) <= mu.max() + 0.01, (mu, c)
    assert abs(r.s0 - a.s0) <= 2 * st.tol * a.s0 / (1 - max(c)) and abs(r.k - a.k) <= 4 * st.tol * a.k / (1 - max(c))
