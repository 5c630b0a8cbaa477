"""The fem-cell command: exit codes and messages as a new user meets them."""

import subprocess
import sys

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


def test_failed_run_resumes_from_its_checkpoint(tmp_path, capsys, scenes_dir):
    """A blow-up keeps the outputs and prints a resume command; that command (with a stable dt) finishes."""
    import json

    from fem_cell.io import read_diagnostics

    out = tmp_path / "run"
    base = [str(scenes_dir / "circle.toml"), "--method", "fd", "--out", str(out), "--set", "grid.h=0.1",
            "--set", "grid.extent=[-1.0, 1.4, -1.0, 1.0]", "--set", "time.T=0.01", "--set", "output.every=0.002"]
    # dt = h^2/(2 b0): twice the FTCS limit, blows up after the first checkpoints
    assert main(["run", *base, "--set", "time.dt=0.00025"]) == 3
    err = capsys.readouterr().err
    assert "blew up" in err and f"fem-cell run {out}/scene.toml --resume {out}" in err
    assert json.loads((out / "summary.json").read_text())["status"] == "failed"
    rows_before = len(read_diagnostics(out / "diagnostics.csv")["t"])
    assert main(["run", str(out / "scene.toml"), "--resume", str(out), "--set", "time.dt=0.0001"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["t"] == pytest.approx(0.01)
    assert len(read_diagnostics(out / "diagnostics.csv")["t"]) > rows_before  # appended, not rewritten
