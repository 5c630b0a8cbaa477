"""Study tools on exact data, and the studies themselves in their quick size."""

import math

import numpy as np
import pytest

from fem_cell.scene import load_scene
from fem_cell.studies import convergence, stability
from fem_cell.studies.common import WARM_UP, contour_distance, fit_extent, lsq_rate, richardson, warm_up

from conftest import table_bound


def test_richardson_recovers_limit_and_order():
    for p in (1.0, 2.0, 1.5):
        q = [3.0 + 0.7 * h**p for h in (0.1, 0.05, 0.025, 0.0125)]
        ref, order = richardson(q)
        assert ref == pytest.approx(3.0, abs=1e-12) and order == pytest.approx(p, abs=1e-9)
    ref, order = richardson([1.0, 1.2, 1.1])  # not monotone: no order, finest value
    assert ref == 1.1 and math.isnan(order)


def test_lsq_rate_exact_on_power_law():
    h = np.array([0.1, 0.05, 0.025])
    assert lsq_rate(h, 2.0 * h**2) == pytest.approx(2.0, abs=1e-12)


def test_contour_distance_of_concentric_circles():
    th = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    a = np.c_[np.cos(th), np.sin(th)]
    mean, hausdorff = contour_distance(a, 1.1 * a)
    # polygons inscribed in circles: distances are 0.1 up to the chord sag R(1 - cos(pi/400)) ~ 3e-5
    assert mean == pytest.approx(0.1, abs=1e-4) and hausdorff == pytest.approx(0.1, abs=1e-4)


def test_fit_extent_covers_path_on_grid_lines():
    s = load_scene()
    ext = fit_extent(s, 0.5)
    s0 = math.pi * 0.5
    assert ext[0] <= -0.75 and ext[1] >= 0.75 + 2 * 5 / s0**2 * 0.5 and ext[2] <= -0.75 and ext[3] >= 0.75
    for v, o in zip(ext, (-1.5, -1.5, -1.5, -1.5)):
        n = (v - o) / s.h
        assert abs(n - round(n)) < 1e-9  # on the scene's grid lines


@pytest.mark.fenics
def test_warm_up_runs_each_distinct_setting_once_coarse_and_short(tmp_path):
    """Settings that differ only in grid, mesh or CFL share one warm-up run; each run is on the coarse grid
    for the short time of ``WARM_UP`` (its scene.toml says so)."""
    import tomllib

    scene = load_scene(None, [])
    runs = [{"method.name": "fd", "grid.h": 1 / 15}, {"method.name": "fd", "grid.h": 1 / 30},
            {"method.name": "fd", "grid.h": 1 / 30, "method.fd.reinit_every": 50}]
    assert warm_up(scene, tmp_path, runs) == 2
    folders = sorted(tmp_path.glob("warm_up_*"))
    assert [f.name for f in folders] == ["warm_up_1", "warm_up_2"]
    for f in folders:
        saved = tomllib.loads((f / "scene.toml").read_text())
        assert saved["grid"]["h"] == WARM_UP["grid.h"] and saved["time"]["T"] == WARM_UP["time.T"]
        assert (f / "summary.json").exists()


#: ``pytest tests/test_studies.py -k convergence_quick -s``: the quick study's FD errors against its FE P1
#: reference at h = 1/10, 1/20, 1/40 (T = 0.01; the area moved by 0.0204 from the initial circle, xc by 0.0257).
QUICK_HS = (1 / 10, 1 / 20, 1 / 40)
QUICK_FD = {"area": (4.016e-03, 1.372e-03, 8.045e-04), "xc": (4.861e-05, 9.833e-05, 1.098e-04)}


def test_convergence_quick(tmp_path):
    res = convergence(load_scene(), tmp_path, quick=True)
    assert (tmp_path / "convergence.png").exists() and (tmp_path / "convergence.csv").exists()
    fams = {r["family"] for r in res["rows"]}
    assert fams == {"FD", "FE P1"} and all(r["status"] == "ok" for r in res["rows"])  # no family dropped out
    assert len(res["rows"]) == 6  # three levels each
    assert res["reference_family"] == "FE P1"
    # FD against the FE reference, two independent methods: the finest FD level within the fitted model of the
    # measured table QUICK_FD, a bound ten times below the motion itself (so neither method standing still,
    # nor moving the boundary a tenth too far or too little, passes); the full-size orders: docs/validation.md
    from fem_cell.shapes import polygon_area, polygon_centroid

    scene = load_scene()
    start = {"area": polygon_area(scene.polygon), "xc": polygon_centroid(scene.polygon)[0]}
    fd = [r for r in res["rows"] if r["family"] == "FD"]
    print({q: [f"{r[f'err_{q}']:.3e}" for r in fd] for q in QUICK_FD})
    for q, col in QUICK_FD.items():
        moved = abs(res["reference"][q] - start[q])
        bound = table_bound(QUICK_HS, col, QUICK_HS[-1])
        assert bound < 0.1 * moved and fd[-1][f"err_{q}"] < bound, (q, fd[-1][f"err_{q}"], bound, moved)


