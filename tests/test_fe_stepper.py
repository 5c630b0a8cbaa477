"""The FE moving-boundary stepper: boundary fields, the flux-free circle ODE, balances, failures, outputs."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from fem_cell.errors import SceneError, SolverFailure
from fem_cell.fe import make_stepper
from fem_cell.fe.stepper import boundary_geometry
from fem_cell.fe.verify import PAPER_LEVEL_SET, flux_free_circle_errors, observed_rate
from fem_cell.levelset.distance import signed_distance
from fem_cell.levelset.grid import Grid
from fem_cell.scene import scene_from_dict

from conftest import table_bound

#: The grid spacings of the balance table (``python -m fem_cell.fe.verify --balances``, first ladder).
HS_BALANCE = (1 / 15, 1 / 20, 1 / 30, 1 / 45)


def _scene(h=1 / 30, T=0.05, terms=("protrusion", "curvature", "flux"), fe=None, extent=(-1.0, 2.0, -1.0, 1.0),
           radius=0.5):
    """The circle; FE with the first-order coupling, remeshed every step, unless ``fe`` says otherwise: backward
    Euler on a fixed mesh keeps the discrete mass identity that the balance checks below rely on, and each
    step's transfer is what their excess measures."""
    return scene_from_dict({
        "model": {"terms": list(terms)}, "shape": {"kind": "circle", "radius": radius},
        "grid": {"extent": list(extent), "h": h}, "time": {"T": T},
        "method": {"name": "fe", "fe": {"coupling": "first", "mesh_motion": "remesh", **(fe or {})}},
        "output": {"fields": True, "plots": False}})


def _run(st, T):
    dt = st.suggested_dt()
    while st.t < T - 1e-12:
        st.advance(min(dt, T - st.t))
    return st


def boundary_geometry_errors(hs) -> tuple[list[float], list[float]]:
    """Max errors of phi (radians) and kappa from the grid distance of a circle R = 0.5 at 97 points on it."""
    R = 0.5
    th = np.linspace(0, 2 * np.pi, 97, endpoint=False) + 0.1
    pts = R * np.column_stack([np.cos(th), np.sin(th)])
    e_phi, e_kap = [], []
    for h in hs:
        g = Grid.from_extent((-1, 1, -1, 1), h)
        X, Y = g.mesh()
        phi, kap = boundary_geometry(np.hypot(X, Y) - R, g, pts)
        e_phi.append(float(np.abs(np.angle(np.exp(1j * (phi - th)))).max()))
        e_kap.append(float(np.abs(kap - 1 / R).max()))
    return e_phi, e_kap


#: ``python tests/test_fe_stepper.py geometry``: :func:`boundary_geometry_errors` at h = 1/10 ... 1/160.
GEOMETRY_HS = (1 / 10, 1 / 20, 1 / 40, 1 / 80, 1 / 160)
GEOMETRY = {"phi": (4.999e-03, 2.097e-03, 5.131e-04, 1.339e-04, 3.094e-05),
            "kappa": (2.552e-02, 7.042e-03, 1.808e-03, 4.625e-04, 1.123e-04)}


def test_boundary_geometry_second_order():
    """phi and kappa from psi at points on a circle: bilinear interpolation of second-order grid fields; the
    finest level below the fitted model of the measured table :data:`GEOMETRY`."""
    hs = GEOMETRY_HS[1:]
    for name, errs in zip(("phi", "kappa"), boundary_geometry_errors(hs)):
        rate = observed_rate(hs, errs)
        assert rate >= 2 - 0.2, f"{name}: observed rate {rate:.2f}, errors {errs}"
        bound = table_bound(GEOMETRY_HS, GEOMETRY[name], hs[-1])
        assert errs[-1] < bound, (name, errs, bound)


