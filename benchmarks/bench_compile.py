"""What the numba kernels cost to compile, per kernel and per decoration, and what each decoration runs at.

Run::

    .venv/bin/python benchmarks/bench_compile.py [--rounds 2] [--variants as-is no-inline ...] [--top 15]

Each variant is a fresh process with an empty cache folder that changes every
``@njit`` of fem_cell as it is imported (or numba's settings), compiles
everything by the steps of ``fem-cell warmup`` (CPU seconds of numba's compile
events, by :class:`fem_cell.compile_meter.CompileMeter`), then times steps of
the circle at the paper's grid (h = 1/30): FE (the default method) and FD,
CPU milliseconds per step (this process's CPU time: other processes on
the machine inflate it less than the wall time), the fastest of 3 blocks. The variants run interleaved,
``--rounds`` times, and the tables give each one's median; the step times
are also given as the ratio to ``as-is`` (the decorations in the code).

Variants:

* ``as-is``: the decorations as they are;
* ``inline``: ``inline="always"`` on the small helpers of :data:`HELPERS` (numba inlines their IR into
  every caller before typing it; the code had them so until the measurement of this script);
* ``no-inline``: without any ``inline="always"``;
* ``fastmath``: ``fastmath=True`` everywhere (results change in the last bits);
* ``error-numpy``: ``error_model="numpy"`` everywhere (no check for a division by zero);
* ``opt2``: ``NUMBA_OPT=2`` (LLVM's -O2 instead of -O3);
* ``no-loop-vec``: ``NUMBA_LOOP_VECTORIZE=0`` (LLVM's loop vectoriser off);
* ``no-vec``: the loop and SLP vectorisers off.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

#: The helpers the ``inline`` variant gives ``inline="always"``: module (without ``fem_cell.``) and name.
HELPERS = {
    "fd.ftcs": ("_ghost",), "fe.spline": ("_locate", "_horner"),
    "levelset.advect": ("_M", "_hamiltonian", "_eno2_differences", "_weno5"), "levelset.contour": ("_fraction",),
    "levelset.curvature_si": ("_store_numerator", "_divide_by_grad2"),
    "levelset.extension": ("_advance", "_nearest", "_edge_value"), "levelset.reinit": ("_minmod",),
}

VARIANTS: dict[str, tuple[dict, dict, tuple[str, ...]]] = {
    # name: (options set on every @njit, environment, options removed)
    "as-is": ({}, {}, ()),
    "inline": ({"inline": "helpers"}, {}, ()),
    "no-inline": ({}, {}, ("inline",)),
    "fastmath": ({"fastmath": True}, {}, ()),
    "error-numpy": ({"error_model": "numpy"}, {}, ()),
    "opt2": ({}, {"NUMBA_OPT": "2"}, ()),
    "no-loop-vec": ({}, {"NUMBA_LOOP_VECTORIZE": "0"}, ()),
    "no-vec": ({}, {"NUMBA_LOOP_VECTORIZE": "0", "NUMBA_SLP_VECTORIZE": "0"}, ()),
}


def variant(name: str) -> tuple[dict, dict, tuple[str, ...]]:
    """The options, environment and removed options of ``name``: one of :data:`VARIANTS` or several joined by
    ``+`` (e.g. ``no-inline+opt2``)."""
    opts: dict = {}
    env: dict = {}
    drop: tuple[str, ...] = ()
    for part in name.split("+"):
        o, e, d = VARIANTS[part]
        opts, env, drop = {**opts, **o}, {**env, **e}, drop + d
    return opts, env, drop


def _patch_njit(set_opts: dict, drop: tuple[str, ...]) -> None:
    """Replace ``numba.njit`` before fem_cell imports it (its modules do ``from numba import njit``)."""
    import numba

    original = numba.njit

    def njit(*args, **kwargs):
        if args and callable(args[0]):  # bare @njit
            return njit(**kwargs)(args[0])
        for k in drop:
            kwargs.pop(k, None)
        kwargs.update(set_opts)
        if kwargs.get("inline") != "helpers":
            return original(*args, **kwargs)
        del kwargs["inline"]

        def decorate(fn):
            mod = fn.__module__.removeprefix("fem_cell.")
            inline = {"inline": "always"} if fn.__name__ in HELPERS.get(mod, ()) else {}
            return original(*args, **kwargs, **inline)(fn)

        return decorate

    numba.njit = njit


def _step_ms(method: str, steps: int) -> float:
    from fem_cell.methods import make_stepper
    from fem_cell.scene import load_scene, validate_for

    scene = validate_for(load_scene(None, [f"method.name={method}", "output.plots=false"]), "run")
    st = make_stepper(scene)
    dt = st.suggested_dt()
    st.advance(dt)  # anything left to compile or allocate
    best = float("inf")
    for _ in range(3):
        t0 = time.process_time()
        for _ in range(steps):
            st.advance(dt)
        best = min(best, (time.process_time() - t0) / steps)
    return 1e3 * best


def child(name: str, fe_steps: int, fd_steps: int) -> None:
    set_opts, _env, drop = variant(name)
    _patch_njit(set_opts, drop)
    import fem_cell  # noqa: F401
    from fem_cell.compile_meter import CompileMeter
    from fem_cell.warmup import STEPS

    with CompileMeter(clock=time.process_time) as meter:
        for step in STEPS:
            step.run()
    fe = _step_ms("fe", fe_steps)
    fd = _step_ms("fd", fd_steps)
    print(json.dumps({"variant": name, "numba_cpu_s": meter.numba_s, "kernels": meter.kernels,
                      "signatures": meter.signatures, "fe_ms": fe, "fd_ms": fd}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS),
                    help=f"of {', '.join(VARIANTS)}, or several joined by + (default: each alone)")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--top", type=int, default=15, help="kernels listed (the costliest under as-is)")
    ap.add_argument("--fe-steps", type=int, default=10)
    ap.add_argument("--fd-steps", type=int, default=200)
    ap.add_argument("--json", help="also write every round's results to this file")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    for v in args.variants:
        if not all(part in VARIANTS for part in v.split("+")):
            ap.error(f"unknown variant {v!r}; the variants are {', '.join(VARIANTS)}, or several joined by +")
    if args.child:
        child(args.child, args.fe_steps, args.fd_steps)
        return
    results: dict[str, list[dict]] = {v: [] for v in args.variants}
    for r in range(args.rounds):
        for v in args.variants:
            with tempfile.TemporaryDirectory(prefix="bench_compile-") as cache:
                # NUMBA_CACHE_DIR explicitly: the child imports numba (to change njit) before fem_cell sets it
                env = dict(os.environ, FEM_CELL_CACHE=cache, NUMBA_CACHE_DIR=os.path.join(cache, "numba"),
                           **variant(v)[1])
                out = subprocess.run([sys.executable, __file__, "--child", v, "--fe-steps", str(args.fe_steps),
                                      "--fd-steps", str(args.fd_steps)], env=env, check=True,
                                     capture_output=True, text=True).stdout
            res = json.loads(out.strip().splitlines()[-1])
            results[v].append(res)
            print(f"# round {r + 1}: {v}: compile {res['numba_cpu_s']:.1f} CPU s, FE {res['fe_ms']:.2f} ms/step, "
                  f"FD {res['fd_ms']:.3f} ms/step", file=sys.stderr, flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f)

    med = statistics.median
    base = results.get("as-is") or results[args.variants[0]]
    b_fe, b_fd = med(r["fe_ms"] for r in base), med(r["fd_ms"] for r in base)
    print(f"numba compile of every kernel of `fem-cell warmup` (CPU s) and the step it gives, median of "
          f"{args.rounds} interleaved rounds; step ratios to {'as-is' if 'as-is' in results else args.variants[0]}")
    print()
    print("| variant | compile (CPU s) | FE step (ms) | ratio | FD step (ms) | ratio |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    for v, rs in results.items():
        fe, fd = med(r["fe_ms"] for r in rs), med(r["fd_ms"] for r in rs)
        print(f"| {v} | {med(r['numba_cpu_s'] for r in rs):.1f} | {fe:.2f} | {fe / b_fe:.3f} | {fd:.3f} | "
              f"{fd / b_fd:.3f} |")
    print()
    names = sorted(base[0]["kernels"], key=lambda k: -med(r["kernels"].get(k, 0.0) for r in base))[:args.top]
    print("CPU seconds of each kernel's own compile (without its callees), the costliest; "
          "(n): signatures compiled")
    print()
    print("| kernel | " + " | ".join(results) + " |")
    print("| --- |" + " ---: |" * len(results))
    for k in names:
        cells = []
        for rs in results.values():
            cells.append(f"{med(r['kernels'].get(k, 0.0) for r in rs):.2f}")
        print(f"| {k} ({base[0]['signatures'].get(k, 0)}) | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
