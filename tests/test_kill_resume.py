"""Kill real ``fem-cell run`` processes at seeded random moments, resume them, and compare with a run never stopped.

What a user (or a cluster scheduler) does: SIGKILL (no warning; the process
may be in the middle of writing a checkpoint or a collection) or SIGTERM (the
run finishes its step, writes a checkpoint and summary.json, exits 3), then
``fem-cell run DIR/scene.toml --resume DIR``, as often as it takes. The
resumed folder must be the uninterrupted run's folder: the same diagnostics
rows (t and every value, to round-off: the states are restored bit for bit,
so in practice exactly), every collection listing every field file at the
same times, and the same final state. The FE scene uses BDF2 for b and a
window that follows the cell, so that the saved BDF2 level, the step-size
cap and the grid shift all take part.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fem_cell.io import iter_pvd, read_diagnostics

REPO = Path(__file__).resolve().parent.parent
CIRCLE = str(REPO / "demos" / "scenes" / "circle.toml")

#: Small, fast scenes: FE P1 with BDF2 in a following window (~25 steps), FD on a coarse grid (~800 steps).
SCENES = {
    "fe": ["--method", "fe", "--set", "grid.h=0.0666666666666666", "--set", "grid.extent=[-1.5, 1.5, -1.5, 1.5]",
           "--set", "grid.follow=true", "--set", "method.fe.mesh_size=0.1", "--set", "method.fe.time_scheme=bdf2",
           "--set", "time.T=0.1", "--set", "output.every=0.01", "--set", "output.plots=false"],
    "fd": ["--method", "fd", "--set", "grid.h=0.05", "--set", "grid.extent=[-1.0, 1.4, -1.0, 1.0]",
           "--set", "time.T=0.02", "--set", "output.every=0.002", "--set", "method.fd.velocity_lag=20",
           "--set", "method.fd.reinit_every=10", "--set", "output.plots=false"],
}


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "fem_cell.cli", *args]


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _uninterrupted(method: str, out: Path) -> float:
    t0 = time.perf_counter()
    r = subprocess.run(_cli("run", CIRCLE, "--out", str(out), *SCENES[method]), capture_output=True, text=True,
                       env=_env(), cwd=REPO)
    assert r.returncode == 0, r.stderr
    return time.perf_counter() - t0


@pytest.fixture(scope="module")
def references(tmp_path_factory):
    """The run never stopped of a method (made once, when first asked for) and its wall time (to spread the
    kill moments over)."""
    base = tmp_path_factory.mktemp("reference")
    cache: dict[str, tuple[Path, float]] = {}

    def get(method: str) -> tuple[Path, float]:
        if method not in cache:
            cache[method] = (base / method, _uninterrupted(method, base / method))
        return cache[method]

    return get


def _rows(csv_path: Path) -> int:
    """Complete data rows of a diagnostics file being written (0 before it exists)."""
    try:
        text = csv_path.read_text()
    except FileNotFoundError:
        return 0
    return max(text.count("\n") - 1, 0)


def _stop_and_resume(method: str, out: Path, n_rows: int, signals: list[int], seed: int) -> int:
    """Start the run, send each of ``signals`` at a random moment (resuming in between), then resume to the end.

    The moment is counted in steps, not seconds (so it does not depend on the machine's speed or on a
    cold JIT cache): once the run has written a random number of further diagnostics rows, out of the
    ``n_rows`` of the uninterrupted run. Returns how many signals hit a running process.
    """
    rng = np.random.default_rng(seed)
    hits = 0
    cmd = _cli("run", CIRCLE, "--out", str(out), *SCENES[method])
    for sig in signals:
        p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(), cwd=REPO)
        done = _rows(out / "diagnostics.csv")
        target = done + int(rng.integers(1, max(2, (n_rows - done) // 2)))
        start = time.perf_counter()
        while p.poll() is None and _rows(out / "diagnostics.csv") < target and time.perf_counter() - start < 600:
            time.sleep(0.002)
        if p.poll() is None:
            p.send_signal(sig)
            hits += 1
        stdout, stderr = p.communicate(timeout=600)
        if sig == signal.SIGTERM and p.returncode == 3:
            assert "interrupted by SIGTERM" in stderr and f"--resume {out}" in stderr, stderr
            assert len(stderr.strip().splitlines()) <= 2, stderr  # the warning and the one line, no traceback
            assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
        elif p.returncode == -sig:  # killed, or (SIGTERM) arrived after the loop, while the process was exiting
            assert sig == signal.SIGKILL or json.loads((out / "summary.json").read_text())["status"] == "ok"
        else:
            assert p.returncode == 0, stderr
        cmd = _cli("run", str(out / "scene.toml"), "--resume", str(out))
    r = subprocess.run(cmd, capture_output=True, text=True, env=_env(), cwd=REPO)
    assert r.returncode == 0, r.stderr
    return hits


def _collections(folder: Path) -> dict[str, list[tuple[float, str]]]:
    pvds = [folder / "boundary.pvd", *sorted((folder / "fields").glob("*.pvd"))]
    return {p.name: [(t, f.relative_to(folder).as_posix()) for t, f in iter_pvd(p)] for p in pvds if p.exists()}


def _assert_same_run(ref: Path, out: Path) -> None:
    a, b = read_diagnostics(ref / "diagnostics.csv"), read_diagnostics(out / "diagnostics.csv")
    assert list(a) == list(b)
    assert len(b["t"]) == len(a["t"]), f"{len(b['t'])} rows, the uninterrupted run has {len(a['t'])}"
    assert np.all(np.diff(b["t"]) > 0), "t must increase row by row (no repeated rows)"
    for k in a:  # round-off: the restored state is the saved one bit for bit
        np.testing.assert_allclose(b[k], a[k], rtol=1e-12, atol=1e-300, equal_nan=True, err_msg=k)
    ca, cb = _collections(ref), _collections(out)
    assert cb == ca
    listed = set()
    for pvd in [out / "boundary.pvd", *(out / "fields").glob("*.pvd")]:
        for _, f in iter_pvd(pvd):
            assert f.is_file(), f
            listed.add(f.resolve())
    # every field file is in a collection (the NAME_NNNN files, and the datasets of the fe_b/ one-step files)
    on_disk = {f.resolve() for f in (out / "fields").glob("*_[0-9]*.*") if f.suffix != ".pvd"}
    on_disk |= {f.resolve() for f in (out / "fields").glob("*/*.pvtu")}
    assert on_disk == listed
    with np.load(ref / "checkpoint.npz") as za, np.load(out / "checkpoint.npz") as zb:
        for k in ("psi", "b", "t", "steps"):
            if k in za.files:
                np.testing.assert_allclose(zb[k], za[k], rtol=1e-12, atol=0, err_msg=k)
    assert json.loads((out / "summary.json").read_text())["status"] == "ok"


@pytest.mark.parametrize("method", [pytest.param("fe", marks=pytest.mark.fenics), "fd"])
def test_stopped_and_resumed_run_is_the_uninterrupted_run(references, tmp_path, method):
    """SIGTERM, resume, SIGKILL of the resumed run, resume to the end: the uninterrupted run's outputs."""
    ref, _ = references(method)
    n_rows = len(read_diagnostics(ref / "diagnostics.csv")["t"])
    hits = _stop_and_resume(method, tmp_path / "run", n_rows, [signal.SIGTERM, signal.SIGKILL], seed=7)
    _assert_same_run(ref, tmp_path / "run")
    assert hits >= 1, "the signals came after the run had finished: nothing was tested"


@pytest.mark.slow
@pytest.mark.parametrize("method", [pytest.param("fe", marks=pytest.mark.fenics), "fd"])
@pytest.mark.parametrize("sig,seed", [(signal.SIGKILL, 1), (signal.SIGKILL, 2), (signal.SIGKILL, 3),
                                      (signal.SIGTERM, 4)], ids=["KILL-1", "KILL-2", "KILL-3", "TERM-4"])
def test_many_stops_at_random_moments(references, tmp_path, method, sig, seed):
    ref, _ = references(method)
    n_rows = len(read_diagnostics(ref / "diagnostics.csv")["t"])
    hits = _stop_and_resume(method, tmp_path / "run", n_rows, [sig] * 4, seed=seed)
    _assert_same_run(ref, tmp_path / "run")
    assert hits >= 1