def test_boundary_geometry_is_the_interpolated_grid_fields():
    """The compiled evaluation at the points equals the grid fields of ``normals`` and ``curvature`` on the
    points' block, interpolated by ``map_coordinates(order=1)`` (what it replaces), to round-off: a wavy
    non-distance psi, random points, some next to the grid edge (its linear ghost nodes)."""
    from scipy.ndimage import map_coordinates

    from fem_cell.levelset.geometry import curvature, normals

    g = Grid.from_extent((-1, 1, -1, 1), 1 / 20)
    X, Y = g.mesh()
    psi = (X / 0.7) ** 2 + (Y / 0.5) ** 2 - 1 + 0.1 * np.sin(5 * X) * np.cos(3 * Y)
    rng = np.random.default_rng(7)
    for pts in (rng.uniform(-0.6, 0.6, (200, 2)), rng.uniform(-1, 1, (200, 2))):
        phi, kap = boundary_geometry(psi, g, pts)
        c = np.vstack([(pts[:, 0] - g.x0) / g.h, (pts[:, 1] - g.y0) / g.h])
        lo = np.maximum(np.floor(c.min(axis=1)).astype(int) - 2, 0)
        hi = np.minimum(np.floor(c.max(axis=1)).astype(int) + 4, g.shape)
        block = psi[lo[0]:hi[0], lo[1]:hi[1]]
        c -= lo[:, None]
        nx_, ny_ = normals(block, g.h)
        ref_phi = np.arctan2(map_coordinates(ny_, c, order=1, mode="nearest"),
                             map_coordinates(nx_, c, order=1, mode="nearest"))
        ref_kap = map_coordinates(curvature(block, g.h), c, order=1, mode="nearest")
        assert np.abs(phi - ref_phi).max() < 1e-13
        assert np.abs(kap - ref_kap).max() < 1e-12 * np.abs(ref_kap).max()


def test_flux_free_circle_follows_the_ode():
    """terms without "flux": the circle stays a circle with R' = A - C2/R, xc' = B (b not solved).

    dt = cfl h / max|V|, boundary sampled at 1.5 h; R from the area of the boundary spline. With the paper's
    level set (ENO2 transport, linear contour roots, the speed read linearly along the boundary, three-point
    curvature, the sub-cell area reinitialisation) xc converges at second order (measured 1.84 over these
    levels) and R faster (3.3). The default level set errs less than that from h = 1/27 on, but its errors are
    not monotone in h (R 1.0e-5 ... 5.7e-5, xc 1.6e-5 ... 1.2e-4 over h = 1/27 ... 1/60; at h = 1/12 and 1/18
    it errs more in xc, up to 3.4x, a time error at cfl 0.5 that the linear read-out's slowing offset). Each is
    bounded at every level by the fitted model of its own table (docs/fe_solver.md: ``python -m
    fem_cell.fe.verify --circle-only --quick [--paper-level-set]``, h = 1/12 ... 1/60)."""
    hs = [1 / 18, 1 / 27, 1 / 40, 1 / 60]
    table_h = (1 / 12, 1 / 18, 1 / 27, 1 / 40, 1 / 60)
    tables = {  # level set: (err R, err xc) columns
        "paper": ((1.727e-03, 7.314e-04, 2.140e-04, 5.431e-05, 1.273e-05),
                  (4.091e-04, 3.962e-04, 2.979e-04, 1.903e-04, 3.991e-05)),
        "default": ((9.181e-04, 3.086e-04, 1.030e-05, 5.663e-05, 3.619e-05),
                    (1.404e-03, 5.273e-04, 1.161e-04, 1.596e-05, 4.001e-05)),
    }
    for name, fe in (("paper", PAPER_LEVEL_SET), ("default", None)):
        res = [flux_free_circle_errors(h, T=0.2, fe=fe) for h in hs]
        eR, ex = [r[0] for r in res], [r[1] for r in res]
        if name == "paper":
            for q, e in (("xc", ex), ("R", eR)):
                rate = observed_rate(hs, e)
                assert rate >= 2 - 0.2, f"paper's level set, {q}: observed rate {rate:.2f}, errors {e}"
        for q, e, col in (("R", eR, tables[name][0]), ("xc", ex, tables[name][1])):
            for h, v in zip(hs, e):
                bound = table_bound(table_h, col, h)
                assert v < bound, f"{name} level set, {q} at h = 1/{round(1 / h)}: {v:.3e} >= {bound:.3e}"


