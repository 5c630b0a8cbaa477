"""Convergence studies of the FE core against exact solutions (tests import these).

Run ``python -m fem_cell.fe.verify`` to print the tables of ``docs/fe_solver.md``.

* :func:`steady_disk_errors`: the disk at rest against :func:`~fem_cell.fe.exact.radial_steady`;
* :func:`moving_disk_errors`: :class:`~fem_cell.fe.exact.ShrinkingDisk` on its
  prescribed circle ``R(t)``, remeshed every step (b transferred each time) or with the mesh moved onto it.

  Both mesh ``meshes/disk.geo`` (:func:`~fem_cell.fe.meshing.mesh_geo`): gmsh
  meshes the exact circle, so the boundary nodes (and, on order-2 meshes, the
  mid-edge nodes) lie on it.
* :func:`flux_free_circle_errors`: the whole FE stepper with ``terms`` without
  ``"flux"`` against the ODE ``R' = A - C2/R``, ``xc' = B``;
* :func:`flux_free_circle_dt`: the same at fixed h and a ladder of fixed steps (the order in time
  of ``method.fe.coupling``); :func:`time_h_table` repeats that ladder over h (``--time-h``).
* :func:`pipeline_balances`: the whole stepper with b, its run-time balances (area rate, transfer
  excess, flux integral, cell count) against h (``--balances``).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import ufl
from dolfinx import fem

from ..gmsh_geo import meshes_dir
from ..model import ModelParams, protrusion_coefficients
from ..scene import scene_from_dict
from ..schema import SCHEMA, default
from . import dolfinx_compat as compat
from .actin import ActinSolver
from .ale import MovingMesh
from .exact import ShrinkingDisk, radial_steady
from .meshing import mesh_geo, resample_polygon
from .stepper import FEStepper

__all__ = ["Errors", "l2_error", "disk_geo", "steady_disk_errors", "moving_disk_errors", "flux_free_circle_errors",
           "DtRun", "flux_free_circle_dt", "time_h_table", "observed_rate", "table", "BalanceRun", "pipeline_balances"]


class Errors(NamedTuple):
    """Errors of one run.

    Attributes
    ----------
    h : float
        Mesh size.
    b_l2 : float
        ``||b_h - b||_{L2}`` (reference interpolated at degree + 2, raised quadrature).
    flux_max : float
        ``max |grad b|`` relative error over the boundary dofs.
    flux_rms : float
        Boundary-weighted RMS relative error of ``|grad b|``.
    flux_int : float
        Relative error of ``integral of d b / d n ds``.
    cells : int
    seconds : float
    """

    h: float
    b_l2: float
    flux_max: float
    flux_rms: float
    flux_int: float
    cells: int
    seconds: float


def l2_error(u, exact, degree_raise: int = 2) -> float:
    """``||u - exact||_{L2}`` with ``exact`` interpolated at degree ``p + degree_raise``."""
    V = u.function_space
    p = compat.element_degree(V)
    W = compat.function_space(V.mesh, "Lagrange", p + degree_raise)
    ue = fem.Function(W)
    ue.interpolate(exact)
    dx = ufl.dx(metadata={"quadrature_degree": 2 * (p + degree_raise) + 2})
    return math.sqrt(abs(fem.assemble_scalar(compat.form((u - ue) ** 2 * dx))))


def _flux_errors(fl, g_exact: float, integral_exact: float) -> tuple[float, float, float]:
    rel = fl.grad_b / g_exact - 1.0
    rms = math.sqrt(float(np.dot(fl.weights, rel**2) / fl.weights.sum()))
    return float(np.abs(rel).max()), rms, abs(fl.integral / integral_exact - 1.0)


def disk_geo() -> Path:
    """``meshes/disk.geo``: the disk of radius ``R`` centred at ``(xc, yc)``, target size ``lc``."""
    return meshes_dir() / "disk.geo"


def steady_disk_errors(h: float, degree: int = default("method.fe.degree"), order: int = 1, R: float = 0.5,
                       params: ModelParams | None = None, geo: str | Path | None = None) -> Errors:
    """The disk at rest: FE (degree, geometry order) vs the 1D radial solution.

    ``geo`` is the disk's ``.geo`` file (default :func:`disk_geo`).
    """
    p = params or ModelParams()
    t0 = time.perf_counter()
    ref = radial_steady(R, p.b0, p.gamma, p.diffusion_factor)
    geo = geo or disk_geo()
    cm = mesh_geo(geo, h, order=order, R=R)
    solver = ActinSolver(p, degree=degree)
    solver.set_mesh(cm)
    info = solver.solve_steady()
    if not info.converged:
        raise RuntimeError(f"Newton failed on the disk at h={h}: {info}")
    fl = solver.flux()
    e = l2_error(solver.b, lambda x: ref.b(np.minimum(np.hypot(x[0], x[1]), R)))
    fmax, frms, fint = _flux_errors(fl, ref.grad_b, 2 * math.pi * R * ref.grad_b)
    out = Errors(h, e, fmax, frms, fint, cm.num_cells, time.perf_counter() - t0)
    solver.close()
    return out


def moving_disk_errors(h: float, nsteps: int, degree: int = default("method.fe.degree"), order: int = 1,
                       scheme: str = default("method.fe.time_scheme"),
                       t0: float = 0.3, t1: float = 0.5, disk: ShrinkingDisk | None = None,
                       outside: str = default("method.fe.outside"), geo: str | Path | None = None,
                       transfer: str = default("method.fe.transfer"),
                       mesh_motion: str = default("method.fe.mesh_motion")) -> Errors:
    """The exact self-similar disk on its prescribed circle, remeshed every step or with the mesh moved onto it.

    Starts from the exact b at ``t0`` and takes ``nsteps`` equal steps to
    ``t1``; the errors are those at ``t1``. The circle shrinks for
    ``t >= 0.22`` (the default interval: every new dof lies inside the old
    mesh) and grows before (e.g. ``t0, t1 = 0.05, 0.15``: the transfer's
    ``outside`` rule sets b at the dofs the boundary has passed). ``geo`` is
    the disk's ``.geo`` file (default :func:`disk_geo`), meshed at radius
    ``R(t)`` every step with ``mesh_motion = "remesh"``; ``transfer`` is the rule b is moved by
    (``method.fe.transfer``). ``mesh_motion = "ale"`` instead moves the first mesh's nodes onto each circle
    (:class:`fem_cell.fe.ale.MovingMesh`: b is never transferred; a radial scaling is
    discrete harmonic, so the mesh scales rigidly) and solves with the node-velocity term.
    """
    d = disk or ShrinkingDisk()
    p = ModelParams(b0=d.b0, gamma=d.gamma, flux_form="half")
    start = time.perf_counter()
    dt = (t1 - t0) / nsteps
    ale = mesh_motion == "ale"
    solver = ActinSolver(p, degree=degree, scheme=scheme, outside=outside, transfer_rule=transfer, ale=ale)
    geo = geo or disk_geo()
    cm = mesh_geo(geo, h, order=order, R=d.R(t0))
    solver.set_mesh(cm)
    solver.b1.interpolate(d.b_xy(t0))
    moving = MovingMesh(cm) if ale else None
    th = np.linspace(0.0, 2.0 * math.pi, 1024, endpoint=False)
    unit_circle = np.column_stack([np.cos(th), np.sin(th)])
    t = t0
    for n in range(nsteps):
        t = t0 + (n + 1) * dt
        placed = None
        if moving is not None:
            placed = moving.place(resample_polygon(d.R(t) * unit_circle, h), solver.level_positions()[0])
        if placed is not None:
            solver.move_mesh(placed.cell_mesh, placed.x)
        else:
            cm = mesh_geo(geo, h, order=order, R=d.R(t))
            solver.set_mesh(cm)
            moving = MovingMesh(cm) if ale else None
        info = solver.step(dt)
        if not info.converged:
            raise RuntimeError(f"Newton failed at t={t}: {info}")
        solver.advance_levels()
    fl = solver.flux()
    R, g = d.R(t), d.grad_b(t)
    e = l2_error(solver.b, d.b_xy(t))
    # b > b0 inside: d b / d n = -|grad b|, so the integral is -2 pi R g.
    fmax, frms, fint = _flux_errors(fl, g, -2 * math.pi * R * g)
    out = Errors(h, e, fmax, frms, fint, cm.num_cells, time.perf_counter() - start)
    solver.close()
    return out


def _flux_free_circle(h: float, T: float, fe: dict, dt: float | None = None):
    """The FE stepper on the flux-free circle (R0 = 0.5) run to ``T``; returns ``(stepper, R_ode, xc_ode, s)``."""
    from scipy.integrate import solve_ivp

    sc = scene_from_dict({
        "model": {"terms": ["protrusion", "curvature"]}, "shape": {"kind": "circle", "radius": 0.5},
        "grid": {"extent": [-1.0, 2.0, -1.0, 1.0], "h": h}, "time": {"T": T, **({"dt": dt} if dt else {})},
        "method": {"name": "fe", "fe": fe}, "output": {"fields": False, "plots": False}})
    start = time.perf_counter()
    st = FEStepper(sc)
    step = dt or st.suggested_dt()
    while st.t < T - 1e-12:
        st.advance(min(step, T - st.t))
    p = sc.params

    def rhs(t, y):
        A, B = protrusion_coefficients(p, 2 * math.pi * y[0])
        return [A - p.C2 / y[0], B]

    sol = solve_ivp(rhs, (0.0, T), [0.5, 0.0], rtol=1e-12, atol=1e-12)
    return st, sol.y[0, -1], sol.y[1, -1], time.perf_counter() - start


def flux_free_circle_errors(h: float, T: float = 0.2, cfl: float = default("method.fe.cfl"), fe: dict | None = None
                            ) -> tuple[float, float, int, float]:
    """The FE stepper on the flux-free circle (R0 = 0.5) against the ODE.

    Returns ``(|R - R_ode|, |xc - xc_ode|, steps, seconds)`` at ``T``, with
    ``R = sqrt(area / pi)`` of the diagnostics' area (the boundary spline's). ``fe``: further ``[method.fe]`` keys
    (e.g. ``{"transport": "eno2", "contour": "linear"}``, the paper's level set).
    """
    st, R_ode, x_ode, sec = _flux_free_circle(h, T, {"cfl": cfl, **(fe or {})})
    d = st.diagnostics()
    return abs(math.sqrt(d["area"] / math.pi) - R_ode), abs(d["xc"] - x_ode), st.steps, sec


class DtRun(NamedTuple):
    """One run of a time-step refinement at fixed h: the step, R and xc at T, their ODE errors, steps, seconds."""

    dt: float
    R: float
    xc: float
    err_R: float
    err_xc: float
    steps: int
    seconds: float


def flux_free_circle_dt(h: float, dts, coupling: str, T: float = 0.1,
                        reinit_every: int = default("method.fe.reinit_every")) -> list[DtRun]:
    """The flux-free circle at fixed ``h`` and fixed steps ``dts`` (cfl 1, so no step is shortened).

    psi is reinitialised every ``reinit_every * dts[0] / dt`` steps, i.e. at the same times on every
    level, so that the differences between levels are the time error alone.
    """
    out = []
    for dt in dts:
        J = max(1, round(reinit_every * dts[0] / dt))
        st, R_ode, x_ode, sec = _flux_free_circle(h, T, {"cfl": 1.0, "reinit_every": J, "coupling": coupling}, dt)
        d = st.diagnostics()
        R = math.sqrt(d["area"] / math.pi)
        out.append(DtRun(dt, R, d["xc"], R - R_ode, d["xc"] - x_ode, st.steps, sec))
    return out


def observed_rate(hs, errs) -> float:
    """Least-squares slope of ``log(err)`` against ``log(h)``."""
    return float(np.polyfit(np.log(np.asarray(hs)), np.log(np.asarray(errs)), 1)[0])


def _value_rate_cells(rows: list[Errors], cols: tuple[str, ...], xs: list[float], i: int) -> str:
    """``value | rate`` cells of row ``i``: the rate is the observed order against the previous row in ``xs``."""
    cells = []
    for c in cols:
        v = getattr(rows[i], c)
        rate = "" if i == 0 else f"{math.log(getattr(rows[i - 1], c) / v) / math.log(xs[i - 1] / xs[i]):.2f}"
        cells.append(f"{v:.3e} | {rate}")
    return " | ".join(cells)


def table(rows: list[Errors], title: str) -> str:
    """Markdown table of errors with the observed rates between levels and overall."""
    cols = ("b_l2", "flux_max", "flux_rms", "flux_int")
    lines = [f"**{title}**", "", "| h | cells | " + " | ".join(f"{c} | rate" for c in cols) + " | s |",
             "|---" * (3 + 2 * len(cols)) + "|"]
    for i, r in enumerate(rows):
        lines.append(f"| {r.h:g} | {r.cells} | " + _value_rate_cells(rows, cols, [q.h for q in rows], i)
                     + f" | {r.seconds:.1f} |")
    hs = [r.h for r in rows]
    lines.append("| lsq rate | | " + " | ".join(f"| {observed_rate(hs, [getattr(r, c) for r in rows]):.2f}"
                                                 for c in cols) + " | |")
    return "\n".join(lines)


STEADY_HS = (0.1, 0.05, 0.025, 0.0125)
FLUX_FREE_HS = (1 / 12, 1 / 18, 1 / 27, 1 / 40, 1 / 60, 1 / 90)
#: (label, degree, geometry order)
STEADY_CASES = (("P1, straight", 1, 1), ("P2, straight", 2, 1), ("P2, curved (order 2)", 2, 2))
#: moving disk: (label, degree, order, scheme, hs, nsteps at the coarsest h); dt = 0.2 / nsteps
MOVING_CASES = (
    ("P1 BDF1 dt = h", 1, 1, "bdf1", (0.1, 0.05, 0.025, 0.0125, 0.00625), 2),
    ("P1 BDF2 dt = h", 1, 1, "bdf2", (0.1, 0.05, 0.025, 0.0125, 0.00625), 2),
    ("P2 curved BDF2 dt = h/2", 2, 2, "bdf2", (0.2, 0.1, 0.05, 0.025, 0.0125), 2),
)


#: Orders in time: the flux-free circle's steps (h = 1/30, T = 0.1) and the moving disk's step counts
#: over t = 0.3 -> 0.5 (P2 curved, h = 0.05).
TIME_DTS = (0.004, 0.002, 0.001, 0.0005)
#: The ladder reinitialises every this many of its coarsest steps (every 0.02 in time), as its tables were made.
TIME_REINIT_EVERY = 5
DISK_NSTEPS = (4, 8, 16, 32)


#: The flux-free circle's dt ladder repeated over h (``--time-h``); dt = 4e-3 is cfl 0.9 at h = 1/45, so no
#: step is shortened on any level.
TIME_HS = (1 / 15, 1 / 20, 1 / 30, 1 / 45)


def time_h_table(hs=TIME_HS, coupling: str = default("method.fe.coupling")) -> str:
    """Markdown table of the flux-free circle's dt ladder (:data:`TIME_DTS`) at each h of ``hs``
    (``python -m fem_cell.fe.verify --time-h``): the spread of R over the ladder, R's and xc's errors against
    the ODE at the finest dt (the spatial error, the time error being below it) and the order of d xc."""
    lines = [f"**Flux-free circle, T = 0.1, the dt ladder {', '.join(f'{d:g}' for d in TIME_DTS)} (cfl <= 1, "
             f"reinitialised at the same times) at each h, coupling {coupling}**", "",
             "| h | max abs d R | err R (ODE), finest dt | err xc (ODE), finest dt | order of d xc | s |",
             "|---|---|---|---|---|---|"]
    cols = []
    for h in hs:
        runs = flux_free_circle_dt(h, TIME_DTS, coupling, reinit_every=TIME_REINIT_EVERY)
        dR = max(abs(b.R - a.R) for a, b in zip(runs, runs[1:]))
        dx = [abs(b.xc - a.xc) for a, b in zip(runs, runs[1:])]
        cols.append((dR, abs(runs[-1].err_R), abs(runs[-1].err_xc)))
        lines.append(f"| 1/{round(1 / h)} | {dR:.3e} | {runs[-1].err_R:+.3e} | {runs[-1].err_xc:+.3e} | "
                     f"{observed_rate(TIME_DTS[1:], dx):.2f} | {sum(r.seconds for r in runs):.1f} |")
        print(lines[-1], flush=True)
    cols = np.array(cols)
    lines.append("| lsq rate | " + " | ".join(f"{observed_rate(hs, cols[:, j]):.2f}" for j in range(3)) + " | | |")
    return "\n".join(lines)


def time_tables() -> str:
    """Markdown tables of the time-step refinement at fixed h (``python -m fem_cell.fe.verify --time``)."""
    lines = ["**Flux-free circle, h = 1/30, T = 0.1, fixed dt (cfl 1), reinitialised at the same times**", "",
             "| coupling | dt | steps | R | xc | err R (ODE) | err xc (ODE) | d R | d xc | s |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for c in ("first", "second"):
        runs = flux_free_circle_dt(1 / 30, TIME_DTS, c, reinit_every=TIME_REINIT_EVERY)
        for i, r in enumerate(runs):
            d = ("", "") if i == 0 else (f"{r.R - runs[i - 1].R:+.3e}", f"{r.xc - runs[i - 1].xc:+.3e}")
            lines.append(f"| {c} | {r.dt:g} | {r.steps} | {r.R:.8f} | {r.xc:.8f} | {r.err_R:+.3e} | {r.err_xc:+.3e} | "
                         f"{d[0]} | {d[1]} | {r.seconds:.1f} |")
        dx = [abs(b.xc - a.xc) for a, b in zip(runs, runs[1:])]
        lines.append(f"| {c}: order of d xc | {observed_rate(TIME_DTS[1:], dx):.2f} | | | | | | | | |")
    cols = ("b_l2", "flux_max", "flux_rms", "flux_int")
    dts = [0.2 / n for n in DISK_NSTEPS]
    for scheme in ("bdf1", "bdf2"):
        rows = [moving_disk_errors(0.05, n, 2, 2, scheme, mesh_motion="remesh") for n in DISK_NSTEPS]
        lines += ["", f"**Shrinking disk t = 0.3 -> 0.5, P2 curved, mesh 0.05 ({rows[0].cells} cells), {scheme}, "
                      "fixed mesh size, dt refined**", "",
                  "| dt | " + " | ".join(f"{c} | rate" for c in cols) + " | s |", "|---" * (2 + 2 * len(cols)) + "|"]
        for i, r in enumerate(rows):
            lines.append(f"| {dts[i]:g} | " + _value_rate_cells(rows, cols, dts, i) + f" | {r.seconds:.1f} |")
        lines.append("| lsq rate | " + " | ".join(f"| {observed_rate(dts, [getattr(r, c) for r in rows]):.2f}"
                                                for c in cols) + " | |")
    return "\n".join(lines)


class BalanceRun(NamedTuple):
    """The run-time balances of the whole FE pipeline (with b) over a short run at one grid spacing.

    ``area_balance``: the largest ``|dA/dt - area_rate|`` over the steps; ``transfer_excess``: the largest
    ``|dM - b0 dA|`` of a transfer relative to the mass; ``flux_integral``: ``integral |grad b| ds`` at the end;
    ``cells_ratio``: cells x ``sqrt(3)/4 mesh_size^2`` / mesh area at the end.
    """

    h: float
    mesh_size: float
    steps: int
    area_balance: float
    transfer_excess: float
    flux_integral: float
    cells_ratio: float
    seconds: float


def pipeline_balances(h: float, mesh_size: float, T: float, coupling: str | None = None, skip: int = 2,
                      mesh_motion: str = default("method.fe.mesh_motion")) -> BalanceRun:
    """The circle (R = 0.5, the paper's model with b) through the FE stepper to ``T``; its balances.

    ``coupling`` ``None``: the scene's default (``method.fe.coupling``), as are all other options but the mesh
    size and the mesh motion (the balance tables remesh every step: the transfer excess is the transfer's). The
    first ``skip`` diagnostics rows are left out (the first has no balances; after the first step b has not
    yet relaxed from b = b0), as the tests that use these tables do, and for the area balance the steps that
    reinitialised psi.
    """
    sc = scene_from_dict({
        "shape": {"kind": "circle", "radius": 0.5}, "grid": {"extent": [-1.0, 2.0, -1.0, 1.0], "h": h},
        "time": {"T": T}, "method": {"name": "fe", "fe": {"mesh_size": mesh_size, "mesh_motion": mesh_motion,
                                                           **({"coupling": coupling} if coupling else {})}},
        "output": {"fields": False, "plots": False}})
    start = time.perf_counter()
    st = FEStepper(sc)
    rows = [st.diagnostics()]
    dt = st.suggested_dt()
    while st.t < T - 1e-12:
        st.advance(min(dt, T - st.t))
        rows.append(st.diagnostics())
    last = rows[-1]
    excess = [abs(r["transfer_excess"]) / r["mass"] for r in rows[skip:] if r["transfer_excess"] is not None]
    # a step that reinitialised psi also carries the reinitialisation's own change of the contour's area
    # (method.fe.reinit_area), which area_rate does not include
    moving = [r for k, r in enumerate(rows) if k >= skip and k % st.opts.reinit_every]
    return BalanceRun(h, mesh_size, st.steps, max(abs(r["area_balance"]) for r in moving),
                      max(excess, default=math.nan), last["flux_integral"],
                      last["cells"] * math.sqrt(3) / 4 * mesh_size**2 / st.solver.area, time.perf_counter() - start)


#: The balance ladders: (coupling, rows skipped, T, mesh_size / h, the grid spacings). The first is the FE
#: stepper test's short run (first-order coupling, h = 1/30, mesh 0.05, T = 0.03), the second the coupling test's
#: (second order, h = 1/20, mesh 0.05, T = 0.02).
BALANCE_LADDERS = (("first", 2, 0.03, 1.5, (1 / 15, 1 / 20, 1 / 30, 1 / 45)),
                   ("second", 1, 0.02, 1.0, (1 / 10, 1 / 14, 1 / 20, 1 / 28)))


def balance_tables() -> str:
    """Markdown tables of :func:`pipeline_balances` over :data:`BALANCE_LADDERS` (``--balances``)."""
    lines = []
    for coupling, skip, T, ratio, hs in BALANCE_LADDERS:
        runs = [pipeline_balances(h, ratio * h, T, coupling, skip, mesh_motion="remesh") for h in hs]
        name = coupling or f"{SCHEMA['method.fe']['coupling'].default} (the default)"
        lines += ["", f"**Circle with b, coupling {name}, T = {T:g}, mesh_size = {ratio:g} h**", "",
                  "| h | mesh | steps | max abs area_balance | max transfer_excess / M | flux_integral | "
                  "cells ratio | s |", "|---|---|---|---|---|---|---|---|"]
        for r in runs:
            lines.append(f"| 1/{1 / r.h:.0f} | {r.mesh_size:.4g} | {r.steps} | {r.area_balance:.3e} | "
                         f"{r.transfer_excess:.3e} | {r.flux_integral:.6f} | {r.cells_ratio:.3f} | {r.seconds:.1f} |")
        dflux = [abs(b.flux_integral - a.flux_integral) for a, b in zip(runs, runs[1:])]
        lines.append(f"| lsq rate | | | {observed_rate(hs, [r.area_balance for r in runs]):.2f} | "
                     f"{observed_rate(hs, [r.transfer_excess for r in runs]):.2f} | "
                     f"{observed_rate(hs[1:], dflux):.2f} (differences) | | |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="drop the finest level")
    ap.add_argument("--circle-only", action="store_true", help="only the flux-free circle table")
    ap.add_argument("--time", action="store_true", help="only the orders in dt at fixed h (method.fe.coupling)")
    ap.add_argument("--time-h", action="store_true",
                    help="only the flux-free circle's dt ladder at h = 1/15 ... 1/45 (the coupling test's bounds)")
    ap.add_argument("--cfl", action="store_true", help="only the flux-free circle at cfl 0.5, 0.75, 1 (both couplings)")
    ap.add_argument("--balances", action="store_true",
                    help="only the run-time balances of the pipeline with b against h (the FE stepper tests' bounds)")
    ap.add_argument("--disks", action="store_true", help="only the disk tables (at rest, and shrinking)")
    ap.add_argument("--paper-level-set", action="store_true",
                    help="the flux-free circle with the paper's level set (ENO2 transport, linear contour roots, "
                         "linear extension, three-point curvature, sub-cell area reinitialisation)")
    args = ap.parse_args(argv)
    if args.balances:
        print(balance_tables())
        return
    if args.cfl:
        print("| coupling | cfl | steps | err R | err xc |\n|---|---|---|---|---|")
        for c in ("first", "second"):
            for cfl in (0.5, 0.75, 1.0):
                st, R_ode, x_ode, _ = _flux_free_circle(1 / 30, 0.2, {"cfl": cfl, "coupling": c})
                d = st.diagnostics()
                print(f"| {c} | {cfl:g} | {st.steps} | {math.sqrt(d['area'] / math.pi) - R_ode:+.3e} | "
                      f"{d['xc'] - x_ode:+.3e} |")
        return
    if args.time_h:
        print(time_h_table())
        return
    if args.time:
        print(time_tables())
        return
    if not args.disks:
        flux_free_table(args.quick, PAPER_LEVEL_SET if args.paper_level_set else None)
    if args.circle_only:
        return
    for label, deg, order in STEADY_CASES:
        hs = STEADY_HS[:-1] if args.quick else STEADY_HS
        print(table([steady_disk_errors(h, deg, order) for h in hs], f"Disk at rest, R = 0.5, paper parameters, {label}"))
        print()
    for label, deg, order, scheme, hs, n0 in MOVING_CASES:
        hs = hs[:-1] if args.quick else hs
        rows = [moving_disk_errors(h, n0 * 2**i, deg, order, scheme, mesh_motion="remesh") for i, h in enumerate(hs)]
        print(table(rows, f"Shrinking disk t = 0.3 -> 0.5, {label}"))
        print()


#: The ``[method.fe]`` keys of the paper's level set: ENO2 transport, marching squares' linear contour roots,
#: and the second-order pieces around them (the speed read linearly along the boundary, three-point
#: curvature differences, the reinitialisation that keeps the sub-cell area).
PAPER_LEVEL_SET = {"transport": "eno2", "contour": "linear", "extension": "linear", "curvature_order": 2,
                   "reinit_area": "subcell"}


def flux_free_table(quick: bool = False, fe: dict | None = None) -> None:
    """Print the flux-free circle's table (drop the finest level with ``quick``; ``fe``: further keys)."""
    keys = f", {', '.join(f'{k} = {v}' for k, v in fe.items())}" if fe else ""
    print(f"**Flux-free circle through the FE stepper, T = 0.2, cfl = 0.5{keys}, vs the ODE**\n")
    print("| h | steps | err R | rate | err xc | rate | s |\n|---|---|---|---|---|---|---|")
    prev = None
    for h in FLUX_FREE_HS[:-1] if quick else FLUX_FREE_HS:
        eR, ex, n, sec = flux_free_circle_errors(h, fe=fe)
        rR = f"{math.log(prev[1] / eR) / math.log(prev[0] / h):.2f}" if prev else ""
        rx = f"{math.log(prev[2] / ex) / math.log(prev[0] / h):.2f}" if prev else ""
        print(f"| 1/{round(1 / h)} | {n} | {eR:.3e} | {rR} | {ex:.3e} | {rx} | {sec:.1f} |")
        prev = (h, eR, ex)
    print()


if __name__ == "__main__":
    main()
