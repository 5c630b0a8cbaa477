"""`fem-cell warmup` leaves nothing to compile for the default runs; the cache folder's bad cases are one line.

The first (slow tier): a warm-up into an empty cache folder, then, in a new process, the default FE run
(moving mesh and remeshed), the FD run and the traveling domain at the scenes' own grids, with the compile
meter on: no kernel compiled, no form built (``benchmarks/bench_startup.py`` times the same).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO

SCENE = str(REPO / "demos" / "scenes" / "circle.toml")

#: In a fresh process: the default runs at the paper's grid (not the warm-up's), timed by the compile meter.
FIRST_RUNS = f"""
import json, sys, tempfile
import fem_cell
from fem_cell.compile_meter import CompileMeter
from fem_cell.cli import main
with CompileMeter() as meter, tempfile.TemporaryDirectory() as out:
    for sets in (["time.T=0.05"], ["time.T=0.01", "method.fe.mesh_motion=remesh"],
                 ["time.T=0.0025", "method.name=fd"]):
        args = ["run", {SCENE!r}, "--out", out + "/" + str(len(sets))]
        for s in sets + ["output.plots=false"]:
            args += ["--set", s]
        assert main(args) == 0
    assert main(["traveling", "--out", out + "/trav", "--set", "traveling.iterations=2",
                 "--set", "traveling.m=60", "--set", "traveling.n=400"]) in (0, 3)
with CompileMeter() as control:  # the meter sees a compile when there is one
    import numba
    numba.njit(lambda x: x + 1)(1)
print(json.dumps({{"kernels": meter.kernels, "forms": meter.ffcx_builds, "control": control.compiled}}))
"""


def _python(code: str, env: dict | None = None, timeout: float = 900) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO,
                          env=env or dict(os.environ), timeout=timeout)


@pytest.mark.slow  # a warm-up from nothing: about 35 CPU seconds
@pytest.mark.fenics
def test_first_runs_after_warmup_compile_nothing(tmp_path):
    env = _env(FEM_CELL_CACHE=str(tmp_path / "cache"))  # empty: everything compiles in the warm-up
    r = _python("from fem_cell.cli import main; main(['warmup', '--jobs', '1'])", env)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "kernels compiled" in r.stdout
    r = _python(FIRST_RUNS, env)
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(r.stdout.strip().splitlines()[-1])
    assert res["control"] == 1
    assert res["kernels"] == {} and res["forms"] == 0, f"compiled after the warm-up: {res}"


def test_warmup_if_needed_is_a_no_op_when_up_to_date(capsys):
    from fem_cell.cli import main
    from fem_cell.warmup import _versions, needed, stamp_path

    stamp = stamp_path()
    old = stamp.read_text() if stamp.is_file() else None
    try:
        stamp.write_text(json.dumps(_versions()) + "\n")  # as a warm-up that just finished
        assert needed() is None
        assert main(["warmup", "--if-needed"]) == 0
        assert "up to date" in capsys.readouterr().out
        stamp.write_text(json.dumps({**_versions(), "numba": "0.0.1"}) + "\n")
        assert "another numba" in needed()
    finally:
        if old is None:
            stamp.unlink()
        else:
            stamp.write_text(old)


def _env(**kw: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(kw)
    return env


def test_cache_folder_not_writable_is_one_line_and_a_temporary_folder(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    code = ("import os, fem_cell._runtime as r; print(r.cache_root()); print(os.environ['NUMBA_CACHE_DIR'])")
    r = _python(code, _env(FEM_CELL_CACHE=str(blocker / "cache")))
    assert r.returncode == 0, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "is not writable" in lines[0] and "FEM_CELL_CACHE" in lines[0], r.stderr
    root, numba_dir = r.stdout.split()
    assert Path(numba_dir) == Path(root) / "numba" and root in lines[0]
    assert not Path(root).exists()  # removed at exit


def test_stale_numba_cache_is_emptied_with_one_line(tmp_path):
    tag = f"py{sys.version_info.major}{sys.version_info.minor}"
    numba_dir = tmp_path / "numba" / "levelset_0123"
    numba_dir.mkdir(parents=True)
    stale = [numba_dir / f"_kernel-31.{tag}.nbi", numba_dir / f"_kernel-31.{tag}.1.nbc"]
    other_python = numba_dir / "_kernel-31.py30.nbi"
    for p in [*stale, other_python]:
        p.write_bytes(b"x")
    (tmp_path / "numba" / f"fem_cell-{tag}.txt").write_text("0.0.1\n")
    r = _python("import fem_cell", _env(FEM_CELL_CACHE=str(tmp_path)))
    assert r.returncode == 0, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "built by numba 0.0.1" in lines[0] and "compiles every kernel again" in lines[0]
    assert not any(p.exists() for p in stale) and other_python.exists()
    r = _python("import fem_cell", _env(FEM_CELL_CACHE=str(tmp_path)))
    assert r.returncode == 0 and r.stderr == ""  # rebuilt: no second notice


def test_wheel_route_refuses_an_old_python_in_one_line(tmp_path):
    fake = tmp_path / "python3.11"  # answers the route's two questions as a Python 3.11 would
    fake.write_text("#!/bin/sh\ncase \"$*\" in *version_info*) exit 1;; *) echo 3.11.9;; esac\n")
    fake.chmod(0o755)
    r = subprocess.run(["bash", str(REPO / ".ci" / "setup_current.sh")], capture_output=True, text=True,
                       env=dict(os.environ, PYTHON_CURRENT=str(fake)), timeout=60)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "3.11.9" in lines[0] and "needs Python >= 3.12" in lines[0], r.stderr
