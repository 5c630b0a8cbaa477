"""Start-up cost: `fem-cell run`, `fem-cell check` and a sweep point, cold (empty caches) and warm.

Run::

    .venv/bin/python benchmarks/bench_startup.py [--rounds 1] [--cases run check point]

Three commands, each in a fresh process:

* ``run``: ``fem-cell run demos/scenes/circle.toml --set time.T=0.05`` (FE, the default method);
* ``check``: ``fem-cell check demos/scenes/circle.toml``;
* ``point``: one point of a sweep, ``python -m fem_cell.sweep.point RUN_DIR``, the circle to T = 0.05 with
  ``model.beta = 4``.

Each is timed with its caches (``FEM_CELL_CACHE``, numba's kernels and FFCx's
forms) in three states: ``cold`` (an empty cache folder: everything compiles),
``after warmup`` (an empty cache folder after ``fem-cell warmup``: the first
run of a new user) and ``warm`` (run again). The warm-up itself is timed on
its own empty folder. Each time is split into

* ``imports``: the interpreter's start and the modules the command needs (fem_cell, numpy, DOLFINx, ...);
* ``set-up``: the solver's initial state (``make_stepper``: the level set; the first mesh and forms are made
  in the first step, under ``solve``);
* ``compile``: numba's compiles and FFCx's form builds, wherever they happened (timed by
  :class:`fem_cell.compile_meter.CompileMeter`);
* ``solve``: the rest (the time steps and the outputs).

``check`` has no solver: its set-up is the whole command. Wall seconds, one
row per round; other processes on the machine lengthen them (the header line of
``docs/bench/bench_startup.md`` gives the load), less so the ``CPU`` column: the
CPU seconds of the command's process and its children (the C compiler of FFCx).
"""

from __future__ import annotations

import time

_T0 = time.perf_counter()

import argparse  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
CIRCLE = REPO / "demos" / "scenes" / "circle.toml"
T_END = 0.05
CASES = ("run", "check", "point")


# -- the child: one command, timed by phase -------------------------------------------------------------------
def _point_dir(root: Path) -> Path:
    import tomllib

    raw = tomllib.loads(CIRCLE.read_text())
    raw["time"]["T"] = T_END
    raw["model"]["beta"] = 4.0
    run_dir = root / "runs" / "beta=4"
    run_dir.mkdir(parents=True)
    (run_dir / "point.json").write_text(json.dumps({"id": "beta=4", "kind": "run", "mode": None, "values": {},
                                                    "raw": raw, "source": str(CIRCLE),
                                                    "base_dir": str(CIRCLE.parent)}))
    return run_dir


def child(case: str, out: Path) -> dict[str, float]:
    import fem_cell  # noqa: F401  (the caches first)
    from fem_cell.compile_meter import CompileMeter

    with CompileMeter() as meter:
        import fem_cell.cli  # noqa: F401
        import fem_cell.scene  # noqa: F401

        if case != "check":
            import fem_cell.fe  # noqa: F401  (DOLFINx, gmsh, UFL)
            import fem_cell.methods
            import fem_cell.timeloop  # noqa: F401
        if case == "point":
            import fem_cell.sweep.point  # noqa: F401
        t_imports = time.perf_counter()
        c_imports = meter.numba_s + meter.ffcx_s

        setup = {"s": 0.0, "c": 0.0}
        if case != "check":
            import fem_cell.fd
            import fem_cell.fe

            def timed(make):
                def wrapper(scene):
                    t, c = time.perf_counter(), meter.numba_s + meter.ffcx_s
                    try:
                        return make(scene)
                    finally:
                        setup["s"] += time.perf_counter() - t
                        setup["c"] += meter.numba_s + meter.ffcx_s - c
                return wrapper

            for mod in (fem_cell.methods, fem_cell.fe, fem_cell.fd):
                mod.make_stepper = timed(mod.make_stepper)
        if case == "run":
            rc = fem_cell.cli.main(["run", str(CIRCLE), "--set", f"time.T={T_END}", "--out", str(out / "run")])
        elif case == "check":
            import contextlib
            import io

            with contextlib.redirect_stdout(io.StringIO()):
                rc = fem_cell.cli.main(["check", str(CIRCLE)])
        else:
            rc = fem_cell.sweep.point.main([str(_point_dir(out))])
        if rc != 0:
            raise SystemExit(f"bench_startup: {case} exited {rc}")
    t_end = time.perf_counter()
    compile_s = meter.numba_s + meter.ffcx_s
    if case == "check":
        setup["s"], setup["c"] = t_end - t_imports, compile_s - c_imports
    return {"internal": t_end - _T0, "imports": t_imports - _T0 - c_imports, "setup": setup["s"] - setup["c"],
            "compile": compile_s, "solve": t_end - t_imports - setup["s"] - (compile_s - c_imports - setup["c"]),
            "kernels": meter.compiled, "forms": meter.ffcx_builds}


