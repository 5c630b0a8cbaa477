"""The moving cell mesh (fe/ale.py) and the b solve on it: mesh motion, the node-velocity term, resume."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fem_cell.fe.ale import MovingMesh, closest_arclength, p1_stiffness
from fem_cell.fe.meshing import mesh_polygon, resample_polygon
from fem_cell.fe.verify import moving_disk_errors, observed_rate

TH = np.linspace(0.0, 2.0 * math.pi, 400, endpoint=False)
#: An ellipse, symmetric about the x axis; curvature at most a / b^2.
A_AX, B_AX = 0.5, 0.35
ELLIPSE = np.column_stack([A_AX * np.cos(TH), B_AX * np.sin(TH)])


@pytest.fixture(scope="module")
def moving():
    return MovingMesh(mesh_polygon(ELLIPSE, 0.05, smoothing=0, boundary="discrete"))


def test_p1_stiffness_is_the_laplacian(moving):
    """Symmetric, zero on constants, and x^T K x = integral |grad x|^2 = the area for the linear f = x."""
    K = p1_stiffness(moving.x0, moving.tri)
    f = moving.x0[:, 0]
    p = moving.x0[moving.tri]
    a, b = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    area = 0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum()
    assert abs(K - K.T).max() < 1e-12
    assert np.abs(K @ np.ones(len(f))).max() < 1e-12
    assert f @ K @ f == pytest.approx(area, rel=1e-12)


def test_a_translation_moves_the_mesh_rigidly(moving):
    """Linear functions are discrete harmonic, so a translated boundary translates the whole mesh. Along the
    ellipse's axis of symmetry the nodes' closest-point phases cancel exactly (round-off); in a general
    direction the phase is right to O(d^2 kappa) (the closest points' tangential offsets, first order in d,
    average out over uniform nodes on a closed curve)."""
    along = np.array([0.01, 0.0])
    placed = moving.place(resample_polygon(ELLIPSE + along, 0.05))
    assert np.abs(placed.x - moving.x0 - along).max() < 1e-12
    kappa_max = A_AX / B_AX**2
    for d in (0.04, 0.02, 0.01):
        shift = d * np.array([0.6, -0.8])
        placed = moving.place(resample_polygon(ELLIPSE + shift, 0.05))
        assert np.abs(placed.x - moving.x0 - shift).max() <= kappa_max * d**2
        assert np.allclose(placed.cell_mesh.boundary, placed.x[moving.bnodes])


def test_closest_arclength_finds_the_foot_points():
    """Points off a circle of radius 0.5 (spline through 64 uniform nodes): the arc length of the foot of the
    normal is R * angle; the spline's own O(spacing^4) distance from the circle bounds the error."""
    th = np.linspace(0.0, 2.0 * math.pi, 64, endpoint=False)
    rb = resample_polygon(0.5 * np.column_stack([np.cos(th), np.sin(th)]), 2 * math.pi * 0.5 / 64)
    ang = np.linspace(0.1, 6.0, 9)
    pts = 0.53 * np.column_stack([np.cos(ang), np.sin(ang)])
    start = math.atan2(rb.spline(0.0)[1], rb.spline(0.0)[0])
    want = np.mod((ang - start) * rb.length / (2 * math.pi), rb.length)
    spacing = rb.length / 64
    assert np.abs(closest_arclength(rb, pts) - want).max() < spacing**4 / 0.5**3


def test_out_of_bounds_moves_are_refused(moving):
    """A boundary 1.4 times as long leaves the spacing bound; a dent that squeezes the triangles next to it
    leaves the area bound: both give None (the stepper then meshes anew)."""
    assert moving.place(resample_polygon(1.4 * ELLIPSE, 0.05)) is None
    dent = ELLIPSE * (1.0 - 0.12 * np.exp(-((TH - 0.0) / 0.15) ** 2))[:, None]
    assert moving.place(resample_polygon(dent, 0.05)) is None
    assert moving.place(resample_polygon(ELLIPSE, 0.05)) is not None


#: The exact shrinking disk with the moving mesh (P1, dt = h; ``moving_disk_errors(h, 2 * 2**i, scheme=...,
#: mesh_motion="ale")``), b_l2 and flux-integral errors; no transfer at all (the mesh scales with the circle):
#:   h        BDF2                  BDF1
#:   0.1      1.247e-03  8.620e-02  2.506e-03  2.157e-01
#:   0.05     2.948e-04  2.291e-02  1.355e-03  1.045e-01
#:   0.025    6.224e-05  5.097e-03  6.935e-04  4.803e-02
#:   0.0125   1.396e-05  1.040e-03  3.488e-04  2.150e-02
#: BDF2 order 2 (2.08, 2.24, 2.16 in b), BDF1 order 1; without the node-velocity term b would not converge.
ALE_HS = (0.1, 0.05, 0.025)


@pytest.mark.parametrize("scheme,order", [("bdf2", 2), ("bdf1", 1)])
def test_moving_mesh_exact_shrinking_disk_converges_at_the_scheme_order(scheme, order, meshes_dir):
    rows = [moving_disk_errors(h, 2 * 2**i, scheme=scheme, geo=meshes_dir / "disk.geo", mesh_motion="ale")
            for i, h in enumerate(ALE_HS)]
    for field in ("b_l2", "flux_int"):
        rate = observed_rate([r.h for r in rows], [getattr(r, field) for r in rows])
        assert rate >= order - 0.2, f"{scheme} {field}: observed rate {rate:.2f}: {rows}"


