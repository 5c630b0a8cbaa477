"""Transfer of b between non-matching cell meshes (fe/transfer.py) and the step-size control (fe/timestep.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dolfinx import fem

from fem_cell.fe import dolfinx_compat as compat
from fem_cell.fe.meshing import mesh_geo
from fem_cell.fe.timestep import MAX_HALVINGS, StepControl
from fem_cell.fe.locate import CellLocator
from fem_cell.fe.transfer import transfer


@pytest.mark.parametrize("degree", [1, 2])
def test_transfer_reproduces_polynomials_and_puts_b0_outside(degree, meshes_dir):
    """A degree-p polynomial is moved exactly (to round-off) wherever the new dof lies in the old mesh; the
    new dofs outside the old mesh (the ring between radius 0.5 and 0.56) get b0 and are counted."""
    old = mesh_geo(meshes_dir / "disk.geo", 0.08)
    new = mesh_geo(meshes_dir / "disk.geo", 0.07, R=0.56, xc=0.03)
    V0 = compat.function_space(old.mesh, "Lagrange", degree)
    u = lambda x: 1.0 + x[0] - 2.0 * x[1] + (x[0] * x[1] if degree == 2 else 0.0)  # noqa: E731
    f1, f2 = fem.Function(V0), fem.Function(V0)
    f1.interpolate(u)
    f2.interpolate(lambda x: 3.0 + 0.0 * x[0])
    V = compat.function_space(new.mesh, "Lagrange", degree)
    res = transfer([f1, f2], old.mesh, V, b0=7.0, outside="b0")
    x = V.tabulate_dof_coordinates()[:, :2]
    cells = compat.locate_cells(old.mesh, compat.bb_tree(old.mesh), x)
    inside = cells >= 0
    assert res.outside == int((~inside).sum()) > 0
    g1, g2 = (f.x.array for f in res.functions)
    assert np.abs(g1[inside] - u(x[inside].T)).max() < 1e-12
    assert np.all(g1[~inside] == 7.0) and np.all(g2[~inside] == 7.0)
    assert np.abs(g2[inside] - 3.0).max() < 1e-12
    # points well inside radius 0.5 around the old centre are never "outside"
    assert not np.any(~inside & (np.hypot(x[:, 0], x[:, 1]) < 0.49))


@pytest.mark.parametrize("degree", [1, 2])
def test_extrapolation_outside_reproduces_polynomials(degree, meshes_dir):
    """outside = "extrapolate": a degree-p polynomial is continued exactly (to round-off) to the new dofs outside
    the old mesh too (each takes the polynomial of the old cell at the nearest boundary edge, which is the
    polynomial itself)."""
    old = mesh_geo(meshes_dir / "disk.geo", 0.08)
    new = mesh_geo(meshes_dir / "disk.geo", 0.07, R=0.56, xc=0.03)
    V0 = compat.function_space(old.mesh, "Lagrange", degree)
    u = lambda x: 1.0 + x[0] - 2.0 * x[1] + (x[0] * x[1] - x[1] ** 2 if degree == 2 else 0.0)  # noqa: E731
    f = fem.Function(V0)
    f.interpolate(u)
    V = compat.function_space(new.mesh, "Lagrange", degree)
    res = transfer([f], old.mesh, V, b0=7.0, outside="extrapolate")
    x = V.tabulate_dof_coordinates()[:, :2]
    assert res.outside > 0
    # the condition of the extension grows with the distance (in cells) outside: 1e-12 at the ring's 0.06
    assert np.abs(res.functions[0].x.array - u(x.T)).max() < 1e-11


def test_recovered_evaluation_is_exact_for_quadratics_with_exact_gradients(meshes_dir):
    """``sum_k lambda_k (u_k + G_k . (x - x_k) / 2)`` with the exact nodal gradients reproduces a quadratic
    at any point of a cell (the identity behind ``rule = "recovered"``), to round-off."""
    old = mesh_geo(meshes_dir / "disk.geo", 0.1)
    V0 = compat.function_space(old.mesh, "Lagrange", 1)
    u = lambda x: 0.3 + x[0] - 2.0 * x[1] + 1.5 * x[0] ** 2 - x[0] * x[1] + 0.7 * x[1] ** 2  # noqa: E731
    grad = lambda x: np.column_stack([1.0 + 3.0 * x[0] - x[1], -2.0 - x[0] + 1.4 * x[1]])  # noqa: E731
    X = V0.tabulate_dof_coordinates()[:, :2]
    loc = CellLocator(V0)
    pts = np.random.default_rng(1).uniform(-0.34, 0.34, size=(400, 2))  # inside the disk of radius 0.5
    cells, lam = loc.locate(pts)
    assert np.all(cells >= 0)
    got = loc.evaluate_recovered(u(X.T), grad(X.T), cells, lam)
    plain = loc.evaluate(u(X.T), cells, lam)
    assert np.abs(got - u(pts.T)).max() < 1e-13
    assert np.abs(plain - u(pts.T)).max() > 1e-4  # the interpolation's own O(h^2) error, for contrast


#: Transfer error of b = exp(0.7 x - 0.4 y) + cos(2 x y) from a disk mesh of size h (radius 0.5) to an unrelated
#: one (size 0.9 h, radius 0.49, centre (0.005, -0.003)), P1, at the new nodes within radius 0.4 (away from the
#: boundary, where the one-sided averaged gradients are first order) and the mean |error| over all nodes.
#: ``python tests/test_fe_transfer.py`` prints it. Measured (max inner, mean |error|):
#:   h       interpolate          recovered
#:   0.1     8.43e-04  2.36e-04   6.63e-05  5.10e-05
#:   0.05    2.14e-04  6.22e-05   1.68e-05  9.11e-06
#:   0.025   5.96e-05  1.68e-05   6.38e-07  1.50e-06
#:   0.0125  1.78e-05  4.18e-06   8.06e-08  1.36e-07
#:   0.00625 4.07e-06  1.06e-06   1.00e-08  9.22e-09   (not in the test: most of its time)
#: least-squares orders over the test's four levels (inner, mean): interpolate 1.85, 1.93; recovered 3.38, 2.83
#: (3.51, 3.33 over the finer four): the averaged gradients are second order at interior vertices, times the
#: cell size, order 3.
TRANSFER_SIZES = (0.1, 0.05, 0.025, 0.0125)


def _transfer_errors(meshes_dir, rule, sizes=TRANSFER_SIZES):
    u = lambda x: np.exp(0.7 * x[0] - 0.4 * x[1]) + np.cos(2.0 * x[0] * x[1])  # noqa: E731
    rows = []
    for h in sizes:
        old = mesh_geo(meshes_dir / "disk.geo", h)
        new = mesh_geo(meshes_dir / "disk.geo", 0.9 * h, R=0.49, xc=0.005, yc=-0.003)
        f = fem.Function(compat.function_space(old.mesh, "Lagrange", 1))
        f.interpolate(u)
        V = compat.function_space(new.mesh, "Lagrange", 1)
        g = transfer([f], old.mesh, V, b0=1.0, rule=rule).functions[0]
        x = V.tabulate_dof_coordinates()[:, :2]
        e = g.x.array - u(x.T)
        rows.append((np.abs(e[np.hypot(*x.T) < 0.4]).max(), np.abs(e).mean()))
    return np.array(rows)


def _rate(sizes, errors):
    return float(np.polyfit(np.log(sizes), np.log(errors), 1)[0])


def test_recovered_transfer_is_third_order_inside_and_interpolation_second(meshes_dir):
    """Both rules' observed orders on the table above (least-squares slopes over four levels): the plain P1
    evaluation 2, the recovered one 3 away from the boundary; its mean error below the plain one's at every
    level (its mean order, 2.83 here, is still short of its asymptotic 3 at these levels)."""
    plain = _transfer_errors(meshes_dir, "interpolate")
    rec = _transfer_errors(meshes_dir, "recovered")
    h = np.array(TRANSFER_SIZES)
    r_plain, r_rec = _rate(h, plain[:, 0]), _rate(h, rec[:, 0])
    assert r_plain >= 2.0 - 0.2, f"interpolate: inner order {r_plain:.2f}"
    assert r_rec >= 3.0 - 0.2, f"recovered: inner order {r_rec:.2f}"
    assert np.all(rec[:, 1] < plain[:, 1]), (rec[:, 1], plain[:, 1])


def test_unknown_transfer_rule_is_refused(meshes_dir):
    old = mesh_geo(meshes_dir / "disk.geo", 0.1)
    V0 = compat.function_space(old.mesh, "Lagrange", 1)
    with pytest.raises(ValueError, match="rule must be one of"):
        transfer([fem.Function(V0)], old.mesh, V0, b0=1.0, rule="cubic")


def test_unknown_outside_rule_is_refused(meshes_dir):
    old = mesh_geo(meshes_dir / "disk.geo", 0.1)
    V0 = compat.function_space(old.mesh, "Lagrange", 1)
    with pytest.raises(ValueError, match="outside must be one of"):
        transfer([fem.Function(V0)], old.mesh, V0, b0=1.0, outside="zero")


def test_step_control_halves_to_the_cfl_limit_and_caps_the_next_step():
    ctl = StepControl(cfl=0.5, h=0.1)  # limit = 0.05 / vmax
    calls = []

    def trial(dt):
        calls.append(dt)
        return dt  # the speed below does not depend on dt

    got = ctl.take(1.0, trial, lambda r: 2.0)  # limit 0.025: 1 -> 1/64 after one try at 1
    assert calls == [1.0, 1.0 / 64] and got.dt == 1.0 / 64
    assert ctl.cap == pytest.approx(0.025)
    calls.clear()
    got = ctl.take(1.0, trial, lambda r: 2.0)  # starts at the cap: one trial
    assert calls == [1.0 / 64] and got.dt == 1.0 / 64


def test_step_control_halves_on_failure_and_gives_up():
    ctl = StepControl(cfl=0.5, h=0.1)
    seen = []
    assert ctl.take(0.01, lambda dt: seen.append(dt), lambda r: 0.0) is None
    assert len(seen) == MAX_HALVINGS + 1 and seen[-1] == pytest.approx(0.01 / 2**MAX_HALVINGS)
    ok = ctl.take(0.01, lambda dt: None if dt > 0.003 else dt, lambda r: 1.0)
    assert ok.dt == pytest.approx(0.0025) and math.isfinite(ctl.cap)


if __name__ == "__main__":
    from pathlib import Path

    meshes = Path(__file__).resolve().parents[1] / "meshes"
    tables = {rule: _transfer_errors(meshes, rule) for rule in ("interpolate", "recovered")}
    print("h        interpolate (inner, mean)   recovered (inner, mean)")
    for k, h in enumerate(TRANSFER_SIZES):
        print(f"{h:<8g} {tables['interpolate'][k, 0]:.2e}  {tables['interpolate'][k, 1]:.2e}   "
              f"{tables['recovered'][k, 0]:.2e}  {tables['recovered'][k, 1]:.2e}")
    for rule, t in tables.items():
        print(rule, "orders (inner, mean):", round(_rate(np.array(TRANSFER_SIZES), t[:, 0]), 2),
              round(_rate(np.array(TRANSFER_SIZES), t[:, 1]), 2))
