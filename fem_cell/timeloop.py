"""The time loop shared by the FD reference and the FE solver.

A solver implements the :class:`Stepper` protocol (one step, its own
diagnostics and field files); :func:`run` does everything around it, the
same way for both methods:

* step from ``t = 0`` to ``scene.T`` with ``dt = scene.dt`` or the stepper's
  stable default; when less than two steps are left, the last two share the
  rest (:func:`step_size`: never a sliver of a last step);
* every ``stepper.velocity_lag`` steps, a row of ``diagnostics.csv`` (t, area,
  perimeter, centroid, and the velocity from the centroid difference over
  those steps, as in the paper, plus the stepper's extra keys), flushed;
* every ``output.every`` in time, ParaView fields (the stepper's) and the
  boundary polyline (``boundary.pvd``), and a checkpoint of the state
  (written atomically, the previous one kept as ``checkpoint_prev.npz``);
* checks that stop a run with one clear message: non-finite diagnostics, the
  cell reaching the grid edge (unless ``grid.follow``), and any
  :class:`~fem_cell.errors.SolverFailure` the stepper raises. Whatever
  happens, ``diagnostics.csv``, ``summary.json`` (with ``status``), the plots
  and the last checkpoint are left readable, and the message says how to
  resume (``fem-cell run SCENE --resume DIR``);
* SIGTERM or SIGINT (a scheduler's notice, Ctrl-C): the step in progress is
  finished, a checkpoint and ``summary.json`` (status ``"interrupted"``)
  written, and :class:`~fem_cell.errors.RunInterrupted` raised (exit 3);
* ``summary.json``'s ``vx, vy``: the least-squares slope of the centroid over
  the last :data:`VELOCITY_WINDOW` of the run (named in ``velocity_window``).

A resumed run (``resume=True``) is the run that was never stopped: the rows
after its checkpoint are dropped, the collections rebuilt from the field
files up to it, and the loop's own state (output count, next output time)
comes from the checkpoint, so the outputs are those of the uninterrupted run
(``tests/test_kill_resume.py`` kills real runs to check it).
"""

from __future__ import annotations

import logging
import math
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .errors import RunInterrupted, SolverFailure
from .io import (
    DiagnosticsWriter,
    PVDCollection,
    iter_pvd,
    read_checkpoint,
    read_diagnostics,
    rebuild_collections,
    truncate_diagnostics,
    versions,
    write_checkpoint,
    write_polyline_vtu,
    write_summary,
)
from .scene import Scene, to_toml

__all__ = ["Stepper", "run", "step_size", "velocity_fit", "CHECKPOINT"]

log = logging.getLogger(__name__)

#: Cells of margin the boundary must keep from the grid edge (ENO stencil width).
EDGE_MARGIN_CELLS = 2

#: The checkpoint's file name in a run folder (the one before it: ``checkpoint_prev.npz``).
CHECKPOINT = "checkpoint.npz"

#: summary.json's vx, vy: the centroid's least-squares slope over this last fraction of the run.
VELOCITY_WINDOW = 0.1


@runtime_checkable
class Stepper(Protocol):
    """One solver's state and step; see the module docstring for who does what."""

    name: str
    t: float
    steps: int
    velocity_lag: int

    def suggested_dt(self) -> float: ...

    def advance(self, dt: float) -> float: ...

    def diagnostics(self) -> dict[str, float]: ...

    def boundary(self) -> np.ndarray: ...

    def write_fields(self, out_dir: Path, index: int) -> list[Path]: ...

    def stage_times(self) -> dict[str, float]: ...

    def save_state(self, path: Path) -> None: ...


class _Signals:
    """SIGTERM and SIGINT set a flag (the loop finishes the step and stops cleanly); a second one aborts."""

    def __init__(self) -> None:
        self.received: str | None = None
        self._old: dict[int, Any] = {}

    def __enter__(self) -> "_Signals":
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGTERM, signal.SIGINT):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        if self.received is not None:  # asked twice: stop now (the last checkpoint stays)
            raise KeyboardInterrupt
        self.received = signal.Signals(signum).name
        log.warning("%s: finishing the step, then writing a checkpoint and the summary", self.received)

    def __exit__(self, *exc: Any) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


