"""The shared driver, with a toy stepper whose answers are exact: a circle R = R0 + a t moving at speed c."""

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from fem_cell.errors import SolverFailure
from fem_cell.io import iter_pvd, read_diagnostics
from fem_cell.scene import load_scene
from fem_cell.timeloop import Stepper, run


class ToyStepper:
    name = "toy"

    def __init__(self, R0=0.5, a=0.2, c=1.5, fail_at=None, lag=4):
        self.t, self.steps, self.velocity_lag = 0.0, 0, lag
        self.R0, self.a, self.c, self.fail_at = R0, a, c, fail_at

    def suggested_dt(self):
        return 0.01

    def advance(self, dt):
        if self.fail_at is not None and self.t + dt > self.fail_at:
            raise SolverFailure(f"toy failure at t = {self.t:.3f}", t=self.t)
        self.t += dt
        self.steps += 1
        return dt

    def _R(self):
        return self.R0 + self.a * self.t

    def diagnostics(self):
        R = self._R()
        return {"area": math.pi * R**2, "perimeter": 2 * math.pi * R, "xc": self.c * self.t, "yc": 0.0,
                "radius": R}

    def boundary(self):
        th = np.linspace(0, 2 * np.pi, 64, endpoint=False)
        return np.c_[self.c * self.t + self._R() * np.cos(th), self._R() * np.sin(th)]

    def write_fields(self, out_dir, index):
        return []

    def stage_times(self):
        return {"step": 0.0}

    def save_state(self, path):
        np.savez(path, t=self.t)


def test_toy_is_a_stepper():
    assert isinstance(ToyStepper(), Stepper)


def test_run_writes_exact_diagnostics(tmp_path):
    scene = load_scene(None, ["time.T=0.5", "output.every=0.1"])
    s = run(scene, ToyStepper(), tmp_path)
    d = read_diagnostics(tmp_path / "diagnostics.csv")
    assert list(d)[:7] == ["t", "area", "perimeter", "xc", "yc", "vx", "vy"] and "radius" in d
    assert d["t"][-1] == pytest.approx(0.5, abs=1e-12)
    assert np.all(np.diff(d["steps"][:-1]) == 4)  # a row every velocity_lag steps
    np.testing.assert_allclose(d["vx"][1:], 1.5, rtol=1e-10)  # centroid difference of a uniform motion
    assert math.isnan(d["vx"][0])
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["steps"] == 50 and summary["area"] == pytest.approx(math.pi * 0.6**2)
    assert summary["scene"]["time"]["T"] == 0.5 and "fem_cell" in summary["versions"]
    entries = list(iter_pvd(tmp_path / "boundary.pvd"))
    assert [round(t, 9) for t, _ in entries] == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
    assert all(f.exists() for _, f in entries)
    ET.parse(entries[-1][1])  # well-formed VTK XML
    assert (tmp_path / "run.png").stat().st_size > 10_000
    assert (tmp_path / "checkpoint.npz").exists()