@pytest.fixture(scope="module")
def short_run():
    st = make_stepper(_scene(1 / 30, 0.03))
    rows = [st.diagnostics()]
    dt = st.suggested_dt()
    while st.t < 0.03 - 1e-12:
        st.advance(min(dt, 0.03 - st.t))
        rows.append(st.diagnostics())
    return st, rows


def test_full_pipeline_balances(short_run):
    """The run-time balances of the short run (the first-order coupling, whose backward Euler on a fixed mesh keeps
    the mass identity; h = 1/30, mesh 0.05, T = 0.03), bounded by
    the fitted model of their table over h (``python -m fem_cell.fe.verify --balances``, first ladder;
    mesh = 1.5 h):

    h       max |area_balance|   max |transfer_excess| / M   flux_integral   cells ratio
    1/15    8.554e-02            2.912e-05                   0.727864        1.164
    1/20    7.399e-02            1.844e-05                   0.738186        1.118
    1/30    4.684e-02            8.751e-06                   0.736053        1.056
    1/45    2.050e-02            3.923e-06                   0.730006        1.044
    rate    1.30                 1.83
    (area: contour areas differenced over one step, without the steps that reinitialised psi; transfer:
    interpolation onto the new mesh, O(h^2))
    """
    st, rows = short_run
    last = rows[-1]
    assert last["newton_its"] <= 4
    # a mesher that meets its size target s makes a unit mesh: edges in [s / sqrt(2), sqrt(2) s] (see
    # test_fe_meshing), near-equilateral cells of area sqrt(3)/4 l^2, so cells x sqrt(3)/4 s^2 / area lies in
    # [1/2, 2] whatever the gmsh version
    ratio = last["cells"] * (math.sqrt(3) / 4 * st.opts.mesh_size**2) / st.solver.area
    assert 0.5 <= ratio <= 2.0, (last["cells"], ratio)
    # Backward Euler on a fixed mesh keeps the mass identity exactly (consistent flux), so the
    # residual of dM/dt is the transfer's excess mass over the step: mass_balance * dt = transfer_excess.
    excess = table_bound(HS_BALANCE, (2.912e-05, 1.844e-05, 8.751e-06, 3.923e-06), 1 / 30)
    for r in rows[2:]:
        assert abs(r["mass_balance"] * r["dt"] - r["transfer_excess"]) < 1e-8 * r["mass"], r
        assert abs(r["transfer_excess"]) < excess * r["mass"], (r, excess)
    # dA/dt = A P - 2 pi C2 - integral |grad b| ds (about -2): its residual checks the flux that moves the
    # boundary (the flux integral ~0.72 to the bound), the mass identity above the flux of the b solve
    dA = [r["area_balance"] for k, r in enumerate(rows) if k >= 2 and k % st.opts.reinit_every]
    bound = table_bound(HS_BALANCE, (8.554e-02, 7.399e-02, 4.684e-02, 2.050e-02), 1 / 30)
    assert max(abs(x) for x in dA) < bound, (dA, bound)
    # b < b0 inside (b is consumed at rate gamma), so d b/d n > 0 on the boundary
    assert last["flux_integral"] > 0
    assert np.all(np.isfinite([last[k] for k in ("area", "perimeter", "xc", "yc", "mass", "maxV")]))


def test_stage_times_cover_the_pipeline(short_run):
    st, _ = short_run
    times = st.stage_times()
    for k in ("contour", "mesh", "transfer", "newton", "flux", "boundary", "extension", "eno", "reinit", "output"):
        assert k in times
    for k in ("mesh", "transfer", "newton", "flux", "boundary", "extension", "eno"):
        assert times[k] > 0


def test_step_is_halved_when_the_cfl_asks():
    st = make_stepper(_scene())
    taken = st.advance(1.0)
    vmax = st.record.maxV
    assert taken < 0.01 and taken == pytest.approx(1.0 / 2 ** round(math.log2(1.0 / taken)))
    assert st.t == taken and st.steps == 1
    assert vmax > 0


def test_newton_failure_is_a_clear_solver_failure():
    st = make_stepper(_scene(fe={"newton_max_it": 1, "newton_rtol": 1e-14}))
    with pytest.raises(SolverFailure, match="Newton did not converge"):
        st.advance(st.suggested_dt())