def step_size(dt: float, remaining: float) -> float:
    """The step to request with ``remaining`` time left: ``dt``, except near the end.

    The last two steps share what is left when it is between one and two
    ``dt`` (no sliver of a last step, whose centroid difference would be a
    poor velocity); a remaining time within ``1e-6`` of ``dt`` is one step.
    """
    if remaining <= dt * (1.0 + 1e-6):
        return remaining
    if remaining < 2.0 * dt:
        return 0.5 * remaining
    return dt


def velocity_fit(diag: dict[str, np.ndarray], fraction: float = VELOCITY_WINDOW) -> dict[str, Any]:
    """Centroid velocity: the least-squares slope of ``xc`` and ``yc`` against ``t`` over the last rows.

    The window is the last ``fraction`` of the time run (at least the last
    three rows); the returned dict names it.
    """
    t = np.asarray(diag["t"], dtype=float)
    out: dict[str, Any] = {"vx": math.nan, "vy": math.nan,
                           "window": {"fit": "least-squares slope of (xc, yc) against t", "t0": None, "t1": None,
                                      "rows": 0, "fraction": fraction}}
    if len(t) < 2:
        return out
    t1 = t[-1]
    sel = np.flatnonzero(t >= t1 - fraction * (t1 - t[0]))
    if len(sel) < 3:
        sel = np.arange(max(0, len(t) - 3), len(t))
    tt = t[sel]
    if np.ptp(tt) <= 0:
        return out
    A = np.c_[tt - tt.mean(), np.ones_like(tt)]
    (vx, _), *_ = np.linalg.lstsq(A, np.asarray(diag["xc"], dtype=float)[sel], rcond=None)
    (vy, _), *_ = np.linalg.lstsq(A, np.asarray(diag["yc"], dtype=float)[sel], rcond=None)
    out.update(vx=float(vx), vy=float(vy))
    out["window"].update(t0=float(tt[0]), t1=float(tt[-1]), rows=int(len(sel)))
    return out


