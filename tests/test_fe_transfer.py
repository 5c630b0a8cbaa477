"""Transfer of b between non-matching cell meshes (fe/transfer.py) and the step-size control (fe/timestep.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dolfinx import fem

from fem_cell.fe import dolfinx_compat as compat
from fem_cell.fe.meshing import mesh_geo
from fem_cell.fe.timestep import MAX_HALVINGS, StepControl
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
