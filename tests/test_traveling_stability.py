"""Linear stability of the traveling domain in the moving frame: exact circle spectrum, translations, Jacobian."""

import math

import numpy as np
import pytest
import scipy.linalg

import fem_cell  # noqa: F401
from fem_cell.cli import main
from fem_cell.model import ModelParams
from fem_cell.traveling.classify import classify
from fem_cell.traveling.fixedpoint import iterate
from fem_cell.traveling.modes import MODES_N
from fem_cell.traveling.moving_frame import MovingFrameProblem
from fem_cell.traveling.settings import TravelingSettings
from fem_cell.traveling.shooting import solve_shape
from fem_cell.traveling.stability import spectrum

from conftest import table_bound

PARAMS = ModelParams()


@pytest.fixture(scope="module")
def circle_spectrum():
    """Without the flux term the traveling domain is the circle C2/R = A(P), k = B(P)."""
    p = ModelParams(terms=("protrusion", "curvature"))
    shape = solve_shape(lambda phi: 0.0 * np.asarray(phi), p, n=600)
    pr = MovingFrameProblem(p, shape, 0.1)
    return p, shape, pr, spectrum(pr)


def test_circle_spectrum_is_exact(circle_spectrum):
    """Normal displacement eps cos(n theta) of the circle: kappa changes by (n^2 - 1) eps/R^2 and (n = 0 only) the
    perimeter by 2 pi eps, so lambda_n = -C2 (n^2 - 1)/R^2 (n >= 1) and lambda_0 = C2/R^2 - 16 pi beta/P^3
    (A(P) = 4 beta/P^2 - Vd/2). The boundary geometry is spectral, so the only errors are the shape step
    (1e-11) and the central differences (delta^2): measured 1e-7 relative."""
    p, shape, pr, sp = circle_spectrum
    R, P = shape.s0 / math.pi, 2 * shape.s0
    assert pr.M >= 20
    for n in MODES_N:
        exact = p.C2 / R**2 - 16 * math.pi * p.beta / P**3 if n == 0 else -p.C2 * (n * n - 1) / R**2
        for par in (("even",) if n == 0 else ("even", "odd")):
            lam = sp.leading[(n, par)].eigenvalue
            assert abs(lam.imag) < 1e-6 * max(1.0, abs(exact))
            if n == 1:
                assert abs(lam.real) < 1e-5, (n, par, lam)
            else:
                assert lam.real == pytest.approx(exact, rel=1e-5), (n, par, lam, exact)
    assert sp.stable


def _real_basis(v1, v2):
    """An orthonormal real basis of span(v1, v2) when that span is real (two real eigenvectors, or v, conj v)."""
    X = np.column_stack([w / np.linalg.norm(w) for w in (v1.real, v1.imag, v2.real, v2.imag)
                         if np.linalg.norm(w) > 1e-12 * np.linalg.norm(v1)])
    U, s, _ = np.linalg.svd(X, full_matrices=False)
    assert s[2:].max(initial=0.0) < 1e-8 * s[0], s  # the span is real
    return U[:, :2]


def _relabelled(pr, values, vectors, pairs, basis):
    """classify() of the same spectrum with each double eigenvalue's eigenvectors replaced by ``basis(U, lam)``,
    ``U`` a real orthonormal basis of its eigenspace: ``(values, vectors)`` of the pair."""
    vals, vecs = values.copy(), vectors.copy()
    for i, j in pairs:
        U = _real_basis(vecs[:, i], vecs[:, j])
        lam = 0.5 * (values[i] + values[j]).real
        (vals[i], vals[j]), W = basis(U, lam)
        vecs[:, [i, j]] = W
    return [(m.label, m.eigenvalue) for m in classify(pr, vals, vecs)]