class _Run:
    """Book-keeping of one run (kept out of :func:`run` so the loop reads plainly)."""

    def __init__(self, scene: Scene, stepper: Stepper, out_dir: Path, checkpoint: dict | None):
        self.scene, self.stepper, self.out = scene, stepper, out_dir
        self.fields_dir = out_dir / "fields"
        self.fields_dir.mkdir(parents=True, exist_ok=True)
        self.every = scene["output.every"]
        self.boundaries: list[tuple[float, np.ndarray]] = []
        self.last_row: dict[str, float] | None = None
        self.last_row_steps = stepper.steps
        self.n_out = 0
        self.out_times: list[float] = []
        self.next_out = stepper.t
        self.checkpoint: tuple[float, Path] | None = None
        self.t_wall0 = time.perf_counter()
        resume = checkpoint is not None
        if resume:
            self._restore(checkpoint)
        self.csv = DiagnosticsWriter(out_dir / "diagnostics.csv", append=resume)
        self.boundary_pvd = PVDCollection(out_dir / "boundary.pvd", append=resume)

    def _restore(self, ck: dict) -> None:
        """Cut the outputs back to the checkpoint: rows after it dropped, collections rebuilt from disk."""
        st = self.stepper
        if "loop_out_times" in ck:
            self.out_times = [float(x) for x in ck["loop_out_times"]]
            self.next_out = float(ck["loop_next_out"])
        else:  # a checkpoint of an older version: outputs up to its time
            pvd = self.out / "boundary.pvd"
            entries = list(iter_pvd(pvd)) if pvd.exists() else []
            self.out_times = [t for t, _ in entries if t <= st.t * (1 + 1e-12)]
            self.next_out = st.t + self.every
        self.n_out = len(self.out_times)
        self.last_row = truncate_diagnostics(self.out / "diagnostics.csv", st.steps)
        self.last_row_steps = int(self.last_row["steps"]) if self.last_row else st.steps
        rebuild_collections(self.fields_dir, self.out_times, {"boundary": self.out / "boundary.pvd"})
        self.checkpoint = (st.t, self.out / CHECKPOINT)

    def row(self) -> dict[str, float]:
        st = self.stepper
        d = dict(st.diagnostics())
        missing = {"area", "perimeter", "xc", "yc"} - set(d)
        if missing:
            raise TypeError(f"{st.name} stepper diagnostics lack {sorted(missing)}")
        row = {"t": st.t, "area": d.pop("area"), "perimeter": d.pop("perimeter"), "xc": d.pop("xc"),
               "yc": d.pop("yc"), "vx": math.nan, "vy": math.nan}
        prev = self.last_row
        if prev is not None and st.t > prev["t"]:
            row["vx"] = (row["xc"] - prev["xc"]) / (st.t - prev["t"])
            row["vy"] = (row["yc"] - prev["yc"]) / (st.t - prev["t"])
        row["steps"] = st.steps
        row.update(d)
        bad = [k for k, v in row.items() if isinstance(v, float) and not math.isfinite(v) and k not in ("vx", "vy")]
        self.csv.write(row)
        if bad:
            raise SolverFailure(f"non-finite {', '.join(bad)} at t = {st.t:.6g} (step {st.steps}): the solution has "
                                f"blown up; reduce time.dt (used {self.dt:.4g})", t=st.t, step=st.steps)
        self.last_row, self.last_row_steps = row, st.steps
        return row

    def check_edges(self, poly: np.ndarray) -> None:
        if self.scene["grid.follow"]:
            return
        x0, x1, y0, y1 = self.scene.extent
        m = EDGE_MARGIN_CELLS * self.scene.h
        lo, hi = poly.min(axis=0), poly.max(axis=0)
        if lo[0] < x0 + m or hi[0] > x1 - m or lo[1] < y0 + m or hi[1] > y1 - m:
            raise SolverFailure(
                f"the cell reached the edge of the grid at t = {self.stepper.t:.6g} (boundary spans x in "
                f"[{lo[0]:.3f}, {hi[0]:.3f}], y in [{lo[1]:.3f}, {hi[1]:.3f}]; grid.extent = "
                f"{list(self.scene.extent)}): enlarge grid.extent, or set grid.follow = true",
                t=self.stepper.t, step=self.stepper.steps)

    def output(self) -> None:
        st = self.stepper
        poly = st.boundary()
        self.boundaries.append((st.t, np.array(poly)))
        if self.scene["output.fields"]:
            st.write_fields(self.fields_dir, self.n_out)
            f = write_polyline_vtu(self.fields_dir / f"boundary_{self.n_out:04d}.vtu", poly)
            self.boundary_pvd.add(st.t, f)
        self.out_times.append(st.t)
        self.n_out += 1
        self.next_out += self.every
        self.write_checkpoint()

    def write_checkpoint(self) -> None:
        """The stepper's state plus the loop's (output count and times), atomically; the previous one kept."""
        st = self.stepper
        ck = self.out / CHECKPOINT
        write_checkpoint(ck, st.save_state, {"loop_n_out": self.n_out, "loop_next_out": self.next_out,
                                             "loop_out_times": np.array(self.out_times, dtype=float)})
        self.checkpoint = (st.t, ck)

    def summary(self, status: str, message: str = "") -> dict[str, Any]:
        st, row = self.stepper, self.last_row or {}
        diag = read_diagnostics(self.out / "diagnostics.csv")
        vel = velocity_fit(diag)
        s = {"status": status, "message": message, "method": st.name,
             **{k: row.get(k) for k in ("t", "area", "perimeter", "xc", "yc")},
             "vx": vel["vx"], "vy": vel["vy"], "velocity_window": vel["window"],
             "steps": st.steps, "dt": self.dt, "wall_time_s": time.perf_counter() - self.t_wall0,
             "stage_times_s": st.stage_times(), "outputs": self.n_out,
             "checkpoint": {"t": self.checkpoint[0], "file": self.checkpoint[1].name} if self.checkpoint else None,
             "scene": self.scene.to_dict(), "versions": versions()}
        write_summary(self.out / "summary.json", s)
        return s

    def resume_hint(self) -> str:
        ck = self.checkpoint
        if not ck or not hasattr(self.stepper, "load_state"):
            return ""
        return (f"; resume from the checkpoint at t = {ck[0]:.6g} with `fem-cell run {self.out}/scene.toml "
                f"--resume {self.out}` (add --set KEY=VALUE to change, e.g., time.dt)")

    def plots(self) -> Path | None:
        if not self.scene["output.plots"]:
            return None
        from .plots import plot_run

        diag = read_diagnostics(self.out / "diagnostics.csv")
        if len(diag["t"]) == 0:
            return None
        return plot_run(self.out, diag, self.boundaries, title=f"{self.scene.source} ({self.stepper.name})",
                        extent=None if self.scene["grid.follow"] else self.scene.extent)


