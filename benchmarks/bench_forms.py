"""Per-mesh cost of the DOLFINx forms and spaces of one FE step, by route, on the installed DOLFINx.

Every FE step builds a new mesh, so the five forms of the actin solver (residual F, Jacobian J, mass
of b, area, boundary mass) and the space of b are created again on it. The kernels are compiled once;
what a new mesh costs is finding them and binding them to the new mesh's objects. Routes, timed
interleaved on the same sequence of meshes (the machine's load hits all of them alike):

* ``adapter``: :func:`fem_cell.fe.dolfinx_compat.form` / ``function_space`` (the UFL signature as the key
  of a per-process cache; 0.9+: ``fem.create_form`` of a ``fem.compile_form``);
* ``fem.form``: DOLFINx's public ``fem.form`` with the JIT options on every mesh (it hashes the form and
  looks the compiled module up in the JIT cache each time), and ``fem.FunctionSpace`` on 0.5.2;
* ``signature``: computing the UFL signatures alone (the part of ``adapter`` that is the key);
* ``--before REF``: the adapter of git revision REF (e.g. the name-keyed 0.5.2 path it replaced).

Run (each venv runs it on its DOLFINx)::

    .venv/bin/python benchmarks/bench_forms.py [--meshes 40] [--before 951b61f]
    .venv-dolfinx-current/bin/python benchmarks/bench_forms.py
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import time
from pathlib import Path

import fem_cell  # noqa: F401  (runtime settings first)
from fem_cell.fe import dolfinx_compat as compat
from fem_cell.fe.exact import circle
from fem_cell.fe.meshing import mesh_polygon

import ufl  # noqa: E402
from dolfinx import fem  # noqa: E402

REPO = Path(__file__).resolve().parent.parent


def _load_before(ref: str):
    """The adapter module as it was at git revision ``ref``, importable beside the current one."""
    src = subprocess.run(["git", "-C", str(REPO), "show", f"{ref}:fem_cell/fe/dolfinx_compat.py"],
                         capture_output=True, text=True, check=True).stdout
    path = Path("/tmp") / f"fem_cell_compat_{ref}.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location(f"fem_cell.fe._compat_{ref}", path,
                                                  submodule_search_locations=None)
    mod = importlib.util.module_from_spec(spec)
    mod.__package__ = "fem_cell.fe"
    spec.loader.exec_module(mod)
    return mod


def _ufl_forms(V, msh):
    """The actin solver's forms (as in fem_cell.fe.actin) on space ``V``."""
    from petsc4py import PETSc

    b, b1, b2 = fem.Function(V), fem.Function(V), fem.Function(V)
    v, du = ufl.TestFunction(V), ufl.TrialFunction(V)
    c = lambda val: fem.Constant(msh, PETSc.ScalarType(val))  # noqa: E731
    ct, a0, a1, a2, k, f, g = (c(x) for x in (1.0, 1.0, -1.0, 0.0, 0.0, 1.0, 1.0))
    F = (ct * (a0 * b + a1 * b1 + a2 * b2) * v + f * b * ufl.inner(ufl.grad(b), ufl.grad(v))
         - k * b.dx(0) * v + g * b * v) * ufl.dx
    J = ufl.derivative(F, b, du)
    return {"F": F, "J": J, "M": b * ufl.dx, "A": c(1.0) * ufl.dx(domain=msh), "ds": v * ufl.ds}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--meshes", type=int, default=40)
    ap.add_argument("--size", type=float, default=0.05)
    ap.add_argument("--degree", type=int, default=1)
    ap.add_argument("--before", help="git revision whose adapter is timed too (0.5.2 only)")
    args = ap.parse_args()
    import dolfinx

    before = _load_before(args.before) if args.before else None
    meshes = [mesh_polygon(circle(0.5 + 0.002 * i), args.size).mesh for i in range(args.meshes)]
    jit = compat.jit_options()
    old_api = compat.DOLFINX_VERSION == (0, 5)

    def public_space(msh):
        if old_api:
            return fem.FunctionSpace(msh, ("Lagrange", args.degree))
        return fem.functionspace(msh, ("Lagrange", args.degree))

    def public_form(uf):
        return fem.form(uf, jit_params=jit) if old_api else fem.form(uf, jit_options=jit)

    routes = {
        "adapter": (lambda m: compat.function_space(m, "Lagrange", args.degree), compat.form),
        "fem.form": (public_space, public_form),
        "signature": (lambda m: compat.function_space(m, "Lagrange", args.degree), lambda uf: uf.signature()),
    }
    names: dict[int, str] = {}  # the adapter before took a caller-chosen name per expression
    if before is not None:
        routes["before"] = (lambda m: before.function_space(m, "Lagrange", args.degree),
                            lambda uf: before.form(uf, names[id(uf)]))

    # warm-up: compile everything once, on the first mesh
    for sp, fm in routes.values():
        V = sp(meshes[0])
        for n, uf in _ufl_forms(V, meshes[0]).items():
            names[id(uf)] = n
            fm(uf)
    space_t = {r: 0.0 for r in routes}
    form_t = {r: 0.0 for r in routes}
    for msh in meshes[1:]:
        for r, (sp, fm) in routes.items():
            t0 = time.perf_counter()
            V = sp(msh)
            t1 = time.perf_counter()
            forms = _ufl_forms(V, msh)
            for n, uf in forms.items():
                names[id(uf)] = n
            t2 = time.perf_counter()
            for uf in forms.values():
                fm(uf)
            t3 = time.perf_counter()
            space_t[r] += t1 - t0
            form_t[r] += t3 - t2
    n = len(meshes) - 1
    cells = meshes[0].topology.index_map(2).size_local
    print(f"DOLFINx {dolfinx.__version__}, Python {sys.version.split()[0]}: {n} meshes of about {cells} cells, "
          f"P{args.degree}; ms per mesh (5 forms + 1 space), routes interleaved")
    print("| route | space | 5 forms | total |")
    print("|---|---|---|---|")
    for r in routes:
        s, f = 1e3 * space_t[r] / n, 1e3 * form_t[r] / n
        print(f"| {r} | {s:.2f} | {f:.2f} | {s + f:.2f} |")


if __name__ == "__main__":
    main()
