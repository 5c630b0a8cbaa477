"""Soak test of the FE solver: many remeshes in one process, watching memory and MPI communicators.

Every FE step builds a new gmsh mesh, a new DOLFINx mesh, function space and
forms. Anything a step leaks (a PETSc object, an MPI communicator duplicated by
a mesh and never freed, a cached form) accumulates over a long run; MPICH
stops at 2048 live communicators with "too many communicators" (the failure of
DOLFINx issue #3061). This script runs the circle scene in a small window that
follows the cell (coarse grid, small mesh, a long T) for ``--steps`` steps and
every ``--every`` steps samples

* the resident set size (``VmRSS`` of ``/proc/self/status``), and
* the number of live MPI communicators: Open MPI numbers its communicators
  by their Fortran handle, an index into one table; the live ones are the
  indices :meth:`mpi4py.MPI.Comm.f2py` accepts (the table is scanned up to
  a run of unused indices).

The samples go to ``OUT/soak.csv`` as they are taken (a run that is stopped
keeps what it measured); at the end (or with ``--report`` on an existing CSV)
``OUT/soak.png`` and ``OUT/soak.md`` (the table for ``docs/performance.md``).

Run::

    .venv/bin/python benchmarks/soak.py --steps 100000 --out /tmp/soak       # the full soak
    .venv/bin/python benchmarks/soak.py --report /tmp/soak/soak.csv --out docs/img  # plot + table only
"""

from __future__ import annotations

import argparse
import csv
import gc
import math
import sys
import time
from pathlib import Path

import numpy as np

import fem_cell  # noqa: F401  (runtime settings first)
from fem_cell.scene import load_scene

#: The soak scene: the paper's circle in a 3 x 3 window that follows it, a coarse grid and mesh, a new gmsh
#: mesh every step (what is soaked is the mesh, space and form creation).
SOAK_SETTINGS = ["grid.extent=[-1.5, 1.5, -1.5, 1.5]", "grid.follow=true", "grid.h=0.0666666666666666",
                 "method.fe.mesh_size=0.1", 'method.fe.mesh_motion="remesh"', "time.T=1e6", "output.fields=false",
                 "output.plots=false"]

#: Largest gap of unused Fortran handles the communicator scan steps over.
SCAN_GAP = 256

#: The target: resident memory growth over the whole soak (MB).
TARGET_GROWTH_MB = 50.0


