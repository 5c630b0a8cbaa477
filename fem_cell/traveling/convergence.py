"""Mesh convergence of the traveling domain: s0, k and area against the mesh size, both modes.

Run::

    .venv/bin/python -m fem_cell.traveling.convergence [--mode paper|fixed-point|both] [--degree 1|2]
                                                       [--sizes 0.04 0.02 0.01 0.005] [--n 2000]
    .venv/bin/python -m fem_cell.traveling.convergence --settings-runs   # the results tables (~7 min)
    .venv/bin/python -m fem_cell.traveling.convergence --modes-runs      # fixed point vs cosine modes
    .venv/bin/python -m fem_cell.traveling.convergence --fit-noise       # the fit against the raw flux

Prints a markdown table per mode: h, cells, s0, k, area, iterations, and the
successive differences ``d_i = |q(h_i) - q(h_{i+1})|`` with the observed
order ``log2(d_i / d_{i+1})`` (reference-free: halving ``h`` each level).
In paper mode the ``h`` of ``(b0 - b(Q_i))/h`` is the mesh size, as the
paper's grid size was both.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from ..model import ModelParams
from ..schema import default
from .fixedpoint import iterate
from .settings import MESHERS, TravelingSettings

__all__ = ["study", "table", "main", "observed_orders", "STUDY_TOL"]


#: The mesh-convergence tables' tolerance: a tenth of ``traveling.tol``, so that the iteration error stays
#: below the finest mesh's successive differences.
STUDY_TOL = 1e-9


def study(mode: str, sizes: list[float], degree: int = default("method.fe.degree"), n: int = default("traveling.n"),
          mesher: str = default("traveling.mesher"), params: ModelParams | None = None,
          tol: float = default("traveling.tol")) -> list[dict]:
    """Run :func:`iterate` at each mesh size; one row per size (the tables use ``tol =`` :data:`STUDY_TOL`)."""
    rows = []
    for h in sizes:
        t0 = time.perf_counter()
        st = TravelingSettings(mode=mode, mesh_size=h, degree=degree, curved=degree == 2, n=n, mesher=mesher,
                               tol=tol)
        r = iterate(params or ModelParams(), st)
        rows.append({"h": h, "cells": r.field.cell_mesh.num_cells, "s0": r.s0, "k": r.k, "area": r.area,
                     "iterations": len(r.history), "residual": r.history[-1]["residual"],
                     "converged": r.converged, "seconds": time.perf_counter() - t0})
    return rows


def observed_orders(rows: list[dict], key: str) -> tuple[list[float], list[float]]:
    """Successive differences of ``key`` and the orders between them (sizes halving)."""
    q = np.array([r[key] for r in rows])
    d = np.abs(np.diff(q))
    hr = np.array([rows[i]["h"] / rows[i + 1]["h"] for i in range(len(rows) - 1)])
    orders = [math.log(d[i] / d[i + 1]) / math.log(hr[i]) if d[i + 1] > 0 else math.nan for i in range(len(d) - 1)]
    return list(d), orders


def table(rows: list[dict], title: str) -> str:
    """Markdown table with the successive differences and observed orders."""
    out = [f"### {title}", "", "| h | cells | s0 | k | area | its | residual | d s0 | order | d k | order | d area "
           "| order | s |", "|" + "---|" * 14]
    diffs = {key: observed_orders(rows, key) for key in ("s0", "k", "area")}
    for i, r in enumerate(rows):
        cells = [f"{r['h']:.4g}", str(r["cells"]), f"{r['s0']:.8f}", f"{r['k']:.8f}", f"{r['area']:.8f}",
                 str(r["iterations"]), f"{r['residual']:.1e}"]
        for key in ("s0", "k", "area"):
            d, o = diffs[key]
            cells.append(f"{d[i]:.2e}" if i < len(d) else "")
            cells.append(f"{o[i - 1]:.2f}" if 1 <= i <= len(o) else "")
        cells.append(f"{r['seconds']:.1f}")
        out.append("| " + " | ".join(cells) + " |")
    out.append("")
    out.append("d q on the row of h_i is |q(h_i) - q(h_{i+1})|; order on that row is log(d_{i-1}/d_i)/log(h ratio).")
    return "\n".join(out)


def settings_runs(adjusts: tuple[float, ...] = (1.0, 3.25, 7.75, 10.0)) -> str:
    """The results tables of docs/traveling.md: the paper's settings (n = 2000, m = 210) in both modes,
    with the meshers and elements, and paper mode against ``adjust``."""
    lines = ["| run | h | cells | s0 | k | area | its | final residual | wall s |", "|" + "---|" * 9]

    def run(label: str, **kw) -> None:
        t = time.perf_counter()
        r = iterate(ModelParams(), TravelingSettings(**kw))
        lines.append(f"| {label} | {r.mesh_size:.5f} | {r.field.cell_mesh.num_cells} | {r.s0:.8f} | {r.k:.8f} | "
                     f"{r.area:.8f} | {len(r.history)} | {r.history[-1]['residual']:.1e} | "
                     f"{time.perf_counter() - t:.0f} |")
        print(lines[-1], flush=True)

    run("paper, P1, mapped", mode="paper")
    run("paper, P1, gmsh remesh", mode="paper", mesher="gmsh")
    run("paper, P2 curved, mapped", mode="paper", degree=2, curved=True)
    run("fixed-point, P1, mapped", mode="fixed-point")
    run("fixed-point, P2 curved, mapped", mode="fixed-point", degree=2, curved=True, tol=1e-10)
    run("fixed-point, P1, gmsh remesh (max 30 it)", mode="fixed-point", mesher="gmsh", iterations=30)
    for adj in adjusts:
        run(f"paper, P1, mapped, adjust = {adj}", mode="paper", adjust=adj)
    return "\n".join(lines)


def modes_runs(counts: tuple[int, ...] = (2, 4, 6, 8, 12, 16), h: float = 0.01) -> str:
    """Fixed point (P2 curved) against the number of cosine modes of the fit (``counts``)."""
    lines = ["| modes | s0 | k | area | its | last coefficient |", "|" + "---|" * 6]
    for m in counts:
        r = iterate(ModelParams(), TravelingSettings(mode="fixed-point", mesh_size=h, degree=2, curved=True,
                                                     modes=m, tol=1e-10))
        lines.append(f"| {m} | {r.s0:.10f} | {r.k:.10f} | {r.area:.10f} | {len(r.history)} | "
                     f"{abs(r.g_next.a[-1]):.2e} |")
        print(lines[-1], flush=True)
    return "\n".join(lines)


#: The fit-noise table's mesh sizes.
FIT_NOISE_SIZES = (0.1, 0.07, 0.05, 0.035, 0.025)
#: The fit-noise table's shape-step points: as in the iteration tests.
FIT_NOISE_N = 400


def fit_noise(sizes: tuple[float, ...] = FIT_NOISE_SIZES, n: int = default("traveling.n"),
              tol: float = default("traveling.tol")) -> str:
    """The fixed point (P1, mapped) against the mesh size: the rms over the boundary dofs of
    ``g_next / raw - 1``, the cosine fit against the raw consistent flux it was fitted to (the flux's
    pointwise P1 error, which the smooth fit does not follow), and its least-squares order."""
    lines = ["| h | cells | its | rms(fit / raw - 1) | max abs(fit / raw - 1) |", "|" + "---|" * 5]
    rms = []
    for h in sizes:
        r = iterate(ModelParams(), TravelingSettings(mode="fixed-point", mesh_size=h, n=n, tol=tol))
        rel = r.g_next(r.raw_phi) / r.raw_grad - 1.0
        rms.append(float(np.sqrt(np.mean(rel**2))))
        lines.append(f"| {h:g} | {r.field.cell_mesh.num_cells} | {len(r.history)} | {rms[-1]:.3e} | "
                     f"{np.abs(rel).max():.3e} |")
        print(lines[-1], flush=True)
    slope = float(np.polyfit(np.log(sizes), np.log(rms), 1)[0])
    lines.append(f"| lsq order | | | {slope:.2f} | |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--settings-runs", action="store_true",
                   help="instead: the paper's settings in both modes, meshers, elements and adjust values")
    p.add_argument("--modes-runs", action="store_true", help="instead: the fixed point against the fit's modes")
    p.add_argument("--fit-noise", action="store_true",
                   help="instead: the cosine fit against the raw flux over mesh sizes (the iteration test's bound)")
    p.add_argument("--mode", choices=["paper", "fixed-point", "both"], default="both")
    p.add_argument("--degree", type=int, choices=[1, 2], default=default("method.fe.degree"))
    p.add_argument("--sizes", type=float, nargs="+", default=[0.04, 0.02, 0.01, 0.005])
    p.add_argument("--n", type=int, default=default("traveling.n"))
    p.add_argument("--mesher", choices=MESHERS, default=default("traveling.mesher"))
    a = p.parse_args(argv)
    if a.settings_runs:
        settings_runs()
        return
    if a.modes_runs:
        modes_runs()
        return
    if a.fit_noise:
        print(fit_noise(n=FIT_NOISE_N))
        return
    modes = ["paper", "fixed-point"] if a.mode == "both" else [a.mode]
    for mode in modes:
        rows = study(mode, a.sizes, a.degree, a.n, a.mesher, tol=STUDY_TOL)
        print(table(rows, f"{mode} mode, P{a.degree}{' curved' if a.degree == 2 else ''}, mesher {a.mesher}, "
                    f"n = {a.n}"), flush=True)
        print()


if __name__ == "__main__":  # run as ``python -m``: the package (and its runtime settings) is imported first
    main()
