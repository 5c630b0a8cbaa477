"""Cost and quality of the FE cell meshes: gmsh's 2D algorithms, the boundary's input form, DOLFINx's mesh.

For each variant (``Mesh.Algorithm`` x ``Mesh.Smoothing`` x boundary form x options set once or per
mesh) the four seed shapes, resampled at the mesh size as the FE stepper does, are meshed again and
again; the variants take turns within every round, so that all of them meet the same machine load.
Columns: the median (and the fastest round's) CPU milliseconds per mesh (CPU time of this
process: the machine is shared, and wall time there mostly measures the other jobs) of the gmsh part
(:func:`fem_cell.fe.meshing.gmsh_triangulate`: model, generate, arrays), the smallest angle over all
meshes, the mean over meshes of the smallest angle, and the mean number of triangles. A second table
times (CPU) the DOLFINx mesh from the same arrays (:func:`fem_cell.fe.dolfinx_compat.mesh_from_arrays`, on any
supported DOLFINx) by DOLFINx's default path (on 0.5.2 the dual graph and graph partitioner) and by the serial
one the adapter takes.

Run::

    .venv/bin/python benchmarks/bench_meshing.py [--size 0.05] [--rounds 15]
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np

import fem_cell  # noqa: F401  (runtime settings first)
from fem_cell.fe import meshing
from fem_cell.shapes import shape_polygon

ALGORITHMS = {1: "MeshAdapt", 2: "Automatic", 5: "Delaunay", 6: "Frontal-Delaunay", 8: "Frontal-Delaunay quads"}


def min_angles(x: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Smallest angle (degrees) of each triangle (first three nodes)."""
    P = x[cells[:, :3]]
    out = np.full(len(cells), 180.0)
    for k in range(3):
        a = P[:, (k + 1) % 3] - P[:, k]
        b = P[:, (k + 2) % 3] - P[:, k]
        c = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
        out = np.minimum(out, np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))
    return out


def gmsh_table(size: float, rounds: int, order: int = 1) -> str:
    polys = [meshing.resample_polygon(shape_polygon(k, (0.0, 0.0), 800), size).points
             for k in ("circle", "ellipse", "peanut", "petal")]
    variants = [dict(algorithm=a, smoothing=s, boundary=b, once=o)
                for a, s, b, o in itertools.product(ALGORITHMS, (1, 0), meshing.BOUNDARY_FORMS, (True, False))]
    times = [[] for _ in variants]
    quality = [None] * len(variants)
    for r in range(rounds + 1):  # round 0 warms up
        for k, v in enumerate(variants):
            t_round, angles, tris = 0.0, [], []
            for pts in polys:
                if not v["once"]:
                    meshing._gmsh_options.clear()  # every option set again, as per-mesh code does
                t0 = time.process_time()
                x, cells, _ = meshing.gmsh_triangulate(pts, size, order, v["boundary"], v["algorithm"], v["smoothing"])
                t_round += time.process_time() - t0
                angles.append(min_angles(x, cells).min())
                tris.append(len(cells))
            if r:
                times[k].append(t_round / len(polys))
            quality[k] = (min(angles), float(np.mean(angles)), float(np.mean(tris)))
    out = [f"mesh size {size:g}, order {order}, {rounds} rounds, load average before/after: see header\n",
           "| algorithm | smoothing | boundary | options | ms per mesh (median) | fastest round | min angle | "
           "mean min angle | triangles |", "|---" * 9 + "|"]
    base = None
    for v, t, (amin, amean, ntri) in zip(variants, times, quality):
        med = 1e3 * float(np.median(t))
        if (v["algorithm"], v["smoothing"], v["boundary"], v["once"]) == (6, 1, "geo", False):
            base = med
        out.append(f"| {v['algorithm']} {ALGORITHMS[v['algorithm']]} | {v['smoothing']} | {v['boundary']} | "
                   f"{'once' if v['once'] else 'per mesh'} | {med:.2f} | {1e3 * min(t):.2f} | {amin:.1f} | "
                   f"{amean:.1f} | {ntri:.0f} |")
    if base:
        out.append(f"\n(the previous default, 6 Frontal-Delaunay, smoothing 1, geo, per mesh: {base:.2f} ms)")
    return "\n".join(out)


def create_mesh_table(size: float, rounds: int) -> str:
    from fem_cell.fe import dolfinx_compat as compat

    pts = meshing.resample_polygon(shape_polygon("circle", (0.0, 0.0), 800), size).points
    x, cells, _ = meshing.gmsh_triangulate(pts, size)
    cells = np.ascontiguousarray(cells[:, compat.gmsh_triangle_perm(3)], dtype=np.int64)
    x = np.ascontiguousarray(x)
    variants = {
        "DOLFINx's default path (0.5.2: dual graph + partitioner, shared-facet ghosts)":
            lambda: compat.mesh_from_arrays(cells, x, serial=False),
        "serial partitioner, no ghosts (compat.mesh_from_arrays)": lambda: compat.mesh_from_arrays(cells, x),
    }
    t = {k: [] for k in variants}
    for r in range(rounds * 4 + 1):
        for k, f in variants.items():
            t0 = time.process_time()
            f()
            if r:
                t[k].append(time.process_time() - t0)
    out = [f"create_mesh, {len(cells)} triangles, DOLFINx {compat.dolfinx.__version__} (0.9+ skips the partitioner "
           "on one process by itself: there the two rows are the same call):\n",
           "| variant | ms (median) | fastest |", "|---|---|---|"]
    for k, v in t.items():
        out.append(f"| {k} | {1e3 * np.median(v):.2f} | {1e3 * min(v):.2f} |")
    return "\n".join(out)


def main() -> None:
    import os

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=float, default=0.05)
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--order", type=int, default=1)
    args = ap.parse_args()
    print(f"load average at start: {os.getloadavg()[0]:.2f}")
    print(gmsh_table(args.size, args.rounds, args.order))
    print()
    print(create_mesh_table(args.size, args.rounds))
    print(f"\nload average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
