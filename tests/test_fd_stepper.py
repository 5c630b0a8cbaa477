"""The FD reference stepper: blow-up detection, a moving circle's order of convergence, checkpoints, the driver."""

import json

import fem_cell  # noqa: F401
import numpy as np
import pytest

from fem_cell.errors import SceneError, SolverFailure
from fem_cell.fd import load_stepper, make_stepper
from fem_cell.scene import load_scene, scene_from_dict

from conftest import TABLE_MARGIN, table_bound

B0 = 20.0


def circle_scene(N, T=0.01, **fd):
    return scene_from_dict({"shape": {"kind": "circle", "center": [0.0, 0.0], "n_points": 4000},
                            "grid": {"extent": [-1.0, 1.5, -1.0, 1.0], "h": 1.0 / N}, "time": {"T": T},
                            "method": {"name": "fd", "fd": fd}})


def run_steps(st, dt, n):
    for _ in range(n):
        st.advance(dt)


@pytest.mark.parametrize("k", [3.0, 2.0])
def test_blow_up_above_the_limit_is_caught(k):
    st = make_stepper(circle_scene(20))
    h = st.h
    dt = h * h / (k * B0)
    with pytest.raises(SolverFailure) as exc:
        run_steps(st, dt, 400)
    msg = str(exc.value)
    assert "dt <= h^2/(4 f b0)" in msg and f"{h * h / (4 * B0):.6g}" in msg and f"{dt:.6g}" in msg, msg
    assert exc.value.step is not None and exc.value.step < 400


def paper_dt_run(N: int):
    """The circle at h = 1/N and the paper's dt = h^2/(5 b0) to t = 0.01 (N^2 steps)."""
    st = make_stepper(circle_scene(N))
    dt = st.suggested_dt()
    run_steps(st, dt, int(round(0.01 / dt)))
    return st


#: ``python tests/test_fd_stepper.py paper-dt`` (docs/fd_reference.md): |q(h) - q(1/80)| of :func:`paper_dt_run`
#: at h = 1/N, N in :data:`PAPER_DT_NS`. The area converges at order ~2.5; xc's error changes sign between
#: h = 1/20 and 1/28 (not monotone), which the fitted model's scatter covers.
PAPER_DT_NS = (10, 14, 20, 28, 40)
PAPER_DT = {"xc": (9.347e-04, 6.044e-04, 3.784e-06, 1.529e-05, 2.049e-05),
            "area_subcell": (3.323e-03, 1.677e-03, 6.773e-04, 2.925e-04, 1.073e-04)}


def test_paper_dt_is_not_caught():
    st = paper_dt_run(20)
    assert st.suggested_dt() == pytest.approx(st.h**2 / (5 * B0)) and st.steps == 400
    assert st.b.max() <= B0 and np.isfinite(st.psi).all()
    d = st.diagnostics()
    # the cell moved forward and shrank as the model says: h = 1/20 and h = 1/40 at the same t = 0.01 differ by
    # at most the sum of their errors, each bounded by the fitted model of the measured table PAPER_DT (the sum
    # is 1.3 % of the motion and 6 % of the area change, so neither the initial nor a stalled state passes)
    fine = paper_dt_run(40)
    df = fine.diagnostics()
    assert fine.t == pytest.approx(st.t, rel=1e-12)
    hs = [1 / n for n in PAPER_DT_NS]
    for key, change in (("xc", df["xc"]), ("area_subcell", np.pi * 0.25 - df["area_subcell"])):
        bound = table_bound(hs, PAPER_DT[key], 1 / 20) + table_bound(hs, PAPER_DT[key], 1 / 40)
        assert bound < 0.1 * change, (key, bound, change)
        assert abs(d[key] - df[key]) < bound, (key, d[key], df[key], bound)


def test_full_flux_form_halves_the_default_dt():
    sc = circle_scene(20)
    sc = sc.with_changes(**{"model.flux_form": "full"})
    st = make_stepper(sc)
    assert st.suggested_dt() == pytest.approx(st.h**2 / (10 * B0))