def test_stability_quick_classifies_ftcs_by_its_limit(tmp_path):
    res = stability(load_scene(), tmp_path, quick=True)
    fd = [r for r in res["rows"] if r["method"] == "fd"]
    # FTCS on b is stable below dt = h^2/(4 b0) and blows up above it (von Neumann; at the limit itself the
    # checkerboard mode is neutral, so factor 1.0 may go either way and is not asserted)
    assert all(r["class"] != "blown up" for r in fd if r["factor"] <= 0.8), fd
    assert all(r["class"] == "blown up" for r in fd if r["factor"] >= 1.33), fd
    # FE (semi-implicit and explicit curvature at h = 1/10, factors 0.5 and 8 of h^2/(4 C2)): none drops out,
    # none fails (b implicit), and a request above the advective CFL is cut to it, not taken (measured: dt 0.02
    # taken as 0.01; areas 0.40 % and 0.39 % off the smallest-dt runs, inside the 2 % of "stable")
    import importlib.util

    fe = [r for r in res["rows"] if r["method"] == "fe"]
    assert len(fe) == (4 if importlib.util.find_spec("dolfinx") else 0), fe
    for r in fe:
        assert r["status"] == "ok" and r["class"] == "stable", r
        assert r["dt_eff"] < r["dt"] if r["factor"] > 1 else r["dt_eff"] == pytest.approx(r["dt"]), r
    assert (tmp_path / "stability.png").exists()


@pytest.mark.fenics
def test_longtime_quick_runs_all_shapes_and_the_fixed_point(tmp_path):
    from fem_cell.studies import longtime

    res = longtime(load_scene(), tmp_path, quick=True)
    assert [r["shape"] for r in res["rows"]] == ["circle", "ellipse", "peanut", "petal"]
    assert all(r["status"] == "ok" and r["t"] == pytest.approx(0.02) for r in res["rows"])
    # the study reports the traveling domain's fixed point (its accuracy at m = 40 is checked against m = 80 in
    # tests/test_traveling_fixedpoint.py); here: the same fixed point as a direct solve, s0 = P / 2
    from fem_cell.traveling import run_traveling

    direct = run_traveling(load_scene(), mode="fixed-point", out_dir=None, quick=True)
    assert res["traveling"]["area"] == pytest.approx(direct.area, rel=1e-10)
    assert res["traveling"]["perimeter"] == pytest.approx(2 * direct.s0, rel=1e-10)
    assert res["traveling"]["k"] == pytest.approx(direct.k, rel=1e-10)
    assert (tmp_path / "longtime.png").exists()


def _write_series(path, t, **cols):
    import csv

    keys = ["t", *cols]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys)
        for i in range(len(t)):
            w.writerow([t[i], *(cols[k][i] for k in cols)])


def test_settled_state_is_exact_on_linear_data(tmp_path):
    """Time means and the least-squares speed are exact for data linear in t, on unequal steps."""
    import importlib

    wp = importlib.import_module("fem_cell.studies.work_precision")
    rng = np.random.default_rng(3)
    t = np.sort(np.r_[0.0, 2.0, rng.uniform(0, 2, 40)])
    area, perim, xc = 0.5 + 0.01 * t, 2.5 - 0.02 * t, 0.3 + 3.7 * t
    _write_series(tmp_path / "d.csv", t, area=area, perimeter=perim, xc=xc, yc=0 * t)
    st = wp.settled_state(tmp_path / "d.csv", "fe", 1.0)
    t1 = t[t >= 1.0]
    mid = 0.5 * (t1[0] + t1[-1])
    assert st["area"] == pytest.approx(0.5 + 0.01 * mid, rel=1e-13)
    assert st["perimeter"] == pytest.approx(2.5 - 0.02 * mid, rel=1e-13)
    assert st["speed"] == pytest.approx(3.7, rel=1e-12)
    with pytest.raises(ValueError, match="fewer than 3"):
        wp.settled_state(tmp_path / "d.csv", "fe", 5.0)


