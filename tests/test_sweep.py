"""fem-cell sweep: validation before anything runs, both engines giving the same rows, skip and resume."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fem_cell.cli import main
from fem_cell.sweep import load_sweep, read_results
from fem_cell.sweep.point import SETTLED_MIN_ROWS, settled_means

REPO = Path(__file__).resolve().parent.parent
CIRCLE = REPO / "demos" / "scenes" / "circle.toml"

#: A coarse FD scene without the flux term (no b to solve, no DOLFINx): well under a second of solver per point.
TINY_SET = """[set]
"method.name" = "fd"
"grid.h" = 0.1
"grid.extent" = [-1.0, 1.4, -1.0, 1.0]
"time.T" = 0.05
"time.dt" = 0.001
"method.fd.velocity_lag" = 2
"output.fields" = false
"output.plots" = false
"""
BASE = f'base = "{CIRCLE}"\n'

#: Two points: one that runs, one whose FTCS step (with the flux on, dt = 8x its limit) blows up.
TWO_POINTS = BASE + 'combine = "zip"\n' + TINY_SET + """[axes]
"model.beta" = [2.5, 5.0]
"model.terms" = [["protrusion", "curvature"], ["protrusion", "curvature", "flux"]]
"""

#: OpenMPI as root (containers, CI) and on a machine with fewer cores than ranks.
MPI_ENV = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
           "OMPI_MCA_rmaps_base_oversubscribe": "1"}


def _mpirun() -> str:
    """The launcher of the MPI mpi4py is built on: the environment's own (a PyPI wheel's MPICH) before the system's."""
    own = Path(sys.executable).parent / "mpirun"
    return str(own) if own.exists() else "mpirun"


def _cli(*args: str, mpi: int = 0, **kw) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "fem_cell.cli", *args]
    env = dict(os.environ)
    if mpi:
        cmd = [_mpirun(), "-n", str(mpi), *cmd]
        env.update(MPI_ENV)
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600, **kw)


def _rows_without_timing(path: Path, out: Path) -> list[dict[str, str]]:
    rows = read_results(path)
    for r in rows:
        r.pop("wall_time_s")
        r["message"] = r["message"].replace(str(out), "DIR")
    return rows


