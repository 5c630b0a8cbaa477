"""Benchmark of the FE moving-boundary solver.

1. Wall and CPU time per step, per stage, at three mesh sizes (the circle
   scene, h = 1/30, 30 steps after 12 warm-up steps (one reinitialisation, compiled kernels loaded)).
2. The circle scene to t = 0.5556 with the FE solver at a few settings and
   the FD reference at h = 1/30 (``--fd``), their final area, perimeter,
   centroid and mean velocity over t >= 0.5, the errors against a fine FE
   reference (h = 1/60, mesh 0.025, cfl 0.5) and the wall times.

Run::

    .venv/bin/python benchmarks/bench_fe.py            # stage table only (about 1 min)
    .venv/bin/python benchmarks/bench_fe.py --mesh-motion remesh ale   # both mesh motions, one run
    .venv/bin/python benchmarks/bench_fe.py --circle   # plus the FE circle runs (several minutes)
    .venv/bin/python benchmarks/bench_fe.py --circle --fd   # plus the FD reference (1-2 min more)
    .venv/bin/python benchmarks/bench_fe.py --no-stages --shapes   # the four seed shapes, FE and FD
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import fem_cell  # noqa: F401  (runtime settings first)
from fem_cell.scene import load_scene


def stage_table(sizes=(0.1, 0.05, 0.025), steps=30, warm=12, motions=None) -> str:
    """The per-stage table; ``motions``: one row per ``method.fe.mesh_motion`` at each size (default: the
    scene's own)."""
    from fem_cell.fe import make_stepper

    rows = []
    for size, motion in [(s, m) for s in sizes for m in (motions or [None])]:
        sets = [f"method.fe.mesh_size={size}"] + ([f'method.fe.mesh_motion="{motion}"'] if motion else [])
        sc = load_scene("demos/scenes/circle.toml", sets)
        st = make_stepper(sc)
        dt = st.suggested_dt()
        for _ in range(warm):
            st.advance(dt)
            st.diagnostics()
        before = st.stage_times()
        c0, w0 = time.process_time(), time.perf_counter()
        for _ in range(steps):
            st.advance(dt)
            st.diagnostics()
        cpu, wall = (time.process_time() - c0) / steps, (time.perf_counter() - w0) / steps
        after = st.stage_times()
        per = {k: (after[k] - before[k]) / steps for k in after}
        label = sc["method.fe.mesh_motion"]
        rows.append((size, label, st.solver.cell_mesh.num_cells, wall, cpu, per,
                     f"{st.remesh_count}/{st.steps}"))
    keys = [k for k in rows[0][5] if k != "output"]
    out = ["| mesh size | mesh motion | cells | wall ms/step | CPU ms/step | " + " | ".join(keys)
           + " | gmsh meshes/steps |", "|---" * (6 + len(keys)) + "|"]
    for size, label, cells, wall, cpu, per, meshes in rows:
        out.append(f"| {size:g} | {label} | {cells} | {1e3 * wall:.1f} | {1e3 * cpu:.1f} | "
                   + " | ".join(f"{1e3 * per[k]:.1f}" for k in keys) + f" | {meshes} |")
    return "\n".join(out)


def _finish(diag: dict, wall: float, steps: int, label: str, cpu: float = float("nan")) -> dict:
    t = diag["t"]
    late = t >= 0.5
    vx = (diag["xc"][late][-1] - diag["xc"][late][0]) / (t[late][-1] - t[late][0])
    return dict(label=label, area=diag["area"][-1], perimeter=diag["perimeter"][-1], xc=diag["xc"][-1], vx=vx,
                wall=wall, cpu=cpu, steps=steps)


def run_fe(h=1 / 30, size=0.05, cfl=0.5, degree=1, T=None, label=None) -> dict:
    from fem_cell.fe import make_stepper

    sc = load_scene("demos/scenes/circle.toml", [f"grid.h={h}", f"method.fe.mesh_size={size}",
                                                  f"method.fe.cfl={cfl}", f"method.fe.degree={degree}"])
    T = T or sc.T
    st = make_stepper(sc)
    dt = st.suggested_dt()
    rows = {k: [] for k in ("t", "area", "perimeter", "xc")}
    w0, c0 = time.perf_counter(), time.process_time()
    while st.t < T - 1e-12:
        st.advance(min(dt, T - st.t))
        d = st.diagnostics()
        for k in rows:
            rows[k].append(st.t if k == "t" else d[k])
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    return _finish({k: np.array(v) for k, v in rows.items()}, wall, st.steps,
                   label or f"FE P{degree} h=1/{round(1 / h)} mesh {size} cfl {cfl}", cpu)


def run_fd(h=1 / 30) -> dict:
    """The FD reference; area and perimeter by the contour (second order), centroid of the contour polygon."""
    from fem_cell.fd import make_stepper
    from fem_cell.levelset.contour import zero_contours
    from fem_cell.shapes import polygon_area, polygon_centroid, polygon_perimeter

    sc = load_scene("demos/scenes/circle.toml", [f"grid.h={h}", "method.name=fd"])
    st = make_stepper(sc)
    dt = st.suggested_dt()
    T = sc.T
    rows = {k: [] for k in ("t", "area", "perimeter", "xc")}
    w0, c0 = time.perf_counter(), time.process_time()
    k = 0
    while st.t < T - 1e-12:
        st.advance(min(dt, T - st.t))
        k += 1
        if k % 100 == 0 or st.t >= T - 1e-12:
            poly = zero_contours(st.psi, st.grid)[0]
            rows["t"].append(st.t)
            rows["area"].append(polygon_area(poly))
            rows["perimeter"].append(polygon_perimeter(poly))
            rows["xc"].append(polygon_centroid(poly)[0])
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    return _finish({k: np.array(v) for k, v in rows.items()}, wall, st.steps, f"FD h=1/{round(1 / h)}", cpu)


def circle_table(fd: bool) -> str:
    ref = run_fe(h=1 / 60, size=0.025, cfl=0.5, label="FE reference h=1/60 mesh 0.025 cfl 0.5")
    runs = [run_fe(size=0.1), run_fe(), run_fe(cfl=0.25), run_fe(h=1 / 45, size=0.035)]
    if fd:
        runs.append(run_fd())
    out = ["| run | steps | wall s | CPU s | area | perimeter | xc | vx (t >= 0.5) | err area | err perim | err xc "
           "| err vx |", "|---" * 12 + "|"]
    for r in [ref] + runs:
        e = {k: abs(r[k] - ref[k]) for k in ("area", "perimeter", "xc", "vx")}
        out.append(f"| {r['label']} | {r['steps']} | {r['wall']:.1f} | {r['cpu']:.1f} | {r['area']:.5f} | "
                   f"{r['perimeter']:.5f} | {r['xc']:.5f} | {r['vx']:.4f} | " + " | ".join(f"{e[k]:.2e}" for k in e)
                   + " |")
    return "\n".join(out)


def _contour(stepper) -> tuple[float, float, float]:
    from fem_cell.levelset.contour import zero_contours
    from fem_cell.shapes import polygon_area, polygon_centroid, polygon_perimeter

    poly = zero_contours(stepper.psi, stepper.grid)[0]
    return polygon_area(poly), polygon_perimeter(poly), float(polygon_centroid(poly)[0])


def shapes_table() -> str:
    """The four seed shapes at default settings to t = 0.5556: FE and FD, zero-contour measures."""
    from fem_cell.fd import make_stepper as make_fd
    from fem_cell.fe import make_stepper as make_fe

    out = ["| shape | FE area | FD area | FE perimeter | FD perimeter | FE xc | FD xc | FE s | FD s |",
           "|---" * 9 + "|"]
    for shape in ("circle", "ellipse", "peanut", "petal"):
        res = []
        for make, over in ((make_fe, []), (make_fd, ["method.name=fd"])):
            sc = load_scene(f"demos/scenes/{shape}.toml", over)
            st = make(sc)
            dt = st.suggested_dt()
            w0 = time.perf_counter()
            while st.t < sc.T - 1e-12:
                st.advance(min(dt, sc.T - st.t))
            res.append((*_contour(st), time.perf_counter() - w0))
        (a1, p1, x1, w1), (a2, p2, x2, w2) = res
        out.append(f"| {shape} | {a1:.5f} | {a2:.5f} | {p1:.5f} | {p2:.5f} | {x1:.5f} | {x2:.5f} | {w1:.1f} | {w2:.1f} |")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--circle", action="store_true", help="also run the circle scene to t = 0.5556")
    ap.add_argument("--fd", action="store_true", help="with --circle: also the FD reference at h = 1/30")
    ap.add_argument("--shapes", action="store_true", help="the four seed shapes, FE and FD (about 5 min)")
    ap.add_argument("--no-stages", action="store_true", help="skip the per-stage table")
    ap.add_argument("--mesh-motion", nargs="+", choices=("remesh", "ale"), default=None,
                    help="stage-table rows for these method.fe.mesh_motion values (default: the scene's)")
    args = ap.parse_args()
    if not args.no_stages:
        print("Per-step cost, circle scene, h = 1/30, P1 (ms):\n")
        print(stage_table(motions=args.mesh_motion))
        print()
    if args.circle:
        print("Circle scene to t = 0.5556:\n")
        print(circle_table(args.fd))
        print()
    if args.shapes:
        print("Four seed shapes to t = 0.5556, default settings:\n")
        print(shapes_table())


if __name__ == "__main__":
    main()
