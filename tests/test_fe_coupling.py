"""The time coupling of the FE step (``method.fe.coupling``): first order (Lie) and second order (Heun).

Orders in dt at fixed h, each from a time-step ladder at fixed grid and mesh, by the least-squares slope
of the differences between consecutive levels (self-convergence: the spatial error is the same on every
level and cancels). The measured tables are in ``docs/fe_solver.md`` (``python -m fem_cell.fe.verify
--time``; the settled state: ``benchmarks/bench_fe_coupling.py --settled``, whose order is lower).
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import table_bound
from fe_tables import TABLES
from fem_cell.fe.verify import (DISK_NSTEPS, TIME_DTS, TIME_REINIT_EVERY, flux_free_circle_dt, moving_disk_errors,
                                observed_rate)


def _xc_order(runs):
    dts = [r.dt for r in runs]
    return observed_rate(dts[1:], [abs(b.xc - a.xc) for a, b in zip(runs, runs[1:])])


def test_flux_free_circle_second_order_in_dt():
    """Heun for the whole step: the centroid converges at order >= 2 in dt (measured 3.5 over dt = 4e-3 ..
    5e-4 at h = 1/30: the differences 1.8e-4, 2.1e-5, 1.4e-6 fall faster than dt^2). The radius's time error
    is below the contour's grid-scale noise at this h, and the errors against the ODE at the finest dt are the
    O(h^2) spatial error that every level shares: all three are bounded by the fitted model of the same ladder
    measured at h = 1/15 ... 1/45 (``tests/fe_tables.py``, ``python -m fem_cell.fe.verify --time-h``)."""
    h = 1 / 30
    runs = flux_free_circle_dt(h, TIME_DTS, "second", reinit_every=TIME_REINIT_EVERY)
    rate = _xc_order(runs)
    assert rate >= 2 - 0.2, f"second-order coupling: xc order in dt {rate:.2f}; {runs}"
    hs, cols = TABLES["flux-free circle dt ladder"]
    measured = {"dR_max": max(abs(b.R - a.R) for a, b in zip(runs, runs[1:])),
                "err_R": abs(runs[-1].err_R), "err_xc": abs(runs[-1].err_xc)}
    for key, value in measured.items():
        bound = table_bound(hs, cols[key], h)
        assert value < bound, f"{key} {value:.3e} >= {bound:.3e} at h = 1/30; {runs}"


@pytest.mark.slow
def test_flux_free_circle_first_order_in_dt():
    """The Lie coupling (the speed of t^n over the whole step) is first order in dt: measured 1.04."""
    runs = flux_free_circle_dt(1 / 30, TIME_DTS, "first", reinit_every=TIME_REINIT_EVERY)
    rate = _xc_order(runs)
    assert 1 - 0.2 <= rate <= 1 + 0.3, f"first-order coupling: xc order in dt {rate:.2f}; {runs}"


@pytest.mark.slow
@pytest.mark.parametrize("scheme, order", [("bdf2", 2), ("bdf1", 1)])
def test_moving_disk_order_in_dt(scheme, order, meshes_dir):
    """The exact shrinking disk, P2 on curved meshes of size 0.05 built on R(t_{n+1}) every step (the b solve
    of the second-order coupling: BDF2 on the geometry at the new time level), dt = 0.2/4 ... 0.2/32.
    Measured rates in dt (meshes of meshes/disk.geo; docs/fe_solver.md, ``python -m fem_cell.fe.verify --time``):
    BDF2 b 2.06, flux integral 2.14; BDF1 0.95 and 0.90."""
    rows = [moving_disk_errors(0.05, n, 2, 2, scheme, geo=meshes_dir / "disk.geo", mesh_motion="remesh") for n in DISK_NSTEPS]
    dts = [0.2 / n for n in DISK_NSTEPS]
    for field in ("b_l2", "flux_int"):
        rate = observed_rate(dts, [getattr(r, field) for r in rows])
        assert rate >= order - 0.2, f"{scheme} {field}: rate in dt {rate:.2f}; {rows}"


#: docs/fe_solver.md, ``benchmarks/bench_fe_coupling.py --settled --couplings second --mesh-motion remesh
#: --dts 0.006 0.003 0.0015 0.00075``: the settled means' differences between consecutive dt, on the row of
#: the smaller dt.
SETTLED_DIFFS = ((0.003, 0.0015, 0.00075), {"area": (3.439e-03, 1.054e-03, 1.229e-04),
                                            "perimeter": (8.705e-03, 2.663e-03, 3.102e-04)})


@pytest.mark.slow
def test_settled_state_self_convergence_in_dt():
    """The circle in a following 3 x 3 window (h = 1/20, mesh 0.075) to T = 1.2, second-order coupling: the
    means of area and perimeter over t in [0.9, 1.2] at dt = 6e-3, 3e-3, 1.5e-3, remeshed every step. Measured
    (``benchmarks/bench_fe_coupling.py --settled --couplings second --mesh-motion remesh --dts ...``,
    docs/fe_solver.md): differences 3.4e-3, 1.1e-3 in area (order 1.71), then 1.2e-4 at dt = 7.5e-4 (order
    2.4 over the four levels: the first three are not asymptotic); asserted: 1.7 - 0.2 for the first three
    and, for the last difference, the fitted model of the ladder continued to dt = 7.5e-4
    (:data:`SETTLED_DIFFS`)."""
    import importlib.util

    from conftest import REPO

    spec = importlib.util.spec_from_file_location("bench_fe_coupling", REPO / "benchmarks" / "bench_fe_coupling.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    dts = (0.006, 0.003, 0.0015)
    means = []
    for dt in dts:
        out, _, _ = bench._run(bench.SETTLED + [f"time.dt={dt}", "method.fe.coupling=\"second\"",
                                                "method.fe.mesh_motion=\"remesh\""])  # as the table was measured
        means.append(bench._window_means(out / "diagnostics.csv"))
    table_dts, cols = SETTLED_DIFFS
    for k in ("area", "perimeter"):
        d = [abs(b[k] - a[k]) for a, b in zip(means, means[1:])]
        rate = observed_rate(dts[1:], d)
        assert rate >= 1.7 - 0.2, f"settled {k}: order in dt {rate:.2f}; differences {d}"
        bound = table_bound(table_dts, cols[k], dts[-1])
        assert d[-1] < bound, f"settled {k}: difference {d[-1]:.3e} >= {bound:.3e} at dt = {dts[-1]}; {means}"


def test_second_order_step_with_b_runs_and_resumes(tmp_path):
    """With the flux term: b by BDF2 on the predicted domain; the flux of the accepted b is kept for the next
    step's start and survives a checkpoint."""
    from fem_cell.fe import load_stepper, make_stepper
    from fem_cell.scene import scene_from_dict

    sc = scene_from_dict({"shape": {"kind": "circle", "radius": 0.5}, "grid": {"extent": [-1.0, 2.0, -1.0, 1.0],
                          "h": 1 / 20}, "time": {"T": 0.02},
                          # remeshed every step, as the balance table below was measured
                          "method": {"name": "fe", "fe": {"coupling": "second", "mesh_motion": "remesh"}},
                          "output": {"fields": False, "plots": False}})
    st = make_stepper(sc)
    assert st.solver.scheme == "bdf2"
    dt = st.suggested_dt()
    rows = []
    while st.t < 0.02 - 1e-12:
        st.advance(min(dt, 0.02 - st.t))
        rows.append(st.diagnostics())
    assert st.state.flux_start is not None and np.all(st.state.flux_start.values.values > 0)
    assert rows[-1]["flux_integral"] > 0 and rows[-1]["newton_its"] <= 4  # b < b0 inside: d b/d n > 0
    # dA/dt against the exact area rate averaged over the two stages (which carries the flux integral, ~0.75):
    # the fitted model of its table over h (``python -m fem_cell.fe.verify --balances``, second ladder, mesh = h)
    # max |area_balance| 6.644e-02, 3.273e-02, 2.759e-02, 2.364e-02 at h = 1/10, 1/14, 1/20, 1/28 (rate 0.95)
    bound = table_bound((1 / 10, 1 / 14, 1 / 20, 1 / 28), (6.644e-02, 3.273e-02, 2.759e-02, 2.364e-02), 1 / 20)
    assert max(abs(r["area_balance"]) for r in rows[1:]) < bound, (rows, bound)
    st.save_state(tmp_path / "ck.npz")
    st2 = load_stepper(sc, tmp_path / "ck.npz")
    assert np.array_equal(st2.state.flux_start.values.points, st.state.flux_start.values.points)
    np.testing.assert_array_equal(st2.state.flux_start.values.values, st.state.flux_start.values.values)
    # the resumed step is the uninterrupted run's next step (the kept flux starts it; gmsh is deterministic)
    st.advance(dt)
    st2.advance(dt)
    assert st2.t == st.t and st2.steps == st.steps
    np.testing.assert_allclose(st2.psi, st.psi, rtol=0, atol=1e-13)
    d, d2 = st.diagnostics(), st2.diagnostics()
    for key in ("area", "perimeter", "xc", "mass", "flux_integral"):
        assert d2[key] == pytest.approx(d[key], rel=1e-12, abs=1e-14), (key, d2[key], d[key])