@pytest.mark.parametrize("text,pattern", [
    ('combin = "zip"\n', "unknown key 'combin'; did you mean 'combine'?"),
    ('kind = "runs"\n', "kind = 'runs': allowed: 'run', 'traveling'"),
    ('base = "nope.toml"\n', "nope.toml: base scene (base = 'nope.toml'"),
    ('[axes]\n"model.betta" = [1.0, 2.0]\n', "unknown key 'model.betta'; did you mean 'beta'?"),
    ('[set]\n"grid.hh" = 0.1\n', "[set]: unknown key 'grid.hh'; did you mean 'h'?"),
    ('[axes]\n"model.beta" = []\n', "[axes] 'model.beta' is empty"),
    ('[axes]\n"model.beta" = [1.0, -2.0]\n', "[axes] 'model.beta'[1]: model.beta = -2.0: must be a number > 0"),
    ('combine = "zip"\n[axes]\n"model.beta" = [1.0, 2.0]\n"model.C2" = [1.0]\n',
     "combine = 'zip' needs axes of equal length, got 'model.beta': 2, 'model.C2': 1"),
    ('[set]\n"grid.extent" = [-1.0, 1.0, -1.0, 1.0]\n[axes]\n"shape.radius" = [0.5, 0.95]\n',
     "point 001_radius=0.95 (shape.radius = 0.95): shape: the circle spans"),
    ('[set]\n"model.beta" = 2.0\n[axes]\n"model.beta" = [1.0]\n', "'model.beta' is both in [set] and in [axes]"),
])
def test_bad_sweep_exit_2_one_line(tmp_path, capsys, text, pattern):
    f = tmp_path / "sweep.toml"
    f.write_text(text)
    assert main(["sweep", str(f), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("fem-cell: error: ") and pattern in err, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "out" / "results.csv").exists()  # nothing ran


def test_points_product_zip_and_ids(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(f'base = "{CIRCLE}"\n[axes]\n"model.beta" = [2.5, 5.0]\nshape.kind = ["circle", "ellipse"]\n')
    sw = load_sweep(f)
    assert [p.id for p in sw.points] == ["000_beta=2.5_kind=circle", "001_beta=2.5_kind=ellipse",
                                         "002_beta=5.0_kind=circle", "003_beta=5.0_kind=ellipse"]
    assert [(p.scene["model.beta"], p.scene["shape.kind"]) for p in sw.points] == [
        (2.5, "circle"), (2.5, "ellipse"), (5.0, "circle"), (5.0, "ellipse")]
    assert sw.numeric_axes == ["model.beta"]
    # the base file's other keys survive: its grid, and its T unless [set] changes it
    assert sw.points[0].scene["grid.h"] == pytest.approx(1 / 30)
    f.write_text(f'base = "{CIRCLE}"\ncombine = "zip"\n[set]\n"time.T" = 0.1\n'
                 '[axes]\n"model.beta" = [2.5, 5.0]\n"shape.radius" = [0.4, 0.6]\n')
    sw = load_sweep(f)
    assert [(p.scene["model.beta"], p.scene["shape.radius"], p.scene.T) for p in sw.points] == [
        (2.5, 0.4, 0.1), (5.0, 0.6, 0.1)]


def test_settled_means_exact_on_a_linear_path(tmp_path):
    """Constant area, xc = 1 + 3 t: the window means and the slope are exact; re-written rows are dropped."""
    T = 1.0
    t = np.linspace(0.0, T, 41)
    rows = [(ti, 0.5, 2.5 + 0.0 * ti, 1.0 + 3.0 * ti, -2.0 * ti) for ti in t]
    # a resume from the checkpoint at t = 0.5 writes the rows after it again, at other times
    rows = rows[:30] + [(ti, 0.5, 2.5, 1.0 + 3.0 * ti, -2.0 * ti) for ti in np.linspace(0.51, T, 30)]
    p = tmp_path / "diagnostics.csv"
    with p.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t", "area", "perimeter", "xc", "yc", "vx", "vy"])
        for r in rows:
            w.writerow([repr(float(v)) for v in r] + ["", ""])
    s = settled_means(p, T)
    assert s["settled_t0"] == 0.5
    assert s["settled_area"] == pytest.approx(0.5, rel=1e-14)
    assert s["settled_perimeter"] == pytest.approx(2.5, rel=1e-14)
    assert s["settled_vx"] == pytest.approx(3.0, rel=1e-12)
    assert s["settled_vy"] == pytest.approx(-2.0, rel=1e-12)
    assert settled_means(p, 2 * T) == {}  # the run did not reach T: no settled state
    with p.open("w", newline="") as fh:
        fh.write("t,area,perimeter,xc,yc,vx,vy\n")
        for ti in np.linspace(0.0, T, SETTLED_MIN_ROWS):  # fewer than SETTLED_MIN_ROWS rows in the window
            fh.write(f"{float(ti)!r},0.5,2.5,0.0,0.0,,\n")
    assert settled_means(p, T) == {}


def test_local_and_mpi_engines_same_rows_then_rerun_skips(tmp_path, capsys):
    """A blow-up is recorded and the other point goes on; both engines write the same rows; a rerun runs nothing."""
    f = tmp_path / "two.toml"
    f.write_text(TWO_POINTS)
    out_local, out_mpi = tmp_path / "local", tmp_path / "mpi"
    r = _cli("sweep", str(f), "--out", str(out_local), "--workers", "2")
    assert r.returncode == 3, r.stderr  # one point failed (exit 3), every row written
    rows = read_results(out_local / "results.csv")
    assert [(x["point"], x["status"]) for x in rows] == [("000_beta=2.5_terms=protrusion+curvature", "ok"),
                                                          ("001_beta=5.0_terms=protrusion+curvature+flux", "failed")]
    assert float(rows[0]["t"]) == pytest.approx(0.05)
    assert "blew up" in rows[1]["message"]
    point = json.loads((out_local / "runs" / rows[0]["point"] / "summary.json").read_text())
    assert point["status"] == "ok" and point["scene"]["model"]["beta"] == 2.5
    # the row is its point run's result (the summary's end state), not only some positive number
    for key in ("t", "area", "perimeter", "xc"):
        assert float(rows[0][key]) == pytest.approx(point[key], rel=1e-12), (key, rows[0][key], point[key])
    assert (out_local / "model.beta.png").is_file()

    r = _cli("sweep", str(f), "--out", str(out_mpi), "--engine", "mpi", mpi=2)
    assert r.returncode != 0 and "[2/2]" in r.stdout, r.stderr
    assert _rows_without_timing(out_mpi / "results.csv", out_mpi) == _rows_without_timing(
        out_local / "results.csv", out_local)

    # a rerun (in this process: nothing is left to start a point for) keeps every finished point as it is
    stamp = (out_local / "runs" / rows[0]["point"] / "summary.json").stat().st_mtime_ns
    assert main(["sweep", str(f), "--out", str(out_local)]) == 3
    assert "2 finished before, 0 to resume, 0 to start" in capsys.readouterr().out
    assert (out_local / "runs" / rows[0]["point"] / "summary.json").stat().st_mtime_ns == stamp
    assert read_results(out_local / "results.csv") == rows

    # the same folder with other settings is refused, not mixed in
    f.write_text(TWO_POINTS.replace('"time.T" = 0.05', '"time.T" = 0.04'))
    assert main(["sweep", str(f), "--out", str(out_local)]) == 2
    assert "holds a point run with other settings (time.T = 0.05 there, 0.04 now)" in capsys.readouterr().err


def test_mpi_bad_sweep_one_line_from_rank_0(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('[axes]\n"model.bta" = [1.0]\n')
    r = _cli("sweep", str(f), "--out", str(tmp_path / "out"), "--engine", "mpi", mpi=2)
    err = [ln for ln in r.stderr.splitlines() if ln.startswith("fem-cell:")]
    assert r.returncode == 2 and len(err) == 1 and "did you mean 'beta'" in err[0], r.stderr


@pytest.mark.slow
def test_killed_sweep_keeps_rows_and_resumes_the_stopped_point(tmp_path):
    """SIGKILL the sweep while its second point runs: the first row stays; the rerun skips it, resumes the other.

    The step is 40x shorter than the other tests' so that the point still runs (about 5 s on a fast core)
    when its watcher, which polls every 0.5 s, finds its parent gone.
    """
    f = tmp_path / "k.toml"
    f.write_text(BASE + TINY_SET.replace('"time.T" = 0.05', '"time.T" = 0.3').replace(
        '"time.dt" = 0.001', '"time.dt" = 2.5e-5').replace(
        '"grid.extent" = [-1.0, 1.4, -1.0, 1.0]', '"grid.extent" = [-1.0, 2.0, -1.0, 1.0]')
        + '"model.terms" = ["protrusion", "curvature"]\n"output.every" = 0.03\n'
        + '[axes]\n"model.beta" = [2.0, 3.0]\n')
    out = tmp_path / "out"
    second = out / "runs" / "001_beta=3.0"
    proc = subprocess.Popen([sys.executable, "-m", "fem_cell.cli", "sweep", str(f), "--out", str(out),
                             "--workers", "1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t_end = time.monotonic() + 300
    while time.monotonic() < t_end:  # wait until the second point has written a few rows and a checkpoint
        diag = second / "diagnostics.csv"
        if diag.is_file() and len(diag.read_text().splitlines()) >= 12 and (second / "checkpoint.npz").is_file():
            break
        assert proc.poll() is None, "the sweep ended before it could be killed"
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    rows = read_results(out / "results.csv")
    assert [(r["point"], r["status"]) for r in rows] == [("000_beta=2.0", "ok")]
    t_end = time.monotonic() + 60  # the orphaned point notices, saves its state and stops
    while not (second / "result.json").is_file() and time.monotonic() < t_end:
        time.sleep(0.1)
    stopped = json.loads((second / "result.json").read_text())
    assert stopped["status"] == "interrupted" and stopped["values"]["t"] < 0.3
    t_stop = stopped["values"]["t"]

    r = _cli("sweep", str(f), "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "1 finished before, 1 to resume, 0 to start" in r.stdout
    rows = read_results(out / "results.csv")
    assert [(r["point"], r["status"]) for r in rows] == [("000_beta=2.0", "ok"), ("001_beta=3.0", "ok")]
    res = json.loads((second / "result.json").read_text())
    assert res["resumed"] and res["values"]["t"] == pytest.approx(0.3)
    t = np.loadtxt(second / "diagnostics.csv", delimiter=",", skiprows=1, usecols=0)
    assert t[0] == 0.0 and t.max() == pytest.approx(0.3) and np.sum(t <= t_stop) >= 11  # appended, not restarted

    # the same point run without a stop: the resumed end state is the same (the checkpoint holds the whole state)
    ref = tmp_path / "ref"
    shutil.copyfile(f, tmp_path / "ref.toml")
    (tmp_path / "ref.toml").write_text(f.read_text().replace("[2.0, 3.0]", "[3.0]"))
    assert _cli("sweep", str(tmp_path / "ref.toml"), "--out", str(ref)).returncode == 0
    (want,) = read_results(ref / "results.csv")
    for k in ("t", "area", "perimeter", "xc"):
        assert float(rows[1][k]) == pytest.approx(float(want[k]), rel=1e-12, abs=1e-12), k


def test_a_signal_in_the_time_loop_records_the_point_as_interrupted(tmp_path, monkeypatch):
    """The time loop answers SIGINT/SIGTERM with a checkpoint and RunInterrupted: the point's status is
    "interrupted" (rerun and resumed by the next sweep), with the loop's resume message, not "error"."""
    from fem_cell import timeloop
    from fem_cell.errors import RunInterrupted
    from fem_cell.sweep.driver import prepare
    from fem_cell.sweep.point import run_point

    f = tmp_path / "s.toml"
    f.write_text(BASE + TINY_SET + '[axes]\n"model.beta" = [2.5]\n')
    tasks, _, _ = prepare(load_sweep(f), tmp_path / "out")

    def interrupted(scene, stepper, out, **kw):
        raise RunInterrupted("interrupted by SIGINT at t = 0.01 (step 10); resume with ...", "SIGINT", t=0.01)

    monkeypatch.setattr(timeloop, "run", interrupted)
    res = run_point(Path(tasks[0].run_dir))
    assert res["status"] == "interrupted", res
    assert res["message"].startswith("interrupted by SIGINT at t = 0.01")
    assert json.loads((Path(tasks[0].run_dir) / "result.json").read_text())["status"] == "interrupted"


def test_one_sweep_per_folder_at_a_time(tmp_path, capsys):
    from fem_cell.sweep.driver import _lock

    f = tmp_path / "s.toml"
    f.write_text(BASE + TINY_SET + '[axes]\n"model.beta" = [2.5]\n')
    held = _lock(tmp_path / "out")  # as a running sweep holds it
    try:
        assert main(["sweep", str(f), "--out", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err.strip()
        assert "another fem-cell sweep is writing into it" in err and len(err.splitlines()) == 1
        assert not (tmp_path / "out" / "runs").exists()
    finally:
        held.close()
