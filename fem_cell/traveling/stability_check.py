r"""The eigenvalues of :mod:`.stability` against the time-dependent FE solver: decay of mode-n perturbations.

A run of the FE moving-boundary solver (:class:`fem_cell.fe.stepper.FEStepper`, grid following the cell)
starts from the traveling domain with its boundary displaced along the normal by
``eps R cos(n theta)`` (or ``sin``), written as a polygon file (``shape.kind = "polygon"``), and a
control run from the undisplaced traveling domain on the same grid, with the same time steps. After each
step the boundary's radius about its centroid is expanded in Fourier modes; the perturbation's amplitude is
the mode-n coefficient of the perturbed run minus that of the control run (which removes the slow
adjustment of the FE cell to its own discrete traveling domain, identical in both runs), and its decay rate
is the least-squares slope of ``log |amplitude|`` over the window where it has fallen from ``e^-0.5`` to
``e^-3`` of its start (after the fast transient of b, which starts at ``b0``).

Run::

    .venv/bin/python -m fem_cell.traveling.stability_check [--modes 2 3] [--grid-h 0.0333] [--mesh-size 0.05]
        [--dt 0.0005] [--eps 0.05] [--stability-h 0.025]
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..fe.stepper import FEStepper
from ..model import ModelParams
from ..scene import scene_from_dict
from ..shapes import polygon_centroid, write_polygon_file
from .fieldstep import arclength_boundary
from .fixedpoint import iterate
from .fixedpoint_map import FixedPointMap
from .moving_frame import MovingFrameProblem
from .newton import start_point
from .settings import TravelingSettings
from .shooting import TravelingShape
from .stability import spectrum, traveling_spectrum

__all__ = ["perturbed_polygon", "radius_modes", "fe_run", "decay_rate", "verify_mode", "main"]


def perturbed_polygon(shape: TravelingShape, n: int, parity: str, eps: float, points: int = 1000
                      ) -> NDArray[np.float64]:
    """The traveling boundary displaced along its normal by ``eps R cos(n theta)`` (``sin`` for odd),
    ``theta = 2 pi sigma / L`` (``sigma`` the arc length from the front point), ``R = L / 2 pi``."""
    L = 2.0 * shape.s0
    rb = arclength_boundary(shape, 0.0, segments=points)
    s = np.arange(points) * (L / points)
    X = rb.spline(s)
    t = rb.spline(s, 1)
    N = np.column_stack([t[:, 1], -t[:, 0]]) / np.linalg.norm(t, axis=1)[:, None]
    th = 2.0 * math.pi * s / L
    mode = np.cos(n * th) if parity == "even" else np.sin(n * th)
    return X + (eps * L / (2.0 * math.pi) * mode)[:, None] * N


def radius_modes(poly: NDArray[np.float64], nmax: int = 8, samples: int = 512) -> tuple[NDArray, NDArray]:
    """``(a_n, b_n)``, ``n = 0..nmax``, of the radius about the centroid, ``r(t) = sum a_n cos(n t) + b_n sin(n t)``
    (``t`` the polar angle; the polygon must be star-shaped about its centroid)."""
    c = polygon_centroid(poly)
    d = poly - c
    ang = np.arctan2(d[:, 1], d[:, 0])
    r = np.hypot(d[:, 0], d[:, 1])
    order = np.argsort(ang)
    ang, r = ang[order], r[order]
    tt = np.linspace(-math.pi, math.pi, samples, endpoint=False)
    rr = np.interp(tt, ang, r, period=2.0 * math.pi)
    nn = np.arange(nmax + 1)
    a = (2.0 / samples) * np.cos(np.outer(nn, tt)) @ rr
    b = (2.0 / samples) * np.sin(np.outer(nn, tt)) @ rr
    a[0] *= 0.5
    return a, b


def fe_run(polygon: NDArray[np.float64], params: ModelParams, T: float, dt: float, grid_h: float,
           mesh_size: float, nmax: int = 8, workdir: Path | None = None, **fe: Any) -> dict[str, NDArray]:
    """The FE solver from ``polygon`` (a following grid around the origin) to ``T`` with steps ``dt``;
    the radius modes after every step."""
    workdir = Path(workdir or tempfile.mkdtemp(prefix="fem_cell_stab_"))
    path = write_polygon_file(workdir / f"start_{id(polygon)}.txt", polygon)
    ext = 1.2
    ncell = int(round(2 * ext / grid_h))
    h = 2 * ext / ncell
    raw = {"model": {"b0": params.b0, "beta": params.beta, "Vd": params.Vd, "C2": params.C2, "gamma": params.gamma,
                     "terms": list(params.terms), "flux_form": params.flux_form},
           "shape": {"kind": "polygon", "file": str(path)},
           "grid": {"extent": [-ext, ext, -ext, ext], "h": h, "follow": True},
           "time": {"T": T, "dt": dt},
           "method": {"name": "fe", "fe": {"mesh_size": mesh_size, **fe}},
           "output": {"fields": False, "plots": False}}
    scene = scene_from_dict(raw, source="<stability check>")
    st = FEStepper(scene)
    ts, A, B = [0.0], [], []
    a, b = radius_modes(st.boundary(), nmax)
    A.append(a)
    B.append(b)
    while st.t < T - 1e-12:
        st.advance(min(dt, T - st.t))
        a, b = radius_modes(st.boundary(), nmax)
        ts.append(st.t)
        A.append(a)
        B.append(b)
    return {"t": np.array(ts), "a": np.array(A), "b": np.array(B), "h": h}


def decay_rate(t: NDArray, amp: NDArray, hi: float = math.exp(-0.5), lo: float = math.exp(-3.0)
               ) -> tuple[float, tuple[float, float]]:
    """Least-squares slope of ``log|amp|`` where ``|amp|`` has fallen to between ``hi`` and ``lo`` of its start;
    returns ``(rate, (t_start, t_end))``."""
    a = np.abs(amp)
    a0 = a[0]
    i0 = int(np.argmax(a <= hi * a0))
    below = np.flatnonzero(a <= lo * a0)
    i1 = int(below[0]) if len(below) else len(a) - 1
    if i1 - i0 < 4:
        raise RuntimeError(f"too few samples in the fit window ({i1 - i0}); lower dt or raise T")
    sl = slice(i0, i1 + 1)
    rate = float(np.polyfit(t[sl], np.log(a[sl]), 1)[0])
    return rate, (float(t[i0]), float(t[i1]))


def verify_mode(shape: TravelingShape, params: ModelParams, n: int, parity: str, eps: float, T: float, dt: float,
                grid_h: float, mesh_size: float, control: dict | None = None) -> dict[str, Any]:
    """The measured decay rate of mode ``(n, parity)``; ``control`` (the unperturbed run) is made if not given."""
    t0 = time.perf_counter()
    if control is None:
        control = fe_run(shape.polygon[:: max(1, len(shape.polygon) // 1000)], params, T, dt, grid_h, mesh_size)
    run = fe_run(perturbed_polygon(shape, n, parity, eps), params, T, dt, grid_h, mesh_size)
    key = "a" if parity == "even" else "b"
    m = min(len(run["t"]), len(control["t"]))
    amp = run[key][:m, n] - np.interp(run["t"][:m], control["t"], control[key][:, n])
    rate, window = decay_rate(run["t"][:m], amp)
    return {"n": n, "parity": parity, "rate": rate, "window": window, "t": run["t"][:m], "amplitude": amp,
            "control": control, "grid_h": run["h"], "seconds": time.perf_counter() - t0}


def mesh_convergence(sizes: list[float], params: ModelParams | None = None,
                     keys=((0, "even"), (2, "even"), (2, "odd"), (3, "even"), (4, "even"), (8, "even"))) -> str:
    """The leading eigenvalues against the mesh size (the base state: the fixed point of T at the same size);
    a markdown table with the successive differences and observed orders, and the translations."""
    params = params or ModelParams()
    rows = []
    for h in sizes:
        t0 = time.perf_counter()
        # the base: the fixed point of T_h on the mesh of the linearised problem (same boundary vertices)
        tmap = FixedPointMap(params, TravelingSettings(mode="fixed-point", mesh_size=h, n=2000))
        base = start_point(tmap, tol=1e-11)
        pr = MovingFrameProblem(params, base.shape, h)
        assert pr.M == tmap.fs.segments
        sp = spectrum(pr, count=40)
        rows.append({"h": h, "size": pr.size, "M": pr.M, "lam": {k: sp.leading[k].eigenvalue.real for k in keys},
                     "tr": [abs(m.eigenvalue) for m in sp.translations], "eq": sp.equilibrium_residual[0],
                     "s": time.perf_counter() - t0})
        print(f"h = {h}: {rows[-1]}", flush=True)
    head = "| h | unknowns | " + " | ".join(f"{n}{p[0]}" for n, p in keys) + " | translations | base residual |"
    out = [head, "|" + "---|" * (len(keys) + 4)]
    for r in rows:
        out.append(f"| {r['h']:g} | {r['size']} | " + " | ".join(f"{r['lam'][k]:.6f}" for k in keys)
                   + f" | {max(r['tr']):.2e} | {r['eq']:.2e} |")
    diffs = {k: np.abs(np.diff([r["lam"][k] for r in rows])) for k in keys}
    out.append("| successive differences, last | | " + " | ".join(f"{diffs[k][-1]:.2e}" for k in keys) + " | | |")
    orders = {}
    for k in keys:
        d = diffs[k]
        x = np.log(np.array(sizes[1:]))
        orders[k] = float(np.polyfit(x, np.log(d), 1)[0]) if len(d) >= 2 and np.all(d > 0) else math.nan
    out.append("| observed order (l.s. slope of the differences) | | " + " | ".join(f"{orders[k]:.2f}" for k in keys)
               + f" | {np.polyfit(np.log(sizes), np.log([max(r['tr']) for r in rows]), 1)[0]:.2f} | |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--modes", type=int, nargs="+", default=[2, 3])
    p.add_argument("--parity", choices=["even", "odd"], default="even")
    p.add_argument("--grid-h", type=float, default=1.0 / 30.0)
    p.add_argument("--mesh-size", type=float, default=0.05)
    p.add_argument("--dt", type=float, default=5e-4)
    p.add_argument("--eps", type=float, default=0.05)
    p.add_argument("--stability-h", type=float, default=0.025)
    p.add_argument("--convergence", type=float, nargs="+", metavar="H",
                   help="instead: the leading eigenvalues at these mesh sizes (e.g. 0.08 0.04 0.02 0.01)")
    a = p.parse_args(argv)
    if a.convergence:
        print(mesh_convergence(a.convergence))
        return
    params = ModelParams()
    tr = iterate(params, TravelingSettings(mode="fixed-point", tol=1e-10))
    sp = traveling_spectrum(params, iterate(params, TravelingSettings(mode="fixed-point", mesh_size=a.stability_h,
                                                                      n=1000, tol=1e-10)).shape, a.stability_h)
    control = None
    print("| mode | eigenvalue (stability, h = %g) | FE decay rate | rel. diff | fit window | FE grid h, mesh | s |"
          % a.stability_h)
    print("|---|---|---|---|---|---|---|")
    for n in a.modes:
        lam = sp.leading[(n, a.parity)].eigenvalue.real
        T = 3.5 / abs(lam) + 0.01
        if control is None or control["t"][-1] < T - 1e-12:
            control = fe_run(tr.shape.polygon[::4], params, T, a.dt, a.grid_h, a.mesh_size)
        r = verify_mode(tr.shape, params, n, a.parity, a.eps, T, a.dt, a.grid_h, a.mesh_size, control)
        print(f"| {n} {a.parity} | {lam:.4f} | {r['rate']:.4f} | {r['rate'] / lam - 1:+.2%} | "
              f"{r['window'][0]:.3f} .. {r['window'][1]:.3f} | {r['grid_h']:.4g}, {a.mesh_size:g} | "
              f"{r['seconds']:.0f} |", flush=True)


if __name__ == "__main__":
    main()