def test_topology_change_is_reported():
    st = make_stepper(_scene(terms=("protrusion", "curvature")))
    X, Y = st.grid.mesh()
    st.state = replace(st.state, psi=np.minimum(np.hypot(X + 0.5, Y) - 0.3, np.hypot(X - 0.5, Y) - 0.3))
    with pytest.raises(SolverFailure, match="split into 2 pieces"):
        st.advance(st.suggested_dt())


def test_leaving_the_grid_is_reported():
    st = make_stepper(_scene(terms=("protrusion", "curvature")))
    st.state = replace(st.state, psi=signed_distance(st.grid, np.array([[1.5, -0.5], [2.5, -0.5], [2.5, 0.5],
                                                                         [1.5, 0.5]])))
    with pytest.raises(SolverFailure, match="edge of the grid"):
        st.advance(st.suggested_dt())


def test_fields_and_state_round_trip(short_run, tmp_path):
    from fem_cell.fe import load_stepper
    from fem_cell.io import iter_pvd

    st, _ = short_run
    f0 = st.write_fields(tmp_path, 0)
    f1 = st.write_fields(tmp_path, 1)
    assert f0[0].name == "fe_psi_0000.vti" and f0[1].parent.name == "fe_b" and len(f1) == 2
    assert len(list(iter_pvd(tmp_path / "fe_b.pvd"))) == 2  # values read back: tests/test_viz.py
    ck = tmp_path / "state.npz"
    st.save_state(ck)
    st2 = load_stepper(st.scene, ck)
    assert st2.t == st.t and st2.steps == st.steps and st2.state.dt_cap == st.state.dt_cap
    assert np.array_equal(st2.psi, st.psi)
    # b dof by dof, matched by coordinates (the same saved contour gives the same mesh)
    from scipy.spatial import cKDTree

    x1, x2 = (s.solver.V.tabulate_dof_coordinates()[:, :2] for s in (st, st2))
    dist, idx = cKDTree(x1).query(x2)
    assert dist.max() < 1e-12
    np.testing.assert_array_equal(st2.solver.b1.x.array, st.solver.b1.x.array[idx])
    np.testing.assert_array_equal(st2.solver.b2.x.array, st.solver.b2.x.array[idx])
    assert st2.solver.dt_prev == st.solver.dt_prev and st2.solver.have_b2 == st.solver.have_b2
    # a checkpoint of another grid is refused in one line
    other = st.scene.with_changes(**{"grid.h": st.scene.h / 2})
    with pytest.raises(SceneError, match="the checkpoint's grid .* differs from the scene's"):
        load_stepper(other, ck)


def test_timeloop_run_writes_fe_outputs(tmp_path):
    import json

    from fem_cell.io import read_diagnostics
    from fem_cell.timeloop import run

    sc = _scene(1 / 20, 0.02)
    summary = run(sc, make_stepper(sc), tmp_path, progress=False)
    assert summary["status"] == "ok"
    d = read_diagnostics(tmp_path / "diagnostics.csv")
    for col in ("mass", "flux_integral", "area_balance", "mass_balance", "transfer_excess", "newton_its"):
        assert col in d
    assert (tmp_path / "fields" / "fe_b.pvd").exists() and (tmp_path / "fields" / "fe_psi.pvd").exists()
    assert json.loads((tmp_path / "summary.json").read_text())["method"] == "fe"


def test_mesh_size_too_coarse_is_a_scene_error():
    from fem_cell.errors import SceneError

    with pytest.raises(SceneError, match="mesh_size"):
        make_stepper(_scene(fe={"mesh_size": 0.5}))


#: The options of :func:`test_options_run_and_agree`, by name.
OPTIONS = {"P2 curved": {"degree": 2, "curved": True}, "bdf2": {"time_scheme": "bdf2"},
           "explicit curvature": {"curvature": "explicit"}, "second coupling": {"coupling": "second"}}