def test_failure_keeps_outputs_and_says_how_to_resume(tmp_path):
    scene = load_scene(None, ["time.T=0.5", "output.every=0.1"])
    with pytest.raises(SolverFailure, match=r"toy failure at t = 0\.3.*outputs up to t = 0\.28 are in"):
        run(scene, ToyStepper(fail_at=0.305), tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "failed" and "toy failure" in summary["message"]
    assert summary["checkpoint"]["t"] == pytest.approx(0.3)
    d = read_diagnostics(tmp_path / "diagnostics.csv")
    assert d["t"][-1] == pytest.approx(0.28)
    assert (tmp_path / "failed_state.npz").exists() and (tmp_path / "run.png").exists()


def test_cell_reaching_the_grid_edge_stops_the_run(tmp_path):
    scene = load_scene(None, ["time.T=4.0", "output.every=1.0"])
    with pytest.raises(SolverFailure, match=r"reached the edge of the grid .*enlarge grid\.extent"):
        run(scene, ToyStepper(c=1.5, a=0.0), tmp_path)
    d = read_diagnostics(tmp_path / "diagnostics.csv")
    # extent x <= 4.5, margin 2h: the boundary x_c + 0.5 passed 4.5 - 2/30 between the last two rows
    assert d["xc"][-1] + 0.5 > 4.5 - 2 / 30 >= d["xc"][-2] + 0.5


class ResumableToy(ToyStepper):
    def load_state(self, path):
        with np.load(path) as z:
            self.t, self.steps = float(z["t"]), int(z["steps"])

    def save_state(self, path):
        np.savez(path, t=self.t, steps=self.steps)


def test_resume_from_an_older_checkpoint_gives_the_uninterrupted_outputs(tmp_path):
    """Rows after the checkpoint are dropped and the collection rebuilt from the files up to it: the resumed
    folder equals the folder of a run that was never stopped (the toy's state is exact, so to the bit)."""
    import os
    import shutil

    scene = load_scene(None, ["time.T=0.5", "output.every=0.1", "output.plots=false"])
    run(scene, ResumableToy(), tmp_path / "ref")
    shutil.copytree(tmp_path / "ref", tmp_path / "cut")
    cut = tmp_path / "cut"
    # as if killed after the outputs at t = 0.5 but before the last checkpoint replaced the one at 0.4
    os.replace(cut / "checkpoint_prev.npz", cut / "checkpoint.npz")
    with open(cut / "diagnostics.csv", "a") as f:
        f.write("0.51,1.0,2.0")  # and a row cut short by the kill
    st = ResumableToy()
    st.load_state(cut / "checkpoint.npz")
    assert st.t == pytest.approx(0.4)
    run(scene, st, cut, resume=True)
    a, b = read_diagnostics(tmp_path / "ref" / "diagnostics.csv"), read_diagnostics(cut / "diagnostics.csv")
    assert list(a) == list(b)
    for k in a:
        np.testing.assert_array_equal(b[k], a[k], err_msg=k)
    ref = [(t, f.name) for t, f in iter_pvd(tmp_path / "ref" / "boundary.pvd")]
    assert [(t, f.name) for t, f in iter_pvd(cut / "boundary.pvd")] == ref and len(ref) == 6


def test_step_size_never_leaves_a_sliver():
    from fem_cell.timeloop import step_size

    assert step_size(0.01, 0.5) == 0.01
    assert step_size(0.01, 0.015) == pytest.approx(0.0075)  # the last two share what is left
    assert step_size(0.01, 0.0075) == pytest.approx(0.0075)
    assert step_size(0.01, 0.01 * (1 + 1e-9)) == pytest.approx(0.01)  # round-off: one step, not two halves


def test_run_ends_on_T_with_no_sliver_and_the_velocity_window_is_named(tmp_path):
    scene = load_scene(None, ["time.T=0.505", "output.every=0.1", "output.plots=false"])
    s = run(scene, ToyStepper(lag=1), tmp_path)
    d = read_diagnostics(tmp_path / "diagnostics.csv")
    steps = np.diff(d["t"])
    assert d["t"][-1] == pytest.approx(0.505, abs=1e-12) and steps.min() == pytest.approx(0.0075)
    assert s["vx"] == pytest.approx(1.5, rel=1e-10) and s["vy"] == pytest.approx(0.0, abs=1e-12)
    w = s["velocity_window"]
    assert w["t1"] == pytest.approx(0.505) and w["t0"] >= 0.505 * 0.9 - 1e-12 and w["rows"] >= 3
    assert "least-squares" in w["fit"]


def test_velocity_fit_is_the_least_squares_slope_over_the_window():
    from fem_cell.timeloop import velocity_fit

    t = np.linspace(0.0, 2.0, 201)
    xc = 3.7 * t + 0.05 * np.sin(40 * t)  # a steady speed with a wobble
    fit = velocity_fit({"t": t, "xc": xc, "yc": -0.5 * t})
    late = t >= 1.8 - 1e-12
    slope = np.polyfit(t[late], xc[late], 1)[0]  # numpy's least squares, independently
    assert fit["vx"] == pytest.approx(slope, rel=1e-12) and fit["vy"] == pytest.approx(-0.5, rel=1e-12)
    assert fit["window"]["t0"] == pytest.approx(1.8) and fit["window"]["rows"] == late.sum()