def test_labels_do_not_depend_on_the_eigenbasis(circle_spectrum):
    """The circle's modes n >= 1 are double eigenvalues (cos and sin; n = 1: the two translations), and which
    basis of each eigenspace the eigensolver returns is round-off. classify() of the same QZ spectrum with every
    pair's eigenvectors rotated (random angles), swapped, replaced by the complex pair u1 +- i u2 (eigenvalues
    lambda +- 1e-12 i, as QZ returns a round-off conjugate pair) or mixed by a random complex matrix gives the
    same labels and eigenvalues (to the rounding of the pair's mean), one even and one odd mode for each n, real
    eigenvalues."""
    p, shape, pr, _ = circle_spectrum
    R = shape.s0 / math.pi
    vals, vecs = scipy.linalg.eig(*(lambda A, B: (A, -B))(*pr.matrices()))
    order = np.argsort(-vals.real)
    vals, vecs = vals[order], vecs[:, order]
    pairs = []
    for n in range(1, 9):
        i, j = sorted(np.argsort(np.abs(vals + p.C2 * (n * n - 1) / R**2))[:2])
        pairs.append((i, j))
    rng = np.random.default_rng(7)

    def rotated(U, lam):
        t = rng.uniform(0.0, 2.0 * math.pi)
        return (lam, lam), U @ np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])

    def swapped(U, lam):
        return (lam, lam), U[:, ::-1]

    def complex_pair(U, lam):
        return (lam + 1e-12j, lam - 1e-12j), U @ np.array([[1.0, 1.0], [1j, -1j]])

    def mixed(U, lam):
        return (lam, lam), U @ (rng.normal(size=(2, 2)) + 1j * rng.normal(size=(2, 2)))

    ref = [(m.label, m.eigenvalue) for m in classify(pr, vals, vecs)]
    for k, (i, j) in enumerate(pairs, start=1):
        assert {ref[i][0], ref[j][0]} == {f"{k}e", f"{k}o"}, (k, ref[i], ref[j])
        assert ref[i][1] == ref[j][1] and ref[i][1].imag == 0.0, (k, ref[i], ref[j])
    for basis in (rotated, rotated, swapped, complex_pair, mixed, mixed):
        got = _relabelled(pr, vals, vecs, pairs, basis)
        assert [g[0] for g in got] == [r[0] for r in ref], basis.__name__
        assert np.allclose([g[1] for g in got], [r[1] for r in ref], rtol=1e-14, atol=0.0), basis.__name__


def test_a_complex_pair_keeps_its_eigenvalues(circle_spectrum):
    """A conjugate pair whose imaginary part is far above round-off (1e-3 lambda: a slow oscillation, not a double
    real eigenvalue) keeps its two eigenvalues; its eigenvectors v, conj v (here cos 2 theta +- i sin 2 theta)
    have the same even fraction, so the parities come from its real plane: cos is even, sin odd, the even mode
    gets the eigenvalue with positive imaginary part, in either order of the input."""
    p, shape, pr, _ = circle_spectrum
    lam = -3.0 * p.C2 / (shape.s0 / math.pi) ** 2
    th = pr.theta_b
    vals = np.array([lam - 1e-3j * abs(lam), lam + 1e-3j * abs(lam)])
    vecs = np.column_stack([np.cos(2 * th) + 1j * np.sin(2 * th), np.cos(2 * th) - 1j * np.sin(2 * th)])
    for order in ([0, 1], [1, 0]):
        modes = classify(pr, vals[order], vecs[:, order])
        assert [(m.label, m.eigenvalue, m.pairing) for m in modes] == [("2e", vals[1], "conjugate"),
                                                                        ("2o", vals[0], "conjugate")], order
        assert [m.even_fraction for m in modes] == pytest.approx([1.0, 0.0], abs=1e-12)


@pytest.fixture(scope="module")
def flux_problem():
    h = 0.08
    r = iterate(PARAMS, TravelingSettings(mode="fixed-point", mesh_size=h, n=600, tol=1e-10))
    pr = MovingFrameProblem(PARAMS, r.shape, h)
    return r, pr, spectrum(pr)


#: ``python tests/test_traveling_stability.py`` (docs/branch.md): over the mesh size h (n = 600, the fixture's
#: settings), the largest translation eigenvalue over |lambda_2| (order 2 down to h = 0.02; at 0.01, where the
#: spectrum is the shift-invert one, it is back at 5e-5) and the equilibrium residual's zeta part over k (order 0.8).
TRANSLATION_HS = (0.08, 0.04, 0.02, 0.01)
TRANSLATIONS = {"translation": (9.134e-05, 2.287e-05, 2.833e-06, 4.590e-05),
                "residual": (3.159e-04, 2.631e-04, 1.086e-04, 6.480e-05)}