#: ``python tests/test_fe_stepper.py options`` (docs/fe_solver.md): each option against the first-order default
#: of :func:`_scene` (mesh 1.5 h) at T = 0.03, h = 1/15, 1/20, 1/30, 1/45: |area / area_ref - 1|, |xc - xc_ref|,
#: |flux_integral / flux_ref - 1| (remeshed every step, the recovered transfer). Mostly shrinking with h, not
#: monotone (the flux in its transient); the explicit curvature's area difference grows at h = 1/45 (its dt ~ h^2
#: makes ~h^-2 steps, and the area moves with the number of steps at a fixed h).
OPTIONS_HS = (1 / 15, 1 / 20, 1 / 30, 1 / 45)
OPTIONS_TABLE = {
    "P2 curved": {"area": (1.165e-04, 6.813e-05, 3.205e-05, 1.483e-05),
                  "xc": (4.491e-07, 1.035e-06, 9.317e-07, 7.061e-07),
                  "flux": (7.811e-03, 8.523e-03, 3.822e-03, 1.009e-03)},
    "bdf2": {"area": (6.378e-04, 5.650e-04, 4.792e-04, 3.969e-04),
             "xc": (4.795e-05, 4.283e-05, 3.661e-05, 3.097e-05),
             "flux": (4.693e-03, 1.464e-03, 5.600e-04, 3.057e-04)},
    "explicit curvature": {"area": (1.832e-04, 1.395e-04, 1.618e-04, 4.830e-04),
                           "xc": (4.341e-04, 3.667e-04, 2.471e-04, 1.641e-04),
                           "flux": (9.855e-03, 2.985e-02, 2.069e-02, 5.511e-03)},
    "second coupling": {"area": (2.985e-03, 2.108e-03, 1.502e-03, 1.448e-03),
                        "xc": (4.752e-04, 3.909e-04, 2.261e-04, 1.536e-04),
                        "flux": (6.942e-03, 2.999e-02, 2.050e-02, 4.926e-03)},
}


def option_differences(h: float, names=tuple(OPTIONS)) -> dict[str, dict[str, float]]:
    """Each option's run against the reference run at h (mesh 1.5 h, T = 0.03): the columns of OPTIONS_TABLE."""
    ref = _run(make_stepper(_scene(h, 0.03, fe={"mesh_size": 1.5 * h})), 0.03).diagnostics()
    out = {}
    for name in names:
        d = _run(make_stepper(_scene(h, 0.03, fe={"mesh_size": 1.5 * h, **OPTIONS[name]})), 0.03).diagnostics()
        out[name] = {"area": abs(d["area"] / ref["area"] - 1), "xc": abs(d["xc"] - ref["xc"]),
                     "flux": abs(d["flux_integral"] / ref["flux_integral"] - 1)}
    return out


@pytest.mark.parametrize("name", sorted(OPTIONS))
def test_options_run_and_agree(name, short_run):
    """P2 on curved meshes, BDF2, explicit curvature and the second-order coupling give nearly the same cell
    after a short run: each difference from the default run (discretisation errors of the two, O(h) or O(dt)
    with dt ~ h; at t = 0.03 b is in its initial transient, the flux growing from 0) is bounded by the fitted
    model of its measured table over h (:data:`OPTIONS_TABLE`)."""
    ref, _ = short_run
    assert ref.opts.mesh_size == pytest.approx(1.5 * ref.scene.h)  # the table's mesh at h = 1/30
    st = _run(make_stepper(_scene(1 / 30, 0.03, fe=OPTIONS[name])), 0.03)
    d, r = st.diagnostics(), ref.diagnostics()
    diff = {"area": abs(d["area"] / r["area"] - 1), "xc": abs(d["xc"] - r["xc"]),
            "flux": abs(d["flux_integral"] / r["flux_integral"] - 1)}
    for key, value in diff.items():
        bound = table_bound(OPTIONS_HS, OPTIONS_TABLE[name][key], 1 / 30)
        assert value < bound, f"{name}, {key}: {value:.3e} >= {bound:.3e}"
    # and the option took effect: an option the stepper ignored gives the default run, differences 0; every
    # difference of the table is >= its column's smallest entry, so a tenth of that is far below a real effect
    moved = {key: value / min(OPTIONS_TABLE[name][key]) for key, value in diff.items()}
    assert max(moved.values()) > 0.1, f"{name}: the run equals the default run ({diff})"