def test_moving_circle_order_against_a_finer_grid():
    """A short run (T = 0.005) at h = 1/10, 1/20, 1/40 against h = 1/80, reinitialising at the same times.

    Expected order 2 for the sub-cell area, the contour perimeter and the paper's psi-weighted
    centroid (ENO2 level set, second-order measures; the first-order forward-difference |grad b|
    enters V only through a term ~0.25 beside O(1) terms). Measured (this test with -s, default
    [method.fd]): area 2.39, perimeter 2.40, xc 3.65 (against a reference that has an error of its
    own, so the last level looks better than it is). The area centroid's displacement agrees to
    ~1e-5 (0.1 %) at every level with no clean order over this range: only its bound is checked.
    The bounds at h = 1/40: the fitted model of the table of docs/fd_reference.md (this test with -s), and
    for xa, which does not converge over this range, the largest of its levels, both with the table margin.
    """
    T = 0.005
    res = {}
    for N in (10, 20, 40, 80):
        st = make_stepper(circle_scene(N, T=T, reinit_every=max(1, round(100 * (N / 30) ** 2))))
        n = int(round(T / st.suggested_dt()))
        run_steps(st, T / n, n)
        res[N] = st.diagnostics()
    hs = np.array([1 / 10, 1 / 20, 1 / 40])
    for key, expected in (("area_subcell", 2.0), ("perimeter_contour", 2.0), ("xc", 2.0)):
        errs = np.array([abs(res[N][key] - res[80][key]) for N in (10, 20, 40)])
        p = float(np.polyfit(np.log(hs), np.log(errs), 1)[0])
        print(f"{key}: errors {errs}, observed order {p:.2f}")
        assert p >= expected - 0.2, f"{key}: observed order {p:.2f} < {expected} - 0.2, errors {errs}"
        bound = table_bound(hs, MOVING_CIRCLE[key], hs[-1])
        assert errs[-1] < bound, f"{key}: error {errs[-1]:.3g} >= {bound:.3g} at h = 1/40"
    dxa = [abs(res[N]["xa"] - res[80]["xa"]) for N in (10, 20, 40)]
    print(f"xa: errors {dxa}")
    assert dxa[-1] < TABLE_MARGIN * max(MOVING_CIRCLE["xa"]), dxa


#: docs/fd_reference.md ("Verification of the moving run"), ``pytest tests/test_fd_stepper.py -k moving_circle -s``:
#: the differences from the h = 1/80 run at h = 1/10, 1/20, 1/40.
MOVING_CIRCLE = {"area_subcell": (4.45e-3, 9.35e-4, 1.62e-4), "perimeter_contour": (5.72e-3, 1.21e-3, 2.05e-4),
                 "xc": (9.98e-4, 1.78e-4, 6.32e-6), "xa": (1.57e-5, 1.48e-5, 7.09e-6)}


def test_checkpoint_round_trip(tmp_path):
    sc = circle_scene(20)
    st = make_stepper(sc)
    run_steps(st, st.suggested_dt(), 50)
    st.save_state(tmp_path / "ck.npz")
    st2 = load_stepper(sc, tmp_path / "ck.npz")
    assert st2.t == st.t and st2.steps == 50
    run_steps(st, st.suggested_dt(), 10)
    run_steps(st2, st2.suggested_dt(), 10)
    np.testing.assert_array_equal(st.psi, st2.psi)
    np.testing.assert_array_equal(st.b, st2.b)
    with pytest.raises(SceneError, match="grid"):
        load_stepper(circle_scene(10), tmp_path / "ck.npz")


def test_options_are_validated_by_the_scene():
    with pytest.raises(SceneError, match="method.fd.ghost"):
        circle_scene(20, ghost="quadratic")
    with pytest.raises(SceneError, match="method.fd.theta_min"):
        circle_scene(20, theta_min=1.5)


