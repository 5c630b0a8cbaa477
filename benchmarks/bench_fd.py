"""Steps per second of the FD reference (the paper's full step) at 180x90 and 360x180 cells, one core.

Run::

    .venv/bin/python benchmarks/bench_fd.py [--steps 3000]

The circle of the paper on its 6 x 3 grid (h = 1/30, then h = 1/60), the
default ``[method.fd]`` choices, dt = h^2/(5 b0). A warm-up of 200 steps
(numba compiles or loads its cache) is not timed; the timed steps include
the reinitialisation every J = 100 steps and the stage split of
``FDStepper.stage_times``. Target: >= 1000 steps/s at 180 x 90.
"""

from __future__ import annotations

import argparse
import time

import fem_cell  # noqa: F401  (runtime settings before numba)
from fem_cell.fd import make_stepper
from fem_cell.scene import load_scene


def bench(h: float, steps: int) -> dict:
    scene = load_scene(None, [f"grid.h={h!r}", "method.name='fd'"])
    st = make_stepper(scene)
    dt = st.suggested_dt()
    for _ in range(200):
        st.advance(dt)
    before = st.stage_times()
    t0 = time.perf_counter()
    for _ in range(steps):
        st.advance(dt)
    wall = time.perf_counter() - t0
    stages = {k: (v - before[k]) / steps * 1e3 for k, v in st.stage_times().items() if k != "diagnostics"}
    return {"cells": f"{st.grid.nx - 1}x{st.grid.ny - 1}", "steps_per_s": steps / wall, "ms_per_step": stages}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000, help="timed steps per grid (default 3000)")
    args = ap.parse_args()
    for h, steps in ((1.0 / 30.0, args.steps), (1.0 / 60.0, max(500, args.steps // 4))):
        r = bench(h, steps)
        split = ", ".join(f"{k} {v:.3f}" for k, v in r["ms_per_step"].items())
        print(f"{r['cells']:>8} cells: {r['steps_per_s']:7.0f} steps/s   (ms/step: {split})")


if __name__ == "__main__":
    main()