#: ``python tests/test_studies.py`` (docs/validation.md): the quick work-precision chart's runs (T = 0.6, settled
#: over t >= 0.4, the 3 x 3 following window) at h = 1/10 (the chart's level), 1/20, 1/30, FE mesh 1.5 h: each
#: family's largest relative error against the traveling domain (FE: the chart's remeshing with the recovered
#: transfer). Not converging to 0: at T = 0.6 the cell has not settled, and that part of the error does not shrink
#: with h. ``python tests/test_studies.py FAMILY ...`` re-measures some families only.
WORK_PRECISION_HS = (1 / 10, 1 / 20, 1 / 30)
WORK_PRECISION = {"FE P1 first order": (4.5099e-02, 1.7568e-02, 1.0777e-02),
                  "FE P1 second order": (8.7219e-03, 5.2143e-03, 5.7079e-03),
                  "FD": (4.3418e-02, 1.6031e-02, 1.1155e-02)}


def work_precision_errors(tmp_path, hs=WORK_PRECISION_HS, families=tuple(WORK_PRECISION)) -> dict[str, list[float]]:
    """The quick chart's ``families`` at each h of ``hs`` (the chart itself at h = 1/10): errors by family."""
    import importlib

    from fem_cell.studies.common import run_case, window_extent

    wp = importlib.import_module("fem_cell.studies.work_precision")
    scene = load_scene()
    base = scene.with_changes(**{"time.T": wp.QUICK_T, "grid.extent": window_extent(
        scene.with_changes(**{"grid.h": 0.1}), wp.WINDOW_HALF), "grid.follow": True, "output.every": wp.QUICK_T})
    ref = wp._traveling_reference(base, tmp_path, True)
    errs: dict[str, list[float]] = {}
    for family, method, _, settings in wp.settled_families(quick=True):
        if family not in families:
            continue
        for h in hs:
            over = {**settings, "grid.h": h, **({"method.fe.mesh_size": 1.5 * h} if method == "fe" else {})}
            label = f"{family}_{round(1 / h)}".replace(" ", "_")
            case = run_case(base, tmp_path / "runs", label, over)
            assert case.status == "ok", (family, h, case.message)
            st = wp.settled_state(tmp_path / "runs" / label / "diagnostics.csv", method, wp.QUICK_FROM)
            errs.setdefault(family, []).append(max(abs(st[q] / ref[q] - 1) for q in wp.SETTLED_QUANTITIES))
            print(family, f"h = 1/{round(1 / h)}", f"{errs[family][-1]:.4e}", flush=True)
    return errs


@pytest.mark.slow
def test_work_precision_quick_against_the_traveling_domain(tmp_path):
    """Quick chart (h = 1/10, T = 0.6): every run near the traveling domain, second order beats first.

    Each family's error is bounded by the fitted model of its measured table over h (:data:`WORK_PRECISION`),
    which a wrong area or speed reference (off by tens of percent) does not meet.
    """
    import importlib

    wp = importlib.import_module("fem_cell.studies.work_precision")
    res = wp.work_precision(load_scene(), tmp_path, quick=True)
    rows = {r["family"]: r for r in res["rows"]}
    assert set(rows) == set(WORK_PRECISION)
    for family, r in rows.items():
        bound = table_bound(WORK_PRECISION_HS, WORK_PRECISION[family], 0.1)
        assert r["status"] == "ok" and r["error"] < bound, (family, r, bound)
    assert rows["FE P1 second order"]["error"] < rows["FE P1 first order"]["error"]
    assert (tmp_path / "work_precision.png").exists() and (tmp_path / "work_precision.md").exists()


def test_work_precision_rejects_an_unknown_reference(tmp_path):
    from fem_cell.errors import SceneError
    from fem_cell.studies import work_precision

    with pytest.raises(SceneError, match="--reference 'nope' is not one of traveling, extrapolated"):
        work_precision(load_scene(), tmp_path, reference="nope")


if __name__ == "__main__":
    import tempfile
    from pathlib import Path

    import sys

    with tempfile.TemporaryDirectory() as d:
        table = work_precision_errors(Path(d), families=sys.argv[1:] or tuple(WORK_PRECISION))
    print("| family | " + " | ".join(f"h = 1/{round(1 / h)}" for h in WORK_PRECISION_HS) + " |")
    print("|---|" + "---|" * len(WORK_PRECISION_HS))
    for family, col in table.items():
        print(f"| {family} | " + " | ".join(f"{e:.4e}" for e in col) + " |")