def _scene(**extra):
    from fem_cell.scene import load_scene
    from pathlib import Path

    sets = {"grid.h": 1 / 15, "method.fe.mesh_size": 0.1, "grid.extent": [-1.5, 1.5, -1.5, 1.5],
            "grid.follow": True, "method.fe.mesh_motion": "ale", **extra}
    return load_scene(Path(__file__).resolve().parents[1] / "demos" / "scenes" / "circle.toml",
                      [f"{k}={v!r}".replace("'", '"').replace("True", "true").replace("False", "false")
                       for k, v in sets.items()])


def _run(st, n):
    dt = st.suggested_dt()
    for _ in range(n):
        st.advance(dt)


def test_moving_mesh_stepper_resumes_to_the_uninterrupted_run(tmp_path):
    """A checkpoint of a moving-mesh run meshes its generating contour again (gmsh is deterministic) and puts
    the nodes where the two levels were: the resumed steps are those of the uninterrupted run."""
    from fem_cell.fe.stepper import FEStepper, load_stepper

    sc = _scene()
    ref = FEStepper(sc)
    _run(ref, 6)
    ref.save_state(tmp_path / "c.npz")
    _run(ref, 6)
    st = load_stepper(sc, tmp_path / "c.npz")
    _run(st, 6)
    assert st.t == pytest.approx(ref.t, rel=1e-14)
    np.testing.assert_allclose(st.psi, ref.psi, rtol=0, atol=1e-13)
    np.testing.assert_allclose(st.solver.b1.x.array, ref.solver.b1.x.array, rtol=0, atol=1e-13)
    assert ref.remesh_count < 12  # the mesh moved in most of the 12 steps


def test_moving_mesh_stepper_agrees_with_remeshing_within_the_fe_error():
    """The circle to T = 0.1 at h = 1/15: area and centroid of the two mesh motions agree to within the FE error
    of the convergence study (docs/studies/convergence/convergence.md, FE P1 against its reference: err_area
    at most 4.9e-4 at every level, 7.9e-4 of the area 0.618; err_xc 3.0e-3 at its coarsest h = 0.1, 1.1 % of
    xc 0.28), asserted as relative differences of 2 x 4.9e-4 and 2 x 3.0e-3 (1.2 and 0.55 times those relative
    errors; measured 6.2e-5 and 6.0e-6), and the moving mesh is remeshed in few of the steps."""
    from fem_cell.fe.stepper import FEStepper

    out = {}
    for motion in ("ale", "remesh"):
        st = FEStepper(_scene(**{"method.fe.mesh_motion": motion, "time.T": 0.1}))
        dt = st.suggested_dt()
        while st.t < 0.1 - 1e-12:
            st.advance(min(dt, 0.1 - st.t))
        out[motion] = (st.diagnostics(), st.remesh_count, st.steps)
    (da, na, steps), (dr, nr, _) = out["ale"], out["remesh"]
    assert abs(da["area"] / dr["area"] - 1) < 2 * 4.9e-4, (da["area"], dr["area"])
    assert abs(da["xc"] / dr["xc"] - 1) < 2 * 3.0e-3, (da["xc"], dr["xc"])
    assert nr == steps and na <= steps // 4, (na, nr, steps)


def test_curved_meshes_are_remeshed_every_step():
    """Curved boundary edges are arcs of the spline, which the straight-sided motion does not move: with
    mesh_motion "ale" a curved P2 run still gets a new gmsh mesh every step."""
    from fem_cell.fe.stepper import FEStepper

    st = FEStepper(_scene(**{"method.fe.degree": 2, "method.fe.curved": True}))
    _run(st, 3)
    assert st.mesh_motion == "remesh" and st.remesh_count == st.steps == 3


def test_compiled_mesh_checks_and_sample_search_equal_numpy_and_ckdtree():
    """The moving mesh's per-step helpers, compiled: the triangles' areas and qualities are the numpy form's
    bitwise, and the nearest spline sample of each node is cKDTree's (random points, no ties)."""
    from scipy.spatial import cKDTree

    from fem_cell.fe.ale import _areas_quality
    from fem_cell.fe.locate import nearest_index

    rng = np.random.default_rng(8)
    x = rng.uniform(-1, 1, size=(300, 2))
    tri = np.array([rng.choice(300, 3, replace=False) for _ in range(500)], dtype=np.int64)
    p = x[tri]
    a, b, c = p[:, 1] - p[:, 0], p[:, 2] - p[:, 1], p[:, 0] - p[:, 2]
    area = 0.5 * (a[:, 0] * (-c[:, 1]) - a[:, 1] * (-c[:, 0]))
    quality = 4.0 * math.sqrt(3.0) * area / ((a * a).sum(1) + (b * b).sum(1) + (c * c).sum(1))
    got_area, got_quality = _areas_quality(x, tri)
    assert np.array_equal(got_area, area) and np.array_equal(got_quality, quality)
    samples, pts = rng.uniform(-1, 1, size=(480, 2)), rng.uniform(-1.2, 1.2, size=(70, 2))
    idx, d2 = nearest_index(samples, pts)
    dist, ref = cKDTree(samples).query(pts)
    assert np.array_equal(idx, ref) and np.allclose(np.sqrt(d2), dist, rtol=1e-15, atol=0)