def test_translations_are_neutral_and_the_rest_decays(flux_problem):
    """With b responding: the two translations (mode 1 even = x, odd = y) are neutral up to the discretisation
    (at the fixture's h = 0.08: below the fitted model of :data:`TRANSLATIONS`, against lambda_2 = -18.6),
    every other mode decays."""
    _, pr, sp = flux_problem
    lam2 = sp.leading[(2, "even")].eigenvalue.real
    assert lam2 < -10
    assert {m.parity for m in sp.translations} == {"even", "odd"}
    bound = table_bound(TRANSLATION_HS, TRANSLATIONS["translation"], 0.08)
    for m in sp.translations:
        assert abs(m.eigenvalue) < bound * abs(lam2), (m, bound)
    assert sp.stable
    # every mode n = 0..8 (and both parities for n >= 1) is found, in order of n
    for n in MODES_N:
        assert (n, "even") in sp.leading and (n == 0 or (n, "odd") in sp.leading), n
    reals = [sp.leading[(n, "even")].eigenvalue.real for n in range(2, 9)]
    assert all(b < a for a, b in zip(reals, reals[1:])), reals
    # the cos and sin modes of each n are nearly degenerate on the nearly circular cell
    for n in range(2, 9):
        e, o = sp.leading[(n, "even")].eigenvalue, sp.leading[(n, "odd")].eigenvalue
        assert abs(e - o) <= 1e-2 * abs(e), (n, e, o)
    # the traveling domain is a steady state of the linearised problem's discretisation: its boundary rows up to
    # the discretisation (the fitted model of TRANSLATIONS), its b rows to round-off (the b it solved; 1.5e-13 to
    # 1.8e-13 at every h of the table, against b0 = 20)
    bound = table_bound(TRANSLATION_HS, TRANSLATIONS["residual"], 0.08)
    res_zeta, res_b = sp.equilibrium_residual[:2]
    assert res_zeta < bound * pr.k and res_b < 1e-9, (sp.equilibrium_residual, bound)


def test_b_columns_match_central_differences(flux_problem):
    """The b columns of E_u are the assembled Jacobian (interior and flux rows); E is quadratic in b, so central
    differences of the residual reproduce them to round-off."""
    _, pr, _ = flux_problem
    A, _ = pr.matrices()
    z, b = pr.base()
    zt, bd = np.zeros(pr.M), np.zeros(pr.n_int)
    rng = np.random.default_rng(1)
    for j in rng.choice(pr.n_int, 4, replace=False):
        e = np.zeros(pr.n_int)
        e[j] = 0.5
        col = (pr.residual(z, b + e, zt, bd) - pr.residual(z, b - e, zt, bd)) / 1.0
        assert np.allclose(col, A[:, pr.M + j], rtol=1e-8, atol=1e-9 * np.abs(A[:, pr.M + j]).max()), j


def test_difference_step_converges_at_second_order(flux_problem):
    """The zeta columns by central differences: the eigenvalues at delta = 1e-4 s0 and 1e-5 s0 differ from those
    at the default 1e-6 s0 by a factor 100 apart (order 2); at the default the delta^2 error is ~1e-8."""
    r, pr, sp = flux_problem
    far, near = spectrum(pr, delta=1e-4 * r.s0), spectrum(pr, delta=1e-5 * r.s0)
    for key in ((0, "even"), (2, "even"), (3, "odd"), (8, "even")):
        ref = sp.leading[key].eigenvalue.real
        d1, d2 = abs(far.leading[key].eigenvalue.real - ref), abs(near.leading[key].eigenvalue.real - ref)
        order = math.log10(d1 / d2)
        assert order >= 1.8 and d2 <= 1e-5 * abs(ref), (key, d1, d2, order)


