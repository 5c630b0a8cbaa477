"""Sweep engines: wall-time speed-up on 2 cores for 8 points, and the per-point overhead of an engine.

One script, back to back (timings on a shared machine are only meaningful as
ratios measured in one run), for the same 8-point sweep (an FD run with the
flux on, beta in [2.5, 6]):

* ``in-process``: the 8 points run one after another in this process
  (``timeloop.run``, no engine): the cost of the points themselves;
* ``local 1`` / ``local 2``: ``fem-cell sweep --engine local --workers 1|2``;
* ``mpi 1`` / ``mpi 2``: ``mpirun -n 1|2 fem-cell sweep --engine mpi``.

Speed-up = wall(1 worker) / wall(2 workers) per engine. Per-point overhead =
(wall(engine, 1 worker) - wall(in-process)) / 8: a fresh process per point
(interpreter, imports, MPI singleton), the scheduler's polling, results.csv
and the plots, spread over the points. The same difference in CPU time
(user + sys of this process, or of the sweep and all its processes) is also
given: unlike the wall time it hardly depends on what else the machine runs.
Every sweep's results.csv is checked to give the same rows as the others.

Run::

    python benchmarks/bench_sweep.py [--rounds 1] [--T 0.2] [--out /tmp/bench_sweep]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import fem_cell  # noqa: F401  (threads, caches, logging first)

REPO = Path(__file__).resolve().parent.parent
BETAS = [2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0]
MPI_ENV = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}


def sweep_text(T: float) -> str:
    return f'''base = "{REPO / "demos" / "scenes" / "circle.toml"}"
[set]
"method.name" = "fd"
"grid.h" = 0.1
"grid.extent" = [-1.0, {max(2.0, 1.2 + 4.0 * T)!r}, -1.0, 1.0]
"time.T" = {T!r}
"method.fd.velocity_lag" = 20
"output.fields" = false
"output.plots" = false
[axes]
"model.beta" = {BETAS!r}
'''


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def in_process(sweep_file: Path, out: Path) -> tuple[float, float]:
    """The points one after another in this process, without an engine: (wall, CPU) seconds."""
    import importlib

    from fem_cell.sweep import load_sweep
    from fem_cell.timeloop import run

    t0, c0 = time.perf_counter(), time.process_time()
    for p in load_sweep(sweep_file).points:
        mod = importlib.import_module({"fd": "fem_cell.fd", "fe": "fem_cell.fe"}[p.scene.method])
        run(p.scene, mod.make_stepper(p.scene), out / p.id, progress=False)
    return time.perf_counter() - t0, time.process_time() - c0


def engine(sweep_file: Path, out: Path, name: str, n: int) -> tuple[float, float]:
    """One ``fem-cell sweep`` command: (wall, CPU of it and every process it started) seconds."""
    cmd = [sys.executable, "-m", "fem_cell.cli", "sweep", str(sweep_file), "--out", str(out)]
    env = dict(os.environ)
    if name == "mpi":
        cmd = ["mpirun", "-n", str(n), *cmd, "--engine", "mpi"]
        env.update(MPI_ENV)
    else:
        cmd += ["--workers", str(n)]
    t0, c0 = time.perf_counter(), _children_cpu()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if r.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}")
    return wall, cpu


def rows(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open() as f:
        return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in csv.DictReader(f)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=1, help="repeat the five measurements, interleaved")
    ap.add_argument("--T", type=float, default=0.2, help="end time of each point (0.2: 2000 FD steps; the grid "
                    "reaches as far as the fastest cell travels)")
    ap.add_argument("--out", type=Path, default=Path("/tmp/bench_sweep"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    sweep_file = args.out / "sweep.toml"
    sweep_file.write_text(sweep_text(args.T))
    cases = [("in-process", None, 1), ("local", "local", 1), ("local", "local", 2), ("mpi", "mpi", 1),
             ("mpi", "mpi", 2)]
    walls: dict[str, list[float]] = {}
    cpus: dict[str, list[float]] = {}
    reference = None
    for rnd in range(args.rounds):
        for label, name, n in cases:
            out = args.out / f"{label}_{n}_{rnd}"
            shutil.rmtree(out, ignore_errors=True)
            key = f"{label} {n}" if name else label
            wall, cpu = in_process(sweep_file, out) if name is None else engine(sweep_file, out, name, n)
            walls.setdefault(key, []).append(wall)
            cpus.setdefault(key, []).append(cpu)
            if name is not None:
                got = rows(out)
                reference = reference or got
                assert got == reference, f"{key}: results.csv differs from the first engine's"
            print(f"round {rnd + 1}: {key:12s} {wall:7.1f} s wall {cpu:7.1f} s CPU, load average "
                  f"{os.getloadavg()[0]:.1f}", flush=True)
    best = {k: min(v) for k, v in walls.items()}
    cpu = {k: min(v) for k, v in cpus.items()}
    n_pts = len(BETAS)
    res = {
        "points": n_pts, "T": args.T, "rounds": args.rounds, "wall_s": walls, "cpu_s": cpus,
        "cores": len(os.sched_getaffinity(0)),
        "load_average_at_end": os.getloadavg(),
        "speedup_local": best["local 1"] / best["local 2"], "speedup_mpi": best["mpi 1"] / best["mpi 2"],
        "overhead_per_point_local_s": (best["local 1"] - best["in-process"]) / n_pts,
        "overhead_per_point_mpi_s": (best["mpi 1"] - best["in-process"]) / n_pts,
        "cpu_overhead_per_point_local_s": (cpu["local 1"] - cpu["in-process"]) / n_pts,
        "cpu_overhead_per_point_mpi_s": (cpu["mpi 1"] - cpu["in-process"]) / n_pts,
    }
    (args.out / "bench_sweep.json").write_text(json.dumps(res, indent=1) + "\n")
    print("\n| engine | wall, 1 worker (s) | wall, 2 workers (s) | speed-up | overhead per point, wall (s) | "
          "CPU, 1 worker (s) | overhead per point, CPU (s) |\n|---|---|---|---|---|---|---|")
    for e in ("local", "mpi"):
        print(f"| {e} | {best[f'{e} 1']:.1f} | {best[f'{e} 2']:.1f} | {res[f'speedup_{e}']:.2f}x | "
              f"{res[f'overhead_per_point_{e}_s']:.2f} | {cpu[f'{e} 1']:.1f} | "
              f"{res[f'cpu_overhead_per_point_{e}_s']:.2f} |")
    print(f"\nin-process (no engine, 8 points serially): {best['in-process']:.1f} s wall, "
          f"{cpu['in-process']:.1f} s CPU; "
          f"best of {args.rounds} round(s); "
          f"load average at the end {os.getloadavg()[0]:.1f} on {res['cores']} cores; identical results.csv rows "
          f"from every engine run (wall_time_s aside)")


if __name__ == "__main__":
    main()