def _contour_measures(stepper):
    from fem_cell.levelset.contour import zero_contours
    from fem_cell.shapes import polygon_area, polygon_centroid, polygon_perimeter

    poly = zero_contours(stepper.psi, stepper.grid)[0]
    return polygon_area(poly), polygon_perimeter(poly), polygon_centroid(poly)[0]


#: ``python tests/test_fe_stepper.py seed-shapes`` (docs/fe_solver.md): |FE - FD| of the zero-contour area,
#: perimeter and xc of each seed shape at t = 0.5556, both at grid h (FE mesh 1.5 h, SEED_FE), h in SEED_HS.
#: Order 1.8-1.9 in area and perimeter, 1.0-1.3 in xc (FD is first order).
SEED_HS = (1 / 10, 1 / 15, 1 / 20, 1 / 30)
SEED_TABLE = {
    "circle": {"area": (2.614e-02, 1.154e-02, 6.899e-03, 3.341e-03),
               "perimeter": (6.605e-02, 2.909e-02, 1.731e-02, 8.388e-03),
               "xc": (2.507e-02, 1.733e-02, 1.295e-02, 7.787e-03)},
    "ellipse": {"area": (2.557e-02, 1.213e-02, 7.267e-03, 3.439e-03),
                "perimeter": (6.317e-02, 3.083e-02, 1.834e-02, 8.689e-03),
                "xc": (2.642e-02, 1.975e-02, 1.494e-02, 8.797e-03)},
    "peanut": {"area": (2.935e-02, 1.359e-02, 8.335e-03, 3.892e-03),
               "perimeter": (7.458e-02, 3.453e-02, 2.083e-02, 9.792e-03),
               "xc": (3.558e-02, 2.089e-02, 1.592e-02, 9.885e-03)},
    "petal": {"area": (2.747e-02, 1.203e-02, 7.269e-03, 3.529e-03),
              "perimeter": (6.835e-02, 2.975e-02, 1.835e-02, 8.806e-03),
              "xc": (3.374e-02, 2.130e-02, 1.564e-02, 8.305e-03)},
}
SEED_SHAPES = tuple(SEED_TABLE)


#: The FE options :data:`SEED_TABLE` was measured with beyond the scenes' (none: the defaults).
SEED_FE: list[str] = []


def seed_shape_differences(shape: str, h: float) -> dict[str, float]:
    """The seed shape's scene to its T with grid h (FE mesh 1.5 h, :data:`SEED_FE`), FE and FD: |FE - FD| of the
    zero-contour polygons' area, perimeter and xc."""
    from fem_cell.fd import make_stepper as make_fd
    from fem_cell.scene import load_scene

    from conftest import SCENES

    sc = load_scene(SCENES / f"{shape}.toml", [f"grid.h={h!r}", f"method.fe.mesh_size={1.5 * h!r}", *SEED_FE])
    fe = _run(make_stepper(sc), sc.T)
    fd = make_fd(load_scene(SCENES / f"{shape}.toml", [f"grid.h={h!r}", "method.name=fd"]))
    dt = fd.suggested_dt()
    while fd.t < sc.T - 1e-12:
        fd.advance(min(dt, sc.T - fd.t))
    return {k: abs(a - b) for k, a, b in zip(("area", "perimeter", "xc"), _contour_measures(fe), _contour_measures(fd))}


@pytest.mark.slow
@pytest.mark.parametrize("shape", SEED_SHAPES)
def test_seed_shapes_fe_agrees_with_fd(shape):
    """The four seed shapes at their scenes' settings (h = 1/30, mesh 0.05; FE as :data:`SEED_FE`, what the table
    was measured with) to t = 0.5556, FE against the FD reference, both measured by their zero-contour polygons:
    each difference (the two methods' errors, FD's first order) below the fitted model of its measured table
    over h (:data:`SEED_TABLE`)."""
    from fem_cell.scene import load_scene

    from conftest import SCENES

    sc = load_scene(SCENES / f"{shape}.toml")
    assert sc.h == pytest.approx(1 / 30) and sc["method.fe.mesh_size"] == pytest.approx(0.05)  # the table's level
    for key, value in seed_shape_differences(shape, sc.h).items():
        bound = table_bound(SEED_HS, SEED_TABLE[shape][key], 1 / 30)
        assert value < bound, f"{shape}, {key}: |FE - FD| {value:.3e} >= {bound:.3e}"