def window_differences(N: int):
    """The circle to T = 0.1 at h = 1/N in a 2.4 x 2.4 window that follows it, against the fixed 3.6 x 2.4 grid
    that holds the whole path: |differences| of (sub-cell area, area centroid x, y, contour perimeter), the
    largest |b difference| / b0 inside the cell on the common nodes, and the window's shift in cells."""
    from fem_cell.levelset.geometry import area_subcell, centroid_area, perimeter_contour

    def run(extent, follow):
        sc = scene_from_dict({"shape": {"kind": "circle", "center": [0.0, 0.0], "n_points": 4000},
                              "grid": {"extent": extent, "h": 1.0 / N, "follow": follow}, "time": {"T": 0.1},
                              "method": {"name": "fd"}})
        st = make_stepper(sc)
        dt = st.suggested_dt()
        while st.t < 0.1 - 1e-12:
            st.advance(min(dt, 0.1 - st.t))
        return st, np.array([area_subcell(st.psi, st.grid), *centroid_area(st.psi, st.grid),
                             perimeter_contour(st.psi, st.grid)])

    (win, mw), (fix, mf) = run([-1.2, 1.2, -1.2, 1.2], True), run([-1.2, 2.4, -1.2, 1.2], False)
    shift = round((win.grid.x0 + 1.2) * N)
    b_fix = fix.b[shift:shift + win.grid.nx]
    inside = win.psi < 0
    assert np.all(win.b[win.psi > 0.1] == B0)  # b0 outside the cell, in the window as on the fixed grid
    return np.abs(mw - mf), float(np.abs(win.b - b_fix)[inside].max() / B0), shift


#: ``python tests/test_fd_stepper.py window`` (docs/fd_reference.md): :func:`window_differences` at h = 1/N,
#: N in :data:`WINDOW_NS`; columns area, xc, yc, perimeter, b / b0.
WINDOW_NS = (10, 15, 20, 30)
WINDOW = {"area": (7.119e-06, 2.126e-06, 3.104e-05, 1.932e-05), "xc": (3.382e-06, 1.237e-06, 5.946e-06, 1.036e-05),
          "yc": (1.130e-06, 4.539e-07, 3.264e-05, 1.098e-05), "perimeter": (1.530e-05, 4.717e-06, 7.033e-05, 4.354e-05),
          "b": (1.218e-07, 1.521e-07, 1.023e-06, 1.548e-06)}


def test_following_window_matches_the_fixed_grid():
    """The circle to T = 0.1 (it moves 0.28, four cells) at h = 1/15 in a window that follows it, against the
    fixed grid that holds the whole path (:func:`window_differences`). The two differ only through what the
    window's edges cut off (1e-6 to 7e-5, not converging in h); each difference is bounded by the fitted model
    of its measured table over h (:data:`WINDOW`), 30x or more below the FD's own error at this h (its
    difference from h = 1/30 on the fixed grid: area 2.3e-3, xc 4.1e-4, yc 6.2e-4, perimeter 6.3e-3)."""
    diff, db, shift = window_differences(15)
    assert shift >= 3, "the window did not follow the cell"
    hs = [1 / n for n in WINDOW_NS]
    for key, value in zip(("area", "xc", "yc", "perimeter", "b"), (*diff, db)):
        bound = table_bound(hs, WINDOW[key], 1 / 15)
        assert value < bound, f"{key}: window - fixed {value:.3e} >= {bound:.3e} at h = 1/15"


@pytest.mark.parametrize("opts", [dict(ghost="linear", theta_min=0.5), dict(ghost="node"),
                                  dict(gradb_outside="b0"), dict(gradb_outside="zero"),
                                  dict(perimeter="contour")])
