"""Milliseconds per call of the level-set kernels at 180x90 and 360x180 cells (one core).

Run::

    .venv/bin/python benchmarks/bench_levelset.py [--repeat 200]

The paper's circle (R = 0.5) on its 6 x 3 grid, h = 1/30 and 1/60. Each
kernel is called once untimed (numba compiles or loads its cache), then
``repeat`` times (fewer for the slow ones) in 5 blocks; the fastest block is
shown (other processes share the 2 cores).
Target of issue 3: an advection step at 180 x 90 well under 1 ms.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import fem_cell  # noqa: F401  (runtime settings before numba)
from fem_cell.levelset import (
    Grid,
    SemiImplicitCurvature,
    advect_eno2,
    advect_normal,
    area_subcell,
    contour_set,
    curvature,
    extend_from_boundary,
    normal_angle,
    perimeter_contour,
    perimeter_div_n,
    recenter,
    reinitialize,
    signed_distance,
)
from fem_cell.levelset.band import NarrowBand
from fem_cell.shapes import shape_polygon


def timeit(fn, repeat: int) -> float:
    fn()
    blocks = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(max(1, repeat // 5)):
            fn()
        blocks.append((time.perf_counter() - t0) / max(1, repeat // 5))
    return min(blocks) * 1e3  # the least disturbed block: the machine is shared


def bench(h: float, repeat: int) -> dict[str, float]:
    g = Grid.from_extent((-1.5, 4.5, -1.5, 1.5), h)
    poly = shape_polygon("circle", (0.0, 0.0), 2000, radius=0.5)
    psi = signed_distance(g, poly)
    phi = normal_angle(psi, g)
    U1, U2 = 2.0 * np.cos(phi), 2.0 * np.sin(phi)
    V = 1.0 + np.cos(phi)
    dt = 0.25 * h
    cont = contour_set(psi, g).polygons[0]
    vals = np.cos(np.arctan2(cont[:, 1], cont[:, 0]))
    si = SemiImplicitCurvature(g, dt, 1.0, order=2, transport="eno2")
    nb = NarrowBand(g, 20.0)
    psi_c = nb.clamp(psi.copy())  # the FE stepper's psi: clamped 20 cells out
    r = {
        "advect_eno2 (paper, Heun)": timeit(lambda: advect_eno2(psi, U1, U2, h, dt), repeat),
        "advect_normal (Godunov, Heun)": timeit(lambda: advect_normal(psi, V, h, dt, "eno2"), repeat),
        "advect_normal (Godunov WENO5, Heun)": timeit(lambda: advect_normal(psi, V, h, dt, "weno5"), repeat),
        "normal_angle + curvature": timeit(lambda: (normal_angle(psi, g), curvature(psi, g)), repeat),
        "area_subcell": timeit(lambda: area_subcell(psi, g), repeat),
        "perimeter_contour": timeit(lambda: perimeter_contour(psi, g), repeat),
        "perimeter_div_n (paper)": timeit(lambda: perimeter_div_n(psi, g), repeat),
        "contour_set": timeit(lambda: contour_set(psi, g), repeat),
        "reinitialize band 10": timeit(lambda: reinitialize(psi, g, band=10), repeat // 10),
        "reinitialize band 50 (paper)": timeit(lambda: reinitialize(psi, g, band=50), repeat // 20),
        "extend_from_boundary band 10": timeit(lambda: extend_from_boundary(g, psi, cont, vals, band=10), repeat),
        "extend_from_boundary all": timeit(lambda: extend_from_boundary(g, psi, cont, vals), repeat),
        "SemiImplicitCurvature build": timeit(lambda: SemiImplicitCurvature(g, dt, 1.0, order=2, transport="eno2"), 5),
        "SemiImplicitCurvature.step": timeit(lambda: si.step(psi, V), repeat // 5),
        "narrow band (20 cells): extension + ENO2/Heun + semi-implicit step": timeit(
            lambda: nb.advance(psi_c, cont, vals, dt, 1.0, "eno2", 2), repeat // 5),
        "whole grid: extension + ENO2/Heun + semi-implicit step": timeit(
            lambda: si.step(advect_normal(psi_c, extend_from_boundary(g, psi_c, cont, vals, band=30), h, dt, "eno2")),
            repeat // 5),
        "narrow band: reinitialize band 20": timeit(lambda: nb.reinit(psi_c), repeat // 10),
        "whole grid: reinitialize band 20": timeit(lambda: reinitialize(psi_c, g, band=20), repeat // 10),
        "recenter (5 cells)": timeit(lambda: recenter(g, psi, (5 * h, 0.0)), repeat // 5),
        "signed_distance (2000 vertices)": timeit(lambda: signed_distance(g, poly), 5),
    }
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=200, help="calls per kernel (default 200)")
    args = ap.parse_args()
    res = {n: bench(1.0 / n, args.repeat) for n in (30, 60)}
    print(f"| kernel | 180x90 ms | 360x180 ms |\n|---|---:|---:|")
    for k in res[30]:
        print(f"| {k} | {res[30][k]:.3f} | {res[60][k]:.3f} |")


if __name__ == "__main__":
    main()