def rss_mb() -> float:
    """Resident set size of this process in MB (``VmRSS`` of ``/proc/self/status``)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return math.nan


def live_communicators() -> int:
    """Number of live MPI communicators of this process (Open MPI: valid Fortran handles)."""
    from mpi4py import MPI

    n, gap, i = 0, 0, 0
    while gap < SCAN_GAP:
        try:
            c = MPI.Comm.f2py(i)
            ok = c != MPI.COMM_NULL
        except MPI.Exception:
            ok = False
        n, gap = (n + 1, 0) if ok else (n, gap + 1)
        i += 1
    return n


FIELDS = ("step", "t", "wall_s", "rss_mb", "communicators", "cells", "area")


def soak(steps: int, every: int, out: Path | None = None, log=print) -> list[dict]:
    """Run ``steps`` FE steps (each one a remesh) and sample memory and communicators every ``every`` steps.

    Returns the samples (also appended to ``out/soak.csv`` as they come, if ``out`` is given).
    """
    from fem_cell.fe import make_stepper

    scene = load_scene("demos/scenes/circle.toml", SOAK_SETTINGS)
    st = make_stepper(scene)
    dt = st.suggested_dt()
    samples: list[dict] = []
    f = writer = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        f = (out / "soak.csv").open("w", newline="")
        writer = csv.DictWriter(f, FIELDS)
        writer.writeheader()
    w0 = time.perf_counter()

    def sample() -> None:
        gc.collect()
        d = st.diagnostics()
        s = dict(step=st.steps, t=st.t, wall_s=time.perf_counter() - w0, rss_mb=rss_mb(),
                 communicators=live_communicators(), cells=d.get("cells") or 0, area=d["area"])
        samples.append(s)
        if writer is not None:
            writer.writerow(s)
            f.flush()
        log(f"step {s['step']:7d}  t = {s['t']:9.3f}  RSS {s['rss_mb']:7.1f} MB  communicators {s['communicators']}"
            f"  cells {s['cells']}  area {s['area']:.5f}  ({s['wall_s']:.0f} s)")

    sample()
    while st.steps < steps:
        st.advance(dt)
        st.diagnostics()
        if st.steps % every == 0:
            sample()
    if f is not None:
        f.close()
    return samples


def read_samples(path: Path) -> list[dict]:
    with Path(path).open() as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def growth(samples: list[dict], warm: int = 1) -> dict:
    """RSS and communicator growth from the sample after ``warm`` (the JIT and first meshes loaded) to the last."""
    s0, s1 = samples[min(warm, len(samples) - 1)], samples[-1]
    rss = np.array([s["rss_mb"] for s in samples])
    steps = np.array([s["step"] for s in samples])
    late = steps >= s0["step"]
    slope = np.polyfit(steps[late], rss[late], 1)[0] * 1000 if late.sum() >= 2 else math.nan
    return dict(from_step=int(s0["step"]), to_step=int(s1["step"]), rss0=s0["rss_mb"], rss1=s1["rss_mb"],
                growth_mb=s1["rss_mb"] - s0["rss_mb"], slope_mb_per_1000=slope,
                comm0=int(s0["communicators"]), comm1=int(s1["communicators"]),
                comm_max=int(max(s["communicators"] for s in samples)))


def report(samples: list[dict], out: Path) -> str:
    """Write ``soak.png`` and ``soak.md`` into ``out``; return the markdown."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = growth(samples)
    steps = np.array([s["step"] for s in samples])
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.6))
    a1.plot(steps, [s["rss_mb"] for s in samples], ".-")
    a1.set_xlabel("FE steps (remeshes)")
    a1.set_ylabel("resident memory (MB)")
    a1.set_title(f"RSS: {g['growth_mb']:+.1f} MB from step {g['from_step']} to {g['to_step']}")
    a2.plot(steps, [s["communicators"] for s in samples], ".-")
    a2.set_xlabel("FE steps (remeshes)")
    a2.set_ylabel("live MPI communicators")
    a2.set_title(f"communicators: {g['comm0']} -> {g['comm1']} (max {g['comm_max']})")
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "soak.png", dpi=110)
    plt.close(fig)
    rows = ["| step | t | wall s | RSS MB | live communicators | cells | area |", "|---" * 7 + "|"]
    pick = samples if len(samples) <= 12 else [samples[i] for i in
                                               sorted(set(np.linspace(0, len(samples) - 1, 12).astype(int)))]
    for s in pick:
        rows.append(f"| {int(s['step'])} | {s['t']:.2f} | {s['wall_s']:.0f} | {s['rss_mb']:.1f} | "
                    f"{int(s['communicators'])} | {int(s['cells'])} | {s['area']:.5f} |")
    rows.append("")
    rows.append(f"RSS from step {g['from_step']} to {g['to_step']}: {g['rss0']:.1f} -> {g['rss1']:.1f} MB "
                f"({g['growth_mb']:+.1f} MB, least-squares slope {g['slope_mb_per_1000']:+.3f} MB per 1000 steps; "
                f"target < {TARGET_GROWTH_MB:g} MB over the soak); live communicators {g['comm0']} -> {g['comm1']} "
                f"(max {g['comm_max']}).")
    md = "\n".join(rows) + "\n"
    (out / "soak.md").write_text(md)
    return md


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100_000, help="FE steps (each one a remesh)")
    ap.add_argument("--every", type=int, default=1000, help="sample every this many steps")
    ap.add_argument("--out", type=Path, default=Path("/tmp/soak"), help="folder for soak.csv, soak.png, soak.md")
    ap.add_argument("--report", type=Path, help="only make the plot and table from this soak.csv")
    args = ap.parse_args(argv)
    samples = read_samples(args.report) if args.report else soak(args.steps, args.every, args.out,
                                                                  log=lambda m: print(m, flush=True))
    print(report(samples, args.out))
    g = growth(samples)
    ok = g["growth_mb"] < TARGET_GROWTH_MB
    print(f"{'PASS' if ok else 'FAIL'}: RSS growth {g['growth_mb']:+.1f} MB (target < {TARGET_GROWTH_MB:g} MB)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
