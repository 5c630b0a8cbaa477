"""Newton on the fixed-point equations of T, and continuation of the traveling domain in a parameter."""

import csv
import math

import numpy as np
import pytest

import fem_cell  # noqa: F401
from fem_cell.cli import main
from fem_cell.errors import SceneError, SolverFailure
from fem_cell.model import ModelParams
from fem_cell.traveling.branch import BranchPoint, end_reason, params_at, parse_range
from fem_cell.traveling.fits import CosineSeries
from fem_cell.traveling.fixedpoint import iterate
from fem_cell.traveling.fixedpoint_map import FixedPointMap
from fem_cell.traveling.newton import newton_fixed_point, start_point
from fem_cell.traveling.settings import TravelingSettings

from conftest import table_bound

PARAMS = ModelParams()
#: A coarse mesh: each evaluation of T_h costs ~0.1 s (the shooting dominates). L/h = 40.01 at beta = 5: the
#: number of boundary edges is then 40 for Picard (round(L/h) with hysteresis) and Newton (round(L/h)) alike.
COARSE = dict(mesh_size=0.0622, n=300)
COARSE_SET = ["--set", "traveling.mesh_size=0.0622", "--set", "traveling.n=300"]


@pytest.fixture(scope="module")
def picard_and_newton():
    """A fresh Picard solve to 1e-11 and Newton started from two Picard iterations, same discretisation."""
    pic = iterate(PARAMS, TravelingSettings(mode="fixed-point", tol=1e-11, **COARSE))
    start = iterate(PARAMS, TravelingSettings(mode="fixed-point", iterations=2, **COARSE))
    tmap = FixedPointMap(PARAMS, TravelingSettings(mode="fixed-point", **COARSE))
    new = newton_fixed_point(tmap, start.g_next.a, tol=1e-11)
    return pic, new


def test_newton_solution_is_the_picard_fixed_point(picard_and_newton):
    pic, new = picard_and_newton
    assert pic.converged and new.converged
    # Picard stops at a relative change 1e-11 with contraction 0.05: within ~1e-12 of the fixed point; the
    # shooting resolves (s0, k) to ~1e-11
    for key in ("s0", "k", "area"):
        a, b = getattr(pic.shape, key), getattr(new.shape, key)
        assert abs(a - b) <= 1e-9 * abs(a), (key, a, b)
    phi = np.linspace(0, math.pi, 91)
    assert np.max(np.abs(pic.g(phi) - CosineSeries(new.a)(phi))) <= 1e-9 * pic.g(phi).max()


def test_newton_converges_quadratically(picard_and_newton):
    """r_{k+1} <= C r_k^2 (measured C = 4e-3) down to the floor set by the difference Jacobian and the noise of
    T_h (measured 1e-13 .. 2e-12), far faster than Picard's factor 0.05."""
    _, new = picard_and_newton
    r = new.residuals
    floor = 1e-11
    msg = f"residuals {r}"
    assert len(r) >= 3 and r[0] > 1e-3, msg  # a real start, two Picard steps from the paper's g
    assert r[1] <= 10.0 * r[0] ** 2 and r[1] / r[0] < 1e-2, msg
    assert r[2] <= 10.0 * r[1] ** 2 + floor, msg
    assert r[-1] <= floor and len(r) <= 4, msg


def test_jacobian_spectral_radius_is_picards_contraction(picard_and_newton):
    """The spectral radius of DT_h from Newton's difference Jacobian against the contraction factor that Picard
    iteration measures (residual ratios, an independent estimate of the same number): measured 0.05007 vs the
    median 0.05013 (0.12 %). The ratios from the fourth on scatter by 0.6 % until the residual nears the noise of
    T_h (1e-13 .. 2e-12: the ratio into 9e-12 is 0.0515, the last, dropped, 0.12), so 2 %."""
    pic, new = picard_and_newton
    c = [rec["contraction"] for rec in pic.history[3:-1]]
    assert new.contraction == pytest.approx(np.median(c), rel=0.02), (new.contraction, c)