def test_alternatives_run_and_stay_close(opts):
    base = make_stepper(circle_scene(20))
    alt = make_stepper(circle_scene(20, **opts))
    dt = base.suggested_dt()
    run_steps(base, dt, 300)
    run_steps(alt, dt, 300)
    a, b = base.diagnostics(), alt.diagnostics()
    # measured (h = 1/20, 300 steps: the area moved by 2.0 %, xa by 0.019): relative differences 3e-5 ... 2.9e-3
    # in area and 6.8e-4 ... 8.1e-3 in xa over these options
    d_area, d_xa = abs(a["area_subcell"] / b["area_subcell"] - 1), abs(a["xa"] / b["xa"] - 1)
    assert d_area < 0.01 and d_xa < 0.05, (d_area, d_xa)
    assert max(d_area, d_xa) > 1e-8, "the option changed nothing: the run is the default run"


def reinit_drifts(N: int, steps: int = 20) -> tuple[float, float]:
    """The sub-cell area's drift over ``steps`` steps with a reinitialisation after each, sub-cell fix and plain
    smoothed-sign SSO (area not restored), each less the same steps' motion without reinitialisation."""
    # a frozen boundary (V = 0 is not available), so compare the change over the reinitialisations against the
    # same steps' motion: the motion is equal, the drift is not
    dt = make_stepper(circle_scene(N)).suggested_dt()

    def change(**fd):
        st = make_stepper(circle_scene(N, **fd))
        a0 = st.diagnostics()["area_subcell"]
        run_steps(st, dt, steps)
        return st.diagnostics()["area_subcell"] - a0

    da = change(reinit_every=1000)
    return tuple(abs(change(reinit_subcell=sub, reinit_preserve_area=False, reinit_every=1) - da)
                 for sub in ("second-order", "none"))


#: The drift table at h = 1/10 ... 1/40 (``python tests/test_fd_stepper.py``, docs/fd_reference.md): the ratio
#: of the sub-cell fix's drift to the plain SSO's per level.
DRIFT_NS = (10, 14, 20, 28, 40)
DRIFT_RATIOS = (1.822e-02, 2.267e-02, 3.075e-02, 2.426e-02, 2.096e-02)


def test_plain_reinit_drifts_more_than_subcell():
    """The smoothed-sign SSO without the sub-cell fix moves the zero contour at every call, the second-order fix
    much less: the ratio of the two drifts at h = 1/20 is bounded by the fitted model of the measured ratio table
    over h (:data:`DRIFT_RATIOS`, about 1/40 on every level)."""
    sub, plain = reinit_drifts(20)
    bound = table_bound([1 / n for n in DRIFT_NS], DRIFT_RATIOS, 1 / 20)
    assert sub < bound * plain, (sub, plain, bound)


def test_driver_run_writes_outputs(tmp_path):
    from fem_cell.timeloop import run

    sc = circle_scene(20, T=0.002).with_changes(**{"output.every": 0.001, "output.plots": False})
    summary = run(sc, make_stepper(sc), tmp_path, progress=False)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "ok" and s["method"] == "fd" and s["t"] == pytest.approx(0.002)
    assert (tmp_path / "diagnostics.csv").is_file()
    assert list((tmp_path / "fields").glob("fd_*.vti"))


def test_level_set_failure_is_not_blamed_on_ftcs():
    st = make_stepper(circle_scene(20))
    dt = st.suggested_dt()
    run_steps(st, dt, 5)
    st.psi[40, 20] = np.nan  # a level set gone bad (e.g. a violated advective CFL)
    with pytest.raises(SolverFailure, match="the level set blew up"):
        run_steps(st, dt, 3)