def _options_table() -> None:
    """Print :data:`OPTIONS_TABLE`."""
    rows = [option_differences(h) for h in OPTIONS_HS]
    print("| option | quantity | " + " | ".join(f"h = 1/{round(1 / h)}" for h in OPTIONS_HS) + " | rate |")
    print("|---|---|" + "---|" * (len(OPTIONS_HS) + 1))
    for name in OPTIONS:
        for key in ("area", "xc", "flux"):
            col = [r[name][key] for r in rows]
            print(f"| {name} | {key} | " + " | ".join(f"{v:.3e}" for v in col)
                  + f" | {observed_rate(OPTIONS_HS, col):.2f} |", flush=True)


def _seed_table() -> None:
    """Print :data:`SEED_TABLE`."""
    print("| shape | quantity | " + " | ".join(f"h = 1/{round(1 / h)}" for h in SEED_HS) + " | rate |")
    print("|---|---|" + "---|" * (len(SEED_HS) + 1))
    for shape in SEED_SHAPES:
        rows = [seed_shape_differences(shape, h) for h in SEED_HS]
        for key in ("area", "perimeter", "xc"):
            col = [r[key] for r in rows]
            print(f"| {shape} | {key} | " + " | ".join(f"{v:.3e}" for v in col)
                  + f" | {observed_rate(SEED_HS, col):.2f} |", flush=True)


if __name__ == "__main__":
    import sys

    def _geometry_table() -> None:
        for name, col in zip(("phi", "kappa"), boundary_geometry_errors(GEOMETRY_HS)):
            print(f"| {name} | " + " | ".join(f"{e:.3e}" for e in col) + f" | {observed_rate(GEOMETRY_HS, col):.2f} |")

    tables = {"geometry": _geometry_table, "options": _options_table, "seed-shapes": _seed_table}
    for name in sys.argv[1:] or tables:
        tables[name]()


def test_project_onto_is_the_closest_point_on_the_polyline():
    """boundary.project_onto (compiled): values linear along a closed polyline read at its closest points,
    exact for a square's sides (points beside them), and the values of the numpy and cKDTree form it
    replaced, bitwise, for points near a wobbly polyline."""
    from scipy.spatial import cKDTree

    from fem_cell.fe.boundary import BoundaryValues, project_onto

    sq = BoundaryValues(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float), np.array([0.0, 1.0, 3.0, 2.0]))
    q = np.array([[0.25, -0.05], [1.04, 0.5], [0.5, 1.03], [-0.02, 0.75]])
    assert np.allclose(project_onto(sq, q), [0.25, 2.0, 2.5, 1.5], rtol=0, atol=1e-15)
    rng = np.random.default_rng(9)
    th = np.sort(rng.uniform(0, 2 * np.pi, 120))
    r = 0.5 * (1 + 0.2 * np.sin(5 * th))
    P = np.c_[r * np.cos(th), r * np.sin(th)]
    v = rng.normal(size=len(P))
    th2 = rng.uniform(0, 2 * np.pi, 400)
    r2 = 0.5 * (1 + 0.2 * np.sin(5 * th2)) + rng.uniform(-0.01, 0.01, 400)
    pts = np.c_[r2 * np.cos(th2), r2 * np.sin(th2)]
    K = len(P)
    k = cKDTree(P).query(pts)[1]
    best, ref = np.full(len(pts), np.inf), np.empty(len(pts))
    for a, b in ((k - 1) % K, k), (k, (k + 1) % K):
        d = P[b] - P[a]
        w = np.clip(np.einsum("ij,ij->i", pts - P[a], d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
        dist = np.hypot(*(P[a] + w[:, None] * d - pts).T)
        better = dist < best
        best[better] = dist[better]
        ref[better] = ((1.0 - w) * v[a] + w * v[b])[better]
    assert np.array_equal(project_onto(BoundaryValues(P, v), pts), ref)
