"""First- against second-order time coupling of the FE step (``method.fe.coupling``).

Two measurements, each printing a markdown table:

``--settled``
    The circle in a 3 x 3 window that follows it (h = 1/20, mesh 0.075) to T = 1.2 at fixed steps
    ``time.dt`` (cfl 1, so no step is shortened); the means of area, perimeter and vx over
    t in [0.9, 1.2] (the settled, traveling state) and their differences between consecutive dt: the
    self-convergence in dt at fixed h, whose slope is the order in time.
``--circle``
    The circle scene (``demos/scenes/circle.toml``, T = 0.5556) at the default dt of a cfl ladder for
    both couplings, against a reference run at the same h and mesh (second order, cfl 0.125): the time
    error of area, perimeter and xc at T against the CPU time (the same process runs all, one after
    the other, so the times are comparable with each other only).

Each row is printed to stderr as it is measured (progress); stdout gets the finished tables.

The sizes are small because the machine they were measured on was shared by many jobs; ``--h`` and
``--mesh`` change the settled runs' resolution.

Run::

    .venv/bin/python benchmarks/bench_fe_coupling.py --settled   # about 2 min CPU
    .venv/bin/python benchmarks/bench_fe_coupling.py --settled --couplings second --matched-reinit
    .venv/bin/python benchmarks/bench_fe_coupling.py --settled --couplings second --outside b0
    .venv/bin/python benchmarks/bench_fe_coupling.py --settled --couplings second --dts 0.006 0.003 0.0015 0.00075
    .venv/bin/python benchmarks/bench_fe_coupling.py --settled --couplings second --mesh-motion remesh \
        --dts 0.006 0.003 0.0015 0.00075        # the ladder of tests/test_fe_coupling.py
    .venv/bin/python benchmarks/bench_fe_coupling.py --circle    # about 2 min CPU
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import trapezoid  # numpy 2 dropped np.trapz

import fem_cell  # noqa: F401  (runtime settings first)
from fem_cell.scene import load_scene

SCENE = Path(__file__).resolve().parent.parent / "demos" / "scenes" / "circle.toml"
#: The settled runs: the circle in a 3 x 3 window that follows it, to T = 1.2, no step shortened.
SETTLED = ["grid.extent=[-1.5, 1.5, -1.5, 1.5]", "grid.follow=true", "time.T=1.2", "method.fe.cfl=1.0",
           "grid.h=0.05", "method.fe.mesh_size=0.075"]


def _run(overrides: list[str]) -> tuple[Path, float, dict]:
    from fem_cell.methods import make_stepper
    from fem_cell.timeloop import run

    sc = load_scene(SCENE, overrides + ["output.fields=false", "output.plots=false"])
    out = Path(tempfile.mkdtemp(prefix="fepipe_bench_"))
    t0 = time.process_time()
    summary = run(sc, make_stepper(sc), out, progress=False)
    return out, time.process_time() - t0, summary


def _window_means(csv_path: Path, t0: float = 0.9) -> dict[str, float]:
    with open(csv_path) as f:
        rows = [r for r in csv.DictReader(f) if float(r["t"]) >= t0]
    t = np.array([float(r["t"]) for r in rows])
    out = {}
    for k in ("area", "perimeter", "xc"):
        y = np.array([float(r[k]) for r in rows])
        out[k] = float(trapezoid(y, t) / (t[-1] - t[0]))
    xc = np.array([float(r["xc"]) for r in rows])
    out["vx"] = float(np.polyfit(t, xc, 1)[0])  # least-squares slope of xc(t) over the window
    return out


def settled(dts=(0.006, 0.003, 0.0015), couplings=("first", "second"), h: float = 1 / 20, mesh: float = 0.075,
            matched_reinit: bool = False, outside: str | None = None, mesh_motion: str | None = None) -> str:
    """The settled-state ladder; ``matched_reinit`` reinitialises at the same times at every dt (every
    ``10 dt_0 / dt`` steps), ``outside`` sets ``method.fe.outside``, ``mesh_motion``
    ``method.fe.mesh_motion``."""
    base = SETTLED[:4] + [f"grid.h={h!r}", f"method.fe.mesh_size={mesh!r}"]
    if outside is not None:
        base.append(f'method.fe.outside="{outside}"')
    if mesh_motion is not None:
        base.append(f'method.fe.mesh_motion="{mesh_motion}"')
    lines = ["| coupling | dt | steps | CPU s | area | perimeter | vx | d area | d perimeter | d vx |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    rates = []
    for c in couplings:
        prev, diffs = None, []
        for dt in dts:
            reinit = [f"method.fe.reinit_every={round(10 * dts[0] / dt)}"] if matched_reinit else []
            out, cpu, s = _run(base + reinit + [f"time.dt={dt}", f"method.fe.coupling=\"{c}\""])
            m = _window_means(out / "diagnostics.csv")
            d = ["", "", ""] if prev is None else [f"{m[k] - prev[k]:+.3e}" for k in ("area", "perimeter", "vx")]
            if prev is not None:
                diffs.append([abs(m[k] - prev[k]) for k in ("area", "perimeter", "vx")])
            lines.append(f"| {c} | {dt:g} | {s['steps']} | {cpu:.1f} | {m['area']:.7f} | {m['perimeter']:.7f} | "
                         f"{m['vx']:.6f} | " + " | ".join(d) + " |")
            print(lines[-1], file=sys.stderr, flush=True)  # progress; stdout gets the table
            prev = m
        diffs = np.array(diffs)
        r = [np.polyfit(np.log(dts[1:]), np.log(diffs[:, j]), 1)[0] for j in range(3)]
        rates.append(f"{c}: order in dt (slope of the differences) area {r[0]:.2f}, perimeter {r[1]:.2f}, "
                     f"vx {r[2]:.2f}")
    return "\n".join(lines + [""] + rates)


def circle(cfls=(0.5, 0.25), ref_cfl=0.125) -> str:
    def final(out):
        with open(out / "diagnostics.csv") as f:
            last = list(csv.DictReader(f))[-1]
        return {k: float(last[k]) for k in ("area", "perimeter", "xc")}

    out, cpu_ref, s_ref = _run([f"method.fe.cfl={ref_cfl}", "method.fe.coupling=\"second\""])
    ref = final(out)
    lines = [f"reference: second order, cfl {ref_cfl}, {s_ref['steps']} steps, {cpu_ref:.0f} s CPU: "
             f"area {ref['area']:.7f}, perimeter {ref['perimeter']:.7f}, xc {ref['xc']:.7f}", "",
             "| coupling | cfl | steps | CPU s | err area | err perimeter | err xc | max rel err |",
             "|---|---|---|---|---|---|---|---|"]
    print(lines[0], file=sys.stderr, flush=True)
    for c in ("first", "second"):
        for cfl in cfls:
            out, cpu, s = _run([f"method.fe.cfl={cfl}", f"method.fe.coupling=\"{c}\""])
            v = final(out)
            e = {k: (v[k] - ref[k]) / ref[k] for k in v}
            lines.append(f"| {c} | {cfl:g} | {s['steps']} | {cpu:.1f} | {e['area']:+.2e} | {e['perimeter']:+.2e} | "
                         f"{e['xc']:+.2e} | {max(abs(x) for x in e.values()):.2e} |")
            print(lines[-1], file=sys.stderr, flush=True)  # progress; stdout gets the table
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--settled", action="store_true")
    ap.add_argument("--matched-reinit", action="store_true", help="settled: reinitialise at the same times at every dt")
    ap.add_argument("--outside", choices=("extrapolate", "b0"), help="settled: method.fe.outside")
    ap.add_argument("--mesh-motion", choices=("ale", "remesh"), help="settled: method.fe.mesh_motion")
    ap.add_argument("--couplings", nargs="+", default=["first", "second"], choices=("first", "second"))
    ap.add_argument("--dts", nargs="+", type=float, default=[0.006, 0.003, 0.0015],
                    help="settled: the ladder of fixed steps")
    ap.add_argument("--circle", action="store_true")
    ap.add_argument("--h", type=float, default=1 / 20, help="grid spacing of the settled runs")
    ap.add_argument("--mesh", type=float, default=0.075, help="mesh size of the settled runs")
    args = ap.parse_args()
    if args.settled:
        print(settled(dts=tuple(args.dts), h=args.h, mesh=args.mesh, matched_reinit=args.matched_reinit,
                      outside=args.outside, mesh_motion=args.mesh_motion,
                      couplings=tuple(args.couplings)))
    if args.circle:
        print(circle())


if __name__ == "__main__":
    main()
