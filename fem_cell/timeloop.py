"""The time loop shared by the FD reference and the FE solver.

A solver implements the :class:`Stepper` protocol (one step, its own
diagnostics and field files); :func:`run` does everything around it, the
same way for both methods:

* step from ``t = 0`` to ``scene.T`` with ``dt = scene.dt`` or the stepper's
  stable default (the last step is shortened to land on T);
* every ``stepper.velocity_lag`` steps, a row of ``diagnostics.csv`` (t, area,
  perimeter, centroid, and the velocity from the centroid difference over
  those steps, as in the paper, plus the stepper's extra keys), flushed;
* every ``output.every`` in time, ParaView fields (the stepper's) and the
  boundary polyline (``boundary.pvd``), and a checkpoint of the state;
* checks that stop a run with one clear message: non-finite diagnostics, the
  cell reaching the grid edge (unless ``grid.follow``), and any
  :class:`~fem_cell.errors.SolverFailure` the stepper raises. Whatever
  happens, ``diagnostics.csv``, ``summary.json`` (with ``status``), the plots
  and the last checkpoint are left readable, and the message says how to
  resume (``fem-cell run SCENE --resume DIR``).
"""

from __future__ import annotations

import logging
import math
import sys
import time
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .errors import SolverFailure
from .io import DiagnosticsWriter, PVDCollection, read_diagnostics, versions, write_polyline_vtu, write_summary
from .scene import Scene, to_toml

__all__ = ["Stepper", "run"]

log = logging.getLogger(__name__)

#: Cells of margin the boundary must keep from the grid edge (ENO stencil width).
EDGE_MARGIN_CELLS = 2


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


class _Run:
    """Book-keeping of one run (kept out of :func:`run` so the loop reads plainly)."""

    def __init__(self, scene: Scene, stepper: Stepper, out_dir: Path, append: bool):
        self.scene, self.stepper, self.out = scene, stepper, out_dir
        self.fields_dir = out_dir / "fields"
        self.fields_dir.mkdir(parents=True, exist_ok=True)
        self.csv = DiagnosticsWriter(out_dir / "diagnostics.csv", append=append)
        self.boundary_pvd = PVDCollection(out_dir / "boundary.pvd", append=append)
        self.boundaries: list[tuple[float, np.ndarray]] = []
        self.last_row: dict[str, float] | None = None
        self.last_row_steps = 0
        self.n_out = 0
        self.checkpoint: tuple[float, Path] | None = None
        self.t_wall0 = time.perf_counter()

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
        ck = self.out / "checkpoint.npz"
        st.save_state(ck)
        self.checkpoint = (st.t, ck)
        self.n_out += 1

    def summary(self, status: str, message: str = "") -> dict[str, Any]:
        st, row = self.stepper, self.last_row or {}
        s = {"status": status, "message": message, "method": st.name,
             **{k: row.get(k) for k in ("t", "area", "perimeter", "xc", "yc", "vx", "vy")},
             "steps": st.steps, "dt": self.dt, "wall_time_s": time.perf_counter() - self.t_wall0,
             "stage_times_s": st.stage_times(), "outputs": self.n_out,
             "checkpoint": {"t": self.checkpoint[0], "file": self.checkpoint[1].name} if self.checkpoint else None,
             "scene": self.scene.to_dict(), "versions": versions()}
        write_summary(self.out / "summary.json", s)
        return s

    def plots(self) -> Path | None:
        if not self.scene["output.plots"]:
            return None
        from .plots import plot_run

        diag = read_diagnostics(self.out / "diagnostics.csv")
        if len(diag["t"]) == 0:
            return None
        return plot_run(self.out, diag, self.boundaries, title=f"{self.scene.source} ({self.stepper.name})",
                        extent=self.scene.extent)


def run(scene: Scene, stepper: Stepper, out_dir: str | Path, *, progress: bool | None = None,
        resume: bool = False) -> dict[str, Any]:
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
        restored from ``out_dir/checkpoint.npz``; rows are appended.

    Returns
    -------
    dict
        The summary (also written to ``summary.json``).

    Raises
    ------
    SolverFailure
        After writing every output, with the reason and how to resume.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "scene.toml").write_text(to_toml(scene))
    r = _Run(scene, stepper, out, append=resume)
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
    next_out = stepper.t
    if not resume:
        r.row()
    else:
        next_out = stepper.t + every
        r.n_out = len(list(r.fields_dir.glob("boundary_*.vtu")))
    try:
        if not resume:
            r.output()
            next_out += every
        eps = 1e-9 * T
        while stepper.t < T - eps:
            t_before = stepper.t
            taken = stepper.advance(min(dt, T - stepper.t))
            if not (taken > 0):
                raise SolverFailure(f"{stepper.name}: a step of dt = {taken!r} did not advance the time")
            bar.update(stepper.t - t_before)
            last = stepper.t >= T - eps
            if stepper.steps - r.last_row_steps >= lag or last:
                row = r.row()
                r.check_edges(stepper.boundary())
                bar.set_postfix(area=f"{row['area']:.4f}", refresh=False)
            if stepper.t >= next_out - eps or last:
                r.output()
                next_out += every
    except (SolverFailure, KeyboardInterrupt) as exc:
        bar.close()
        interrupted = isinstance(exc, KeyboardInterrupt)
        try:
            stepper.save_state(out / "failed_state.npz")
        except Exception:  # the state may be too broken to save; the checkpoint still is
            log.warning("could not save the failed state", exc_info=True)
        ck = r.checkpoint
        how = (f"; outputs up to t = {r.last_row['t'] if r.last_row else 0:.6g} are in {out}/"
               + (f"; resume from the checkpoint at t = {ck[0]:.6g} with "
                  f"`fem-cell run {out}/scene.toml --resume {out}` (add --set KEY=VALUE to change, e.g., time.dt)"
                  if ck and hasattr(stepper, "load_state") else ""))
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