# -- the parent --------------------------------------------------------------------------------------------------
def _cpu_children() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _spawn(args: list[str], cache: Path) -> tuple[float, float, str]:
    env = dict(os.environ, FEM_CELL_CACHE=str(cache))
    env.pop("NUMBA_CACHE_DIR", None)
    t, c = time.perf_counter(), _cpu_children()
    r = subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t, _cpu_children() - c
    if r.returncode != 0:
        raise SystemExit(f"bench_startup: {' '.join(args)} failed:\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}")
    return wall, cpu, r.stdout


def measure(case: str, cache: Path) -> dict[str, float]:
    with tempfile.TemporaryDirectory(prefix="bench_startup-out-") as out:
        wall, cpu, stdout = _spawn([__file__, "--child", case, "--out", out], cache)
    res = json.loads(stdout.strip().splitlines()[-1])
    res["wall"], res["cpu"] = wall, cpu
    res["imports"] += wall - res["internal"]  # the interpreter's own start
    return res


def warmup(cache: Path) -> dict[str, float]:
    wall, cpu, stdout = _spawn(["-m", "fem_cell.cli", "warmup"], cache)
    last = stdout.strip().splitlines()[-1]
    return {"wall": wall, "cpu": cpu, "line": last}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES))
    ap.add_argument("--child", choices=CASES, help=argparse.SUPPRESS)
    ap.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.out)))
        return

    rows: list[tuple[str, str, dict[str, float]]] = []
    warmups: list[dict[str, float]] = []
    for _ in range(args.rounds):
        for case in args.cases:
            with tempfile.TemporaryDirectory(prefix="bench_startup-cache-") as cache:
                rows.append((case, "cold", measure(case, Path(cache))))
        with tempfile.TemporaryDirectory(prefix="bench_startup-cache-") as cache:
            warmups.append(warmup(Path(cache)))
            for case in args.cases:
                rows.append((case, "after warmup", measure(case, Path(cache))))
            for case in args.cases:
                rows.append((case, "warm", measure(case, Path(cache))))
        print(f"# round done: warm-up {warmups[-1]['wall']:.1f} s", file=sys.stderr, flush=True)

    print(f"Wall seconds of each command in a fresh process (circle scene, T = {T_END} for run and point), "
          f"{args.rounds} round(s)")
    print()
    print("| command | caches | wall | CPU | imports | set-up | compile | solve | kernels compiled | forms built |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    order = {"cold": 0, "after warmup": 1, "warm": 2}
    for case, state, r in sorted(rows, key=lambda x: (CASES.index(x[0]), order[x[1]])):
        print(f"| {case} | {state} | {r['wall']:.1f} | {r['cpu']:.1f} | {r['imports']:.1f} | {r['setup']:.1f} | {r['compile']:.1f} | "
              f"{r['solve']:.1f} | {r['kernels']} | {r['forms']} |")
    print()
    for w in warmups:
        print(f"`fem-cell warmup` on an empty cache folder: {w['wall']:.1f} s wall, {w['cpu']:.1f} CPU s of its "
              f"processes ({w['line']})")


if __name__ == "__main__":
    main()