def test_parse_range_and_params():
    assert parse_range("beta=1:20") == ("beta", 1.0, 20.0)
    assert parse_range("model.C2=0.5:2") == ("C2", 0.5, 2.0)
    for bad, words in (("foo=1:2", "unknown key"), ("beta=3:1", "A < B"), ("beta=2:2", "A < B"),
                       ("beta=1", "KEY=A:B"), ("beta=a:2", "numbers"), ("beta=0:2", "positive")):
        with pytest.raises(SceneError, match=words):
            parse_range(bad)
    p = params_at(PARAMS, "beta", 10.0)
    assert p.beta == 10.0 and p.Vd == pytest.approx(20.0 / math.pi**2)  # the paper's tie Vd = 2 beta/pi^2
    p = params_at(PARAMS.with_(Vd=0.3), "beta", 10.0)
    assert p.Vd == 0.3  # an explicit Vd stays
    assert params_at(PARAMS, "C2", 2.0).Vd == PARAMS.Vd


@pytest.mark.parametrize("args, words", [
    (["--continue", "foo=1:2"], "unknown key 'foo'"),
    (["--continue", "beta=6:4"], "need A < B"),
    (["--continue", "beta=1:2", "--mode", "paper"], "--mode paper"),
    (["--points", "3"], "go with --continue"),
    (["--continue", "beta=4:6", "--points", "1"], "--points 1: must be an integer >= 2"),
    (["--continue", "beta=4:6", "--step", "0"], "--step 0: must be a number > 0"),
    (["--continue", "beta=4:6", "--set", 'model.terms=["protrusion", "flux"]'], "the traveling domain needs 'curvature'"),
])
def test_cli_bad_input_one_line_exit_2(args, words, capsys, tmp_path):
    assert main(["traveling", *args, "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err


def test_end_reasons():
    """The detectors for a shrinking cell and a self-touching boundary."""
    t = np.linspace(0, 2 * math.pi, 400, endpoint=False)
    circle = np.column_stack([np.cos(t), np.sin(t)])
    u = t + 0.5 * t[1]  # no vertex at the crossing
    eight = np.column_stack([np.sin(u), np.sin(u) * np.cos(u)])  # a figure eight: crosses itself at the origin
    pt = lambda poly, area: BranchPoint(1.0, 1.0, 1.0, area, 2.0, 1, 0.0, 0.0, np.zeros(2), poly, 0.1, 1, 0.0)  # noqa
    assert end_reason(pt(circle, 1.0), 1.0, 1e-3) is None
    assert "shrinks" in end_reason(pt(circle, 1e-4), 1.0, 1e-3)
    assert "touches itself" in end_reason(pt(eight, 1.0), 1.0, 1e-3)


@pytest.fixture(scope="module")
def branch_run(tmp_path_factory):
    """The CLI on beta = 4.8 .. 5.4 (4 points, 4 cosine modes: 5 evaluations of T per Newton update), with T
    made to fail beyond beta = 5.2: the branch must end there."""
    out = tmp_path_factory.mktemp("branch")
    real = FixedPointMap.__call__

    def failing(self, a, shape=None):
        if self.params.beta > 5.2 + 1e-9:
            raise SolverFailure("traveling shape step: (test) no solution")
        return real(self, a, shape)

    mp = pytest.MonkeyPatch()
    mp.setattr(FixedPointMap, "__call__", failing)
    try:
        rc = main(["traveling", "--continue", "beta=4.8:5.4", "--points", "4", *COARSE_SET, "--set", "traveling.modes=4",
                   "--stability", "--stability-edges", "31", "--out", str(out)])
    finally:
        mp.undo()
    return rc, out


def test_branch_outputs_and_end(branch_run, picard_and_newton, capsys):
    rc, out = branch_run
    assert rc == 0
    with (out / "branch.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0])[:8] == ["beta", "s0", "k", "area", "perimeter", "iterations", "residual", "contraction"]
    beta = [float(r["beta"]) for r in rows]
    # the last good point (5.2) is kept, nothing beyond it
    assert beta == pytest.approx([4.8, 5.0, 5.2]), beta
    assert all(float(r["residual"]) <= 1e-10 for r in rows)
    # beta = 5 on the branch is the fixed point of the fresh Picard solve (8 modes; the 4-mode truncation
    # changes s0 and k by less than 1e-9, docs/traveling.md)
    pic, _ = picard_and_newton
    assert float(rows[1]["s0"]) == pytest.approx(pic.s0, rel=1e-8)
    assert float(rows[1]["k"]) == pytest.approx(pic.k, rel=1e-8)
    # the secant predictor: the third point needs at most 2 Newton updates
    assert int(rows[2]["iterations"]) <= 2, rows
    # the stability columns: stable, the translations near 0, the leading other eigenvalues (mode 0 first)
    for r in rows:
        assert r["stable"] == "True"
        assert abs(float(r["lambda_translation_x"])) < 1e-3 * abs(float(r["lambda_1"]))
        assert abs(float(r["lambda_translation_y"])) < 1e-3 * abs(float(r["lambda_1"]))
        assert r["lambda_1_mode"] == "0e" and float(r["lambda_1"]) < 0
    s0 = [float(r["s0"]) for r in rows]
    assert s0[0] < s0[1] < s0[2]  # the cell grows with beta
    for name in ("branch.png", "shapes.png", "summary.json", "branch_shapes.npz"):
        assert (out / name).is_file(), name
    import json

    summary = json.loads((out / "summary.json").read_text())
    assert not summary["complete"] and "no solution beyond beta = 5.2" in summary["reason"]


#: docs/traveling.md ("Mesh convergence"), ``python -m fem_cell.traveling.convergence --degree 1`` and
#: ``--degree 2``: |P1 fixed point at h - the P2 curved one| (P2's converged digits: s0 1.24434497,
#: k 3.73941997, area 0.49286924, to 1e-9 from h = 0.04 on) at h = 0.04 ... 0.005, n = 2000.
P1_HS = (0.04, 0.02, 0.01, 0.005)
P1_ERRORS = {"s0": (7.630e-05, 1.907e-05, 4.73e-06, 1.18e-06), "k": (4.1308e-04, 1.0329e-04, 2.561e-05, 6.40e-06),
             "area": (6.045e-05, 1.512e-05, 3.75e-06, 9.4e-07)}


@pytest.mark.slow
def test_newton_equals_picard_at_the_default_mesh():
    """At the default settings (n = 2000, m = 210, P1): Newton from a few Picard steps against a fresh Picard
    solve, and both against an independent discretisation, the P2 curved fixed point at mesh 0.04 (within 1e-8
    of its mesh limit): within P1's measured mesh error at this h, the fitted model of :data:`P1_ERRORS`."""
    st = TravelingSettings(mode="fixed-point", tol=1e-11)
    pic = iterate(PARAMS, st)
    tmap = FixedPointMap(PARAMS, st)
    new = start_point(tmap, tol=1e-11)
    assert new.converged, new.residuals
    for key in ("s0", "k", "area"):
        assert getattr(new.shape, key) == pytest.approx(getattr(pic.shape, key), rel=1e-9), key
    p2 = iterate(PARAMS, TravelingSettings(mode="fixed-point", tol=1e-11, degree=2, curved=True, mesh_size=0.04))
    assert p2.converged
    for key, col in P1_ERRORS.items():
        err, bound = abs(getattr(new.shape, key) - getattr(p2.shape, key)), table_bound(P1_HS, col, pic.mesh_size)
        assert err < bound, (key, err, bound, pic.mesh_size)
