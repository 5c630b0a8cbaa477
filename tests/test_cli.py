"""The fem-cell command: exit codes and messages as a new user meets them."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fem_cell.cli import main


def test_check_prints_resolved_scene(capsys, scenes_dir):
    assert main(["check", str(scenes_dir / "circle.toml")]) == 0
    out = capsys.readouterr().out
    assert "[model]" in out and "b0 = 20.0" in out and "# ok:" in out


@pytest.mark.parametrize("args,pattern", [
    (["check", "nope.toml"], "nope.toml: scene file not found"),
    (["check", "SCENE", "--set", "model.bta=3"], "unknown key 'model.bta'; did you mean 'beta'"),
    (["check", "SCENE", "--set", "grid.h"], "expected section.key=value"),
    (["check", "SCENE", "--set", "model.b0=-4"], "model.b0 = -4.0: must be a number > 0"),
    (["run", "SCENE", "--resume", "/nonexistent_dir"], "no checkpoint.npz there"),
    (["run", "SCENE", "--set", "method.fe.mesh_size=0.5"], "method.fe.mesh_size = 0.5 is too coarse"),
    (["traveling", "--mode", "fixed-point", "--set", "model.C2=0"], "model.C2 = 0.0: the traveling domain needs C2 > 0"),
    (["traveling", "SCENE", "--set", "model.terms=['protrusion', 'flux']"],
     "the traveling domain needs 'curvature'"),
    (["traveling", "--set", "model.terms=['curvature', 'flux']"], "the traveling domain needs 'protrusion'"),
    (["study", "long-time", "SCENE", "--quick", "--set", "model.C2=0"], "model.C2 = 0.0: the traveling domain"),
    (["study", "nope", "SCENE"], "unknown study 'nope'; available: "),
    (["study", "convergence", "SCENE", "--set", "grid.h=0.07"], "grid.h = 0.07: must divide"),
])
def test_bad_input_exit_2_one_line(capsys, scenes_dir, args, pattern):
    args = [str(scenes_dir / "circle.toml") if a == "SCENE" else a for a in args]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("fem-cell: error: ") and pattern in err
    assert len(err.splitlines()) == 1 and "Traceback" not in err


def test_console_script_help_and_exit_code(scenes_dir, tmp_path):
    exe = [sys.executable, "-m", "fem_cell.cli"]
    for sub in ([], ["check"], ["run"], ["traveling"], ["study"], ["view"]):
        r = subprocess.run(exe + sub + ["--help"], capture_output=True, text=True)
        assert r.returncode == 0 and "usage: fem-cell" in r.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text("[grid]\nh = 'small'\n")
    r = subprocess.run(exe + ["check", str(bad)], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip() == f"fem-cell: error: {bad}: grid.h = 'small': expected a number, got a string"


FD_TINY = ["--method", "fd", "--set", "grid.h=0.1", "--set", "grid.extent=[-1.0, 1.4, -1.0, 1.0]",
           "--set", "time.T=0.01", "--set", "output.every=0.002", "--set", "output.plots=false"]


def test_failed_run_resumes_from_its_checkpoint(tmp_path, capsys, scenes_dir):
    """A blow-up keeps the outputs and prints a resume command; that command (with a stable dt) finishes,
    keeping the rows up to the checkpoint and dropping those after it (no repeated or backward times)."""
    import json

    from fem_cell.io import iter_pvd, read_diagnostics

    out = tmp_path / "run"
    base = [str(scenes_dir / "circle.toml"), "--out", str(out), *FD_TINY, "--set", "method.fd.velocity_lag=4"]
    # dt = h^2/(2 b0): twice the FTCS limit, blows up after the first checkpoints
    assert main(["run", *base, "--set", "time.dt=0.00025"]) == 3
    err = capsys.readouterr().err
    assert "blew up" in err and f"fem-cell run {out}/scene.toml --resume {out}" in err
    failed = json.loads((out / "summary.json").read_text())
    assert failed["status"] == "failed"
    t_ck = failed["checkpoint"]["t"]
    before = read_diagnostics(out / "diagnostics.csv")
    assert before["t"][-1] > t_ck  # rows after the checkpoint exist: the resume must drop them
    assert main(["run", str(out / "scene.toml"), "--resume", str(out), "--set", "time.dt=0.0001"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["t"] == pytest.approx(0.01)
    after = read_diagnostics(out / "diagnostics.csv")
    kept = before["t"] <= t_ck
    np.testing.assert_array_equal(after["t"][: kept.sum()], before["t"][kept])  # the rows up to the checkpoint
    np.testing.assert_array_equal(after["area"][: kept.sum()], before["area"][kept])
    assert np.all(np.diff(after["t"]) > 0) and after["t"][-1] == pytest.approx(0.01)
    new = after["t"][kept.sum() - 1:]  # from the last row kept, a row per 4 new steps of 0.0001 (the last: to T)
    np.testing.assert_allclose(np.diff(new)[:-1], 0.0004, rtol=1e-9)
    entries = list(iter_pvd(out / "boundary.pvd"))
    files = sorted((out / "fields").glob("boundary_*.vtu"))
    assert sorted(f.name for _, f in entries) == [f.name for f in files]  # every output listed once
    assert [round(t, 9) for t, _ in entries] == [0.0, 0.002, 0.004, 0.006, 0.008, 0.01]


def test_resume_of_a_finished_run_says_so_or_carries_on(tmp_path, capsys, scenes_dir):
    import json

    out = tmp_path / "run"
    assert main(["run", str(scenes_dir / "circle.toml"), "--out", str(out), *FD_TINY]) == 0
    capsys.readouterr()
    assert main(["run", str(out / "scene.toml"), "--resume", str(out)]) == 0
    assert "is complete (t = 0.01, time.T = 0.01); to carry it on, give a later end time" in capsys.readouterr().out
    assert main(["run", str(out / "scene.toml"), "--resume", str(out), "--set", "time.T=0.014"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["t"] == pytest.approx(0.014) and summary["outputs"] == 8


def test_damaged_checkpoint_resumes_from_the_previous_one_or_exits_2(tmp_path, capsys, caplog, scenes_dir):
    import json

    from fem_cell.io import read_diagnostics

    out = tmp_path / "run"
    assert main(["run", str(scenes_dir / "circle.toml"), "--out", str(out), *FD_TINY]) == 0
    ref = read_diagnostics(out / "diagnostics.csv")
    ck, prev = out / "checkpoint.npz", out / "checkpoint_prev.npz"
    assert prev.is_file()  # the one before the last is kept
    ck.write_bytes(ck.read_bytes()[: ck.stat().st_size // 2])  # cut short, as by a kill during its write
    capsys.readouterr()
    assert main(["run", str(out / "scene.toml"), "--resume", str(out)]) == 0
    assert "checkpoint.npz: unreadable" in caplog.text
    assert "resuming from the previous checkpoint checkpoint_prev.npz (t = 0.008)" in caplog.text
    assert json.loads((out / "summary.json").read_text())["status"] == "ok"
    again = read_diagnostics(out / "diagnostics.csv")
    np.testing.assert_array_equal(again["t"], ref["t"])  # the steps after the previous checkpoint, redone
    np.testing.assert_allclose(again["area"], ref["area"], rtol=1e-12)
    for f in (ck, prev):
        f.write_bytes(b"PK\x03\x04 not a zip")
    assert main(["run", str(out / "scene.toml"), "--resume", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("fem-cell: error: ") and "checkpoint.npz: unreadable" in err and "previous" in err
    assert len(err.splitlines()) == 1


def test_several_mpi_processes_are_refused(monkeypatch, capsys, scenes_dir, tmp_path):
    """Under mpirun -n 2 each process would run the scene and write the same folder: both stop, rank 0 says why."""
    for rank, expect_line in (("0", True), ("1", False)):
        monkeypatch.setenv("OMPI_COMM_WORLD_SIZE", "2")
        monkeypatch.setenv("OMPI_COMM_WORLD_RANK", rank)
        assert main(["run", str(scenes_dir / "circle.toml"), "--out", str(tmp_path / "x")]) == 2
        err = capsys.readouterr().err.strip()
        assert (err == "fem-cell: error: fem-cell run: started as 2 MPI processes (e.g. mpirun -n 2); a fem_cell "
                "run is one serial process, and 2 copies would write the same folder: start it without mpirun"
                ) if expect_line else err == ""
    assert not (tmp_path / "x").exists()
    monkeypatch.setenv("OMPI_COMM_WORLD_SIZE", "1")
    assert main(["check", str(scenes_dir / "circle.toml")]) == 0  # one process is a run


def test_mpirun_starts_one_refusal_not_two_runs(scenes_dir, tmp_path):
    import os
    import shutil

    # the launcher of the MPI mpi4py is built on: the environment's own (a PyPI wheel's MPICH) before the system's
    own = Path(sys.executable).parent / "mpirun"
    mpirun = str(own) if own.exists() else shutil.which("mpirun")
    if mpirun is None:
        pytest.skip("mpirun is not installed")
    version = subprocess.run([mpirun, "--version"], capture_output=True, text=True, timeout=60)
    is_openmpi = "Open MPI" in version.stdout + version.stderr
    root = ["--allow-run-as-root"] if is_openmpi and os.geteuid() == 0 else []  # Open MPI refuses root without it
    # this process may be an MPI singleton already (mpi4py loaded): its variables would confuse a new mpirun
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_", "PMI_"))}
    r = subprocess.run([mpirun, *root, "-n", "2", sys.executable, "-m", "fem_cell.cli", "run",
                        str(scenes_dir / "circle.toml"), "--out", str(tmp_path / "x")],
                       capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 2
    assert (r.stdout + r.stderr).count("started as 2 MPI processes") == 1
    assert not (tmp_path / "x").exists()