def test_cli_stability(tmp_path, capsys):
    out = tmp_path / "st"
    rc = main(["traveling", "--stability", "--stability-edges", "31", "--set", "traveling.mesh_size=0.08",
               "--set", "traveling.n=400", "--set", "output.fields=false", "--set", "output.plots=false",
               "--out", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    for name in ("stability.csv", "stability.json", "spectrum.png"):
        assert (out / name).is_file()
    import csv
    import json

    summary = json.loads((out / "stability.json").read_text())
    # the verdict printed is the one written ("stable" alone would also match "unstable")
    assert summary["stable"] is True and f"; stable -> {out}/stability.csv" in text, text
    # and it is the written spectrum's: every eigenvalue but the two translations has a negative real part
    with (out / "stability.csv").open() as f:
        rows = list(csv.DictReader(f))
    trans = {complex(t["re"], t["im"]) for t in summary["translations"]}
    assert len(trans) == 2 and len(rows) == summary["size"], (summary["translations"], len(rows))
    rest = [float(r["re"]) for r in rows if complex(float(r["re"]), float(r["im"])) not in trans]
    assert len(rest) == len(rows) - 2 and max(rest) < 0, max(rest)
    # the printed table's mode-2 row is the written leading pair (6 significant digits)
    row = next(line for line in text.splitlines() if line.startswith("| 2 |"))
    printed = [float(v) for v in row.strip("|").split("|")[1:]]
    written = [summary["leading"][k]["re"] for k in ("2e", "2o")]
    assert printed == pytest.approx(written, rel=1e-5) and max(written) < -10, (printed, written)
    assert main(["traveling", "--stability", "--stability-edges", "5", "--set", "traveling.mesh_size=0.08",
                 "--set", "traveling.n=400", "--set", "output.fields=false", "--set", "output.plots=false",
                 "--out", str(out)]) == 2


@pytest.mark.slow
def test_fe_decay_rate_of_mode_2_matches_the_eigenvalue():
    """The time-dependent FE solver (following grid h = 1/30, mesh 0.05, dt = 5e-4) from the traveling domain
    plus 5 % of mode 2 (even): the decay rate of the perturbation (minus a control run) against lambda_2
    (measured -18.32 vs -18.635, 1.7 %; the issue asks for 10 %)."""
    from fem_cell.traveling.fixedpoint_map import FixedPointMap
    from fem_cell.traveling.newton import start_point
    from fem_cell.traveling.stability_check import verify_mode

    tr = iterate(PARAMS, TravelingSettings(mode="fixed-point", mesh_size=0.02, n=1000, tol=1e-10))
    base = start_point(FixedPointMap(PARAMS, TravelingSettings(mode="fixed-point", mesh_size=0.04, n=1000)), 1e-11)
    lam = spectrum(MovingFrameProblem(PARAMS, base.shape, 0.04)).leading[(2, "even")].eigenvalue.real
    r = verify_mode(tr.shape, PARAMS, 2, "even", 0.05, 3.5 / abs(lam) + 0.01, 5e-4, 1.0 / 30.0, 0.05)
    assert r["rate"] == pytest.approx(lam, rel=0.1), (r["rate"], lam, r["window"])


@pytest.mark.slow
def test_eigenvalues_converge_in_the_mesh_size():
    """h = 0.08, 0.04, 0.02, 0.01 (base: the fixed point of T_h on the same mesh). The boundary law uses the
    pointwise P1 flux, first order, so the expected order is 1 (measured: least-squares slope of the successive
    differences 1.34 for lambda_0 and 1.05 for lambda_2; about 2 on the three coarser levels; docs/branch.md)."""
    from fem_cell.traveling.fixedpoint_map import FixedPointMap
    from fem_cell.traveling.newton import start_point

    sizes = [0.08, 0.04, 0.02, 0.01]
    lam = {(0, "even"): [], (2, "even"): []}
    for h in sizes:
        base = start_point(FixedPointMap(PARAMS, TravelingSettings(mode="fixed-point", mesh_size=h, n=2000)), 1e-11)
        sp = spectrum(MovingFrameProblem(PARAMS, base.shape, h), count=30)
        for key in lam:
            lam[key].append(sp.leading[key].eigenvalue.real)
    for key, vals in lam.items():
        d = np.abs(np.diff(vals))
        order = np.polyfit(np.log(sizes[1:]), np.log(d), 1)[0]
        assert order >= 1.0 - 0.2, (key, vals, order)
        assert d[-1] <= 2e-4 * abs(vals[-1]), (key, vals)


def translation_table(sizes=(0.08, 0.04, 0.02, 0.01)) -> None:
    """Print :data:`TRANSLATIONS`: the translations' eigenvalues and the equilibrium residual over the mesh size."""
    print("| h | max abs(lambda_translation) / abs(lambda_2) | lambda_2 | residual zeta / k | residual b |")
    print("|---|---|---|---|---|")
    for h in sizes:
        r = iterate(PARAMS, TravelingSettings(mode="fixed-point", mesh_size=h, n=600, tol=1e-10))
        pr = MovingFrameProblem(PARAMS, r.shape, h)
        sp = spectrum(pr)
        lam2 = sp.leading[(2, "even")].eigenvalue.real
        tr = max(abs(m.eigenvalue) for m in sp.translations)
        print(f"| {h:g} | {tr / abs(lam2):.3e} | {lam2:.4f} | {sp.equilibrium_residual[0] / pr.k:.3e} | "
              f"{sp.equilibrium_residual[1]:.3e} |", flush=True)


if __name__ == "__main__":
    translation_table()
