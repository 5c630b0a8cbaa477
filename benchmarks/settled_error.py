"""Settled-state error of FE runs against the traveling domain's fixed point, one row per setting.

The runs of ``fem-cell study work-precision`` (the scene's circle in the 3 x 3 window that follows it, to
T = 1.5, settled over t in [1, 1.5]) for settings given on the command line, each a comma-separated list of
scene overrides; the reference is the study's fixed point (recomputed, a few seconds). With ``--grad-psi``
it prints instead the mean ``|grad psi|`` (central differences) at the grid nodes within 2 h of the zero
contour after each step of two reinitialisation cycles of the first setting.

Run::

    .venv/bin/python benchmarks/settled_error.py --out /tmp/settled "" "method.fe.reinit_every=20" \\
        "grid.h=1/45,method.fe.mesh_size=0.05,method.fe.reinit_area=contour"
    .venv/bin/python benchmarks/settled_error.py --grad-psi ""
    .venv/bin/python benchmarks/settled_error.py --band 8 ""     # the defaults with an 8-cell band
    .venv/bin/python benchmarks/settled_error.py --sensitivity model.C2=1.001   # the fixed point's response

``--flux-free`` runs the same settings without the flux term and measures them against the exact
translating circle, a check of the level set and the coupling that involves no b and no fixed point.
``--sensitivity KEY=VALUE`` prints instead how the fixed point itself (the reference) moves when one model
key changes: what an error of that size in a term of V_n does to the settled state.
"""

from __future__ import annotations

import argparse
import importlib
import tempfile
from fractions import Fraction
from pathlib import Path

import numpy as np

import fem_cell  # noqa: F401  (runtime settings first)
from fem_cell.scene import load_scene, parse_override
from fem_cell.studies.common import run_case, warm_up

wp = importlib.import_module("fem_cell.studies.work_precision")


def _settings(spec: str) -> dict:
    """``"key=value,key=value"`` -> scene overrides (``grid.h=1/45`` as a fraction)."""
    out: dict = {"method.name": "fe"}
    for item in filter(None, (s.strip() for s in spec.split(","))):
        key, _, value = item.partition("=")
        out[key] = float(Fraction(value)) if "/" in value else parse_override(f"{key}={value}")[1]
    return out


def flux_free_reference(base) -> dict[str, float]:
    """The flux-free circle's settled state: the radius R* with ``A(2 pi R*) = C2 / R*`` (stable: ``dR/dt``
    falls with R there), translating at ``B(2 pi R*)``."""
    import math

    from scipy.optimize import brentq

    from fem_cell.model import protrusion_coefficients

    p = base.params
    R = brentq(lambda r: protrusion_coefficients(p, 2 * math.pi * r)[0] - p.C2 / r, 0.05, 5.0, xtol=1e-14)
    return {"area": math.pi * R**2, "perimeter": 2 * math.pi * R,
            "speed": protrusion_coefficients(p, 2 * math.pi * R)[1]}


def settled_rows(specs: list[str], out: Path, flux_free: bool = False) -> str:
    """The markdown table of the runs of ``specs`` (``flux_free``: without the flux term, against the exact
    translating circle)."""
    base = wp.settled_scene(load_scene("demos/scenes/circle.toml", []))
    if flux_free:
        base = base.with_changes(**{"model.terms": ["protrusion", "curvature"]})
        ref = flux_free_reference(base)
    else:
        ref = wp._traveling_reference(base, out, quick=False)
    warm_up(base, out / "warm-up", [_settings(spec) for spec in specs])  # no compilation in the timed runs
    lines = ["| settings | steps | CPU s | area | perimeter | speed | max |", "|---|---|---|---|---|---|---|"]
    for i, spec in enumerate(specs):
        case = run_case(base, out, f"run{i}", _settings(spec))
        if case.status != "ok":
            lines.append(f"| {spec or '(defaults)'} | - | - | {case.status} | | | |")
            continue
        st = wp.settled_state(out / f"run{i}" / "diagnostics.csv", "fe", wp.SETTLED_FROM)
        err = {q: st[q] / ref[q] - 1.0 for q in wp.SETTLED_QUANTITIES}
        lines.append(f"| {spec or '(defaults)'} | {case.steps} | {case.cpu_s:.1f} | "
                     + " | ".join(f"{100 * err[q]:+.3f} %" for q in wp.SETTLED_QUANTITIES)
                     + f" | {100 * max(abs(v) for v in err.values()):.3f} % |")
        print(lines[-1], flush=True)
    return "\n".join(lines)