def test_balance_identities_converge():
    """dA/dt = A P - 2 pi C2 - int |grad b| ds and the b-mass identity hold in the limit h -> 0.

    The residuals (fem_cell.model.area_rate / mass_rate against centroid-free differences of the
    sub-cell area and the smoothed-Heaviside mass) are first order at best, through the paper's
    forward-difference |grad b|. Measured (circle, T = 0.02, h = 1/10, 1/20, 1/40):
    area 0.123, 0.080, 0.045 (order 0.73); mass 6.04, 3.19, 1.65 (order 0.94).
    """
    from fem_cell.io import read_diagnostics
    from fem_cell.studies.common import lsq_rate
    from fem_cell.timeloop import run
    import tempfile

    hs, ea, em = [1 / 10, 1 / 20, 1 / 40], [], []
    for h in hs:
        s = load_scene(None, [f"grid.h={h}", "method.name=fd", "time.T=0.02", "grid.extent=[-1.0,1.4,-1.0,1.0]",
                              "output.fields=false", "output.plots=false"])
        with tempfile.TemporaryDirectory() as d:
            run(s, make_stepper(s), d, progress=False)
            diag = read_diagnostics(f"{d}/diagnostics.csv")
        ea.append(np.abs(diag["area_balance"][1:]).max())
        em.append(np.abs(diag["mass_balance"][1:]).max())
    ra, rm = lsq_rate(hs, ea), lsq_rate(hs, em)
    # the finest level against the fitted model of the measured table above
    assert ra >= 0.73 - 0.2 and ea[-1] < table_bound(hs, (0.123, 0.080, 0.045), hs[-1]), (ra, ea)
    assert rm >= 0.94 - 0.2 and em[-1] < table_bound(hs, (6.04, 3.19, 1.65), hs[-1]), (rm, em)


def test_checkpoint_of_a_moved_window(tmp_path):
    """With grid.follow the checkpoint's grid is the moved window; a resumed run continues it exactly."""
    sc = circle_scene(20).with_changes(**{"grid.follow": True})  # the circle is 5 cells left of the centre
    st = make_stepper(sc)
    run_steps(st, st.suggested_dt(), 20)
    assert st.grid.x0 == pytest.approx(-1.25)
    st.save_state(tmp_path / "ck.npz")
    st2 = load_stepper(sc, tmp_path / "ck.npz")
    assert st2.grid == st.grid
    run_steps(st, st.suggested_dt(), 10)
    run_steps(st2, st2.suggested_dt(), 10)
    np.testing.assert_array_equal(st.psi, st2.psi)
    np.testing.assert_array_equal(st.b, st2.b)


def _drift_table() -> None:
    """Print the reinitialisation drift table of docs/fd_reference.md."""
    print("| h | drift sub-cell fix | drift plain SSO | ratio |\n|---|---|---|---|")
    for n in DRIFT_NS:
        sub, plain = reinit_drifts(n)
        print(f"| 1/{n} | {sub:.3e} | {plain:.3e} | {sub / plain:.3e} |", flush=True)


def _paper_dt_table() -> None:
    """Print :data:`PAPER_DT`: the circle at the paper's dt to t = 0.01, each level against h = 1/80."""
    res = {n: paper_dt_run(n).diagnostics() for n in (*PAPER_DT_NS, 80)}
    print("| h | xc | area_subcell | abs(xc - xc(1/80)) | abs(area - area(1/80)) |\n|---|---|---|---|---|")
    for n in PAPER_DT_NS:
        dx, da = abs(res[n]["xc"] - res[80]["xc"]), abs(res[n]["area_subcell"] - res[80]["area_subcell"])
        print(f"| 1/{n} | {res[n]['xc']:.6f} | {res[n]['area_subcell']:.6f} | {dx:.3e} | {da:.3e} |")
    print(f"| 1/80 | {res[80]['xc']:.6f} | {res[80]['area_subcell']:.6f} | | |")


def _window_table() -> None:
    """Print :data:`WINDOW`: the following window against the fixed grid at each h of :data:`WINDOW_NS`."""
    print("| h | area | xc | yc | perimeter | max abs(b_window - b_fixed) inside / b0 |\n|---|---|---|---|---|---|")
    for n in WINDOW_NS:
        d, db, _ = window_differences(n)
        print(f"| 1/{n} | " + " | ".join(f"{v:.3e}" for v in (*d, db)) + " |", flush=True)


if __name__ == "__main__":
    import sys

    tables = {"drift": _drift_table, "paper-dt": _paper_dt_table, "window": _window_table}
    for name in sys.argv[1:] or tables:
        tables[name]()