def run(scene: Scene, stepper: Stepper, out_dir: str | Path, *, progress: bool | None = None,
        resume: bool = False, checkpoint: str | Path | None = None) -> dict[str, Any]:
    """Run ``stepper`` from its current state to ``scene.T`` and write all outputs into ``out_dir``.

    Parameters
    ----------
    scene : Scene
        The validated scene (end time, output cadence, grid extent).
    stepper : Stepper
        The solver, in its initial state (or restored from a checkpoint when
        ``resume``).
    out_dir : path
        Output folder; created if needed.
    progress : bool, optional
        Show a progress bar; default: only when stderr is a terminal.
    resume : bool
        Continue a stopped run in ``out_dir``: the stepper must have been
        restored from ``checkpoint``. The rows after the checkpoint are
        dropped from ``diagnostics.csv`` and the collections rebuilt from
        the field files up to it, so that the outputs end up those of a run
        that was never stopped.
    checkpoint : path, optional
        The checkpoint the stepper was restored from (default
        ``out_dir/checkpoint.npz``).

    Returns
    -------
    dict
        The summary (also written to ``summary.json``).

    Raises
    ------
    SolverFailure
        After writing every output, with the reason and how to resume.
    RunInterrupted
        After SIGTERM or SIGINT: the step in progress is finished, then the
        checkpoint and ``summary.json`` (status ``"interrupted"``) written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "scene.toml").write_text(to_toml(scene))
    ck_data = None
    if resume:
        ck_data = read_checkpoint(Path(checkpoint) if checkpoint else out / CHECKPOINT)
    r = _Run(scene, stepper, out, ck_data)
    T = scene.T
    r.dt = dt = scene.dt or stepper.suggested_dt()
    every = scene["output.every"]
    lag = max(1, int(stepper.velocity_lag))
    if not (dt > 0 and math.isfinite(dt)):
        raise SolverFailure(f"{stepper.name}: time step {dt!r} is not a positive number")
    log.info("%s: T = %g, dt = %.4g (%d steps), output every %g", stepper.name, T, dt, math.ceil(T / dt), every)

    from tqdm import tqdm

    show = sys.stderr.isatty() if progress is None else progress
    bar = tqdm(total=T, initial=stepper.t, disable=not show, unit="t", desc=f"{stepper.name} run",
               bar_format="{l_bar}{bar}| t={n:.4f}/{total:.4f} [{elapsed}<{remaining}]")
    eps = 1e-9 * T
    with _Signals() as signals:
        try:
            if not resume:
                r.row()
                r.output()
            while stepper.t < T - eps:
                t_before = stepper.t
                taken = stepper.advance(step_size(dt, T - stepper.t))
                if not (taken > 0):
                    raise SolverFailure(f"{stepper.name}: a step of dt = {taken!r} did not advance the time")
                bar.update(stepper.t - t_before)
                last = stepper.t >= T - eps
                if stepper.steps - r.last_row_steps >= lag or last:
                    row = r.row()
                    r.check_edges(stepper.boundary())
                    bar.set_postfix(area=f"{row['area']:.4f}", refresh=False)
                if stepper.t >= r.next_out - eps or last:
                    r.output()
                if signals.received and not last:
                    bar.close()
                    r.write_checkpoint()
                    msg = (f"interrupted by {signals.received} at t = {stepper.t:.6g} (step {stepper.steps}); "
                           f"outputs, checkpoint and summary are in {out}/" + r.resume_hint())
                    r.summary("interrupted", msg)
                    r.plots()
                    r.csv.close()
                    raise RunInterrupted(msg, signals.received, t=stepper.t)
        except (SolverFailure, KeyboardInterrupt) as exc:
            bar.close()
            interrupted = isinstance(exc, KeyboardInterrupt)
            try:
                stepper.save_state(out / "failed_state.npz")
            except Exception:  # the state may be too broken to save; the checkpoint still is
                log.warning("could not save the failed state", exc_info=True)
            how = (f"; outputs up to t = {r.last_row['t'] if r.last_row else 0:.6g} are in {out}/"
                   + r.resume_hint())
            msg = ("interrupted" if interrupted else str(exc)) + how
            r.summary("interrupted" if interrupted else "failed", msg)
            r.plots()
            r.csv.close()
            if interrupted:
                raise
            raise SolverFailure(msg, t=stepper.t, step=stepper.steps) from None
    bar.close()
    summary = r.summary("ok")
    png = r.plots()
    r.csv.close()
    summary["png"] = str(png) if png else None
    return summary