def sensitivity(override: str, out: Path) -> str:
    """The fixed point with one scene override, relative to the study's reference."""
    base = wp.settled_scene(load_scene("demos/scenes/circle.toml", []))
    ref = wp._traveling_reference(base, out / "reference", quick=False)
    key, value = parse_override(override)
    moved = wp._traveling_reference(base.with_changes(**{key: value}), out / "changed", quick=False)
    return (f"| fixed point with {override} | " + " | ".join(f"{100 * (moved[q] / ref[q] - 1):+.4f} %"
                                                          for q in wp.SETTLED_QUANTITIES) + " |")


def set_band(cells: float) -> None:
    """Run with the band ``|psi| < cells h`` instead of the code's (the module constant, where it is read)."""
    from fem_cell.fe import motion, stepper

    motion.REINIT_BAND = stepper.REINIT_BAND = float(cells)


def grad_psi_cycle(spec: str) -> str:
    """Mean ``|grad psi|`` near the contour after each step of two reinitialisation cycles (after two
    cycles of warm-up)."""
    from fem_cell.fe import make_stepper

    sc = wp.settled_scene(load_scene("demos/scenes/circle.toml", [])).with_changes(**_settings(spec))
    st = make_stepper(sc)
    dt = st.suggested_dt()
    J = st.opts.reinit_every
    rows = []
    for n in range(1, 4 * J + 1):
        st.advance(dt)
        if n > 2 * J:
            g = np.hypot(*np.gradient(st.psi, st.h))
            near = np.abs(st.psi) < 2.0 * st.h
            rows.append(f"| {n} | {'yes' if n % J == 0 else ''} | {g[near].mean():.4f} |")
    return "| step | reinitialised | mean abs(grad psi) within 2 h |\n|---|---|---|\n" + "\n".join(rows)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("specs", nargs="*", help='comma-separated scene overrides per run ("" = the defaults)')
    ap.add_argument("--out", type=Path, default=None, help="run folder (default: a temporary one)")
    ap.add_argument("--grad-psi", action="store_true", help="|grad psi| over two reinitialisation cycles")
    ap.add_argument("--band", type=float, default=None,
                    help="the level set's band half-width in cells for every run (fem_cell.fe.motion.REINIT_BAND, "
                         "a constant of the method, not a scene key; default: the code's)")
    ap.add_argument("--flux-free", action="store_true",
                    help="the runs without the flux term, against the exact translating circle (no b, no fixed point)")
    ap.add_argument("--sensitivity", metavar="KEY=VALUE", default=None,
                    help="how the fixed point moves with one model key changed (no runs)")
    args = ap.parse_args(argv)
    if args.sensitivity is not None:
        with tempfile.TemporaryDirectory() as tmp:
            print(sensitivity(args.sensitivity, Path(tmp)))
        return
    if not args.specs:
        ap.error('give at least one setting ("" for the defaults), or --sensitivity KEY=VALUE')
    if args.band is not None:
        if not args.band >= 6:
            ap.error(f"--band must be at least 6 cells (the WENO5 stencils and the extension's dilation), "
                     f"got {args.band}")
        set_band(args.band)
    if args.grad_psi:
        print(grad_psi_cycle(args.specs[0]))
        return
    if args.out is None:
        with tempfile.TemporaryDirectory() as tmp:
            print(settled_rows(args.specs, Path(tmp), args.flux_free))
    else:
        args.out.mkdir(parents=True, exist_ok=True)
        print(settled_rows(args.specs, args.out, args.flux_free))


if __name__ == "__main__":
    main()
