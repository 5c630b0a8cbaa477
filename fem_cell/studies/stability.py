"""Stability map: where each method fails, on a grid of (h, dt), against the theoretical limits.

Every run is classified automatically:

* **blown up**: the run stopped with a :class:`~fem_cell.errors.SolverFailure`
  (non-finite values, b above b0 which the maximum principle forbids, Newton
  not converging after its retries);
* **inaccurate**: it finished, but its area at T differs from the run with the
  smallest dt at the same h by more than :data:`INACCURATE` (relative);
* **stable** otherwise.

Limits drawn: FD diffusion h^2/(4 b0) (FTCS on b, the paper's bound), the
explicit curvature bound h^2/(4 C2) and the advective CFL h/max|V|. The FD
runs are short (a few hundred steps at the limit is enough for an unstable
mode to grow from round-off to blow-up); the FE runs go to T = 0.2 in a window that follows the cell.
:func:`markdown` writes ``stability.md`` from the rows.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..scene import Scene
from .common import markdown_table, run_case, window_extent, write_rows_csv
from .convergence import _fe_available, study_scene

__all__ = ["stability", "classify", "markdown", "INACCURATE"]

#: Relative area difference from the smallest-dt run above which a run counts as inaccurate.
INACCURATE = 0.02
#: Steps of the FD limit h^2/(4 b0) that an FD run lasts: enough for an unstable mode to grow
#: from round-off (amplification > 1.1 per step at 1.1x the limit) to the blow-up test.
FD_STEPS_AT_LIMIT = 600
#: FE runs: end time (40 steps of the CFL step at h = 1/20, 2560 of the smallest dt at h = 1/40) and mesh size
#: (the grid h is what the curvature limit is about; the b mesh is kept at the default size).
FE_T, FE_T_QUICK, FE_MESH = 0.2, 0.05, 0.05
#: Rough bound of |V_n| used for the CFL line (front speed 2 beta/s0^2 + curvature of a cell of radius ~0.5).
V_BOUND = 6.0


def classify(status: str, area: float, area_ref: float) -> str:
    """``"blown up"``, ``"inaccurate"`` or ``"stable"`` (see the module docstring)."""
    if status != "ok" or not math.isfinite(area):
        return "blown up"
    if abs(area - area_ref) > INACCURATE * abs(area_ref):
        return "inaccurate"
    return "stable"


def _grid(quick: bool, fe: bool) -> list[dict[str, Any]]:
    """The (method, h, dt factor) cases: FD around h^2/(4 b0); FE around the CFL, explicit and semi-implicit."""
    fd_h = [1 / 10, 1 / 20] if quick else [1 / 15, 1 / 30]
    fd_f = [0.8, 1.0, 1.33] if quick else [0.5, 0.8, 0.95, 1.05, 1.33, 2.0]
    cases = [{"method": "fd", "h": h, "factor": f, "variant": "FTCS"} for h in fd_h for f in fd_f]
    if fe:
        fe_h = [1 / 10] if quick else [1 / 20, 1 / 40]
        fe_f = [0.5, 8.0] if quick else [0.5, 2.0, 8.0, 32.0, 128.0]
        for variant in ("semi-implicit", "explicit"):
            cases += [{"method": "fe", "h": h, "factor": f, "variant": variant} for h in fe_h for f in fe_f]
    return cases


def stability(scene: Scene, out_dir: str | Path, quick: bool = False) -> dict[str, Any]:
    """Run the (h, dt) grid for FD and FE, classify every run, plot it over the limits.

    For FD the dt factor multiplies the diffusion limit h^2/(4 b0); for FE it
    multiplies the explicit curvature limit h^2/(4 C2) (so factor 1 with
    explicit curvature sits on its bound, and the semi-implicit runs show how
    far past it the step can go).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sized, why = study_scene(scene, quick)
    b0, C2 = sized.params.b0, sized.params.C2
    rows = []
    for c in _grid(quick, _fe_available()):
        h = c["h"]
        if c["method"] == "fd":
            limit = h**2 / (4 * b0 * sized.params.diffusion_factor)
            dt = c["factor"] * limit
            T = FD_STEPS_AT_LIMIT * limit
            settings = {"method.name": "fd", "grid.h": h, "time.dt": dt, "time.T": T}
        else:
            limit = h**2 / (4 * C2)
            dt = c["factor"] * limit
            T = FE_T_QUICK if quick else FE_T
            # a window following the cell, so the run can last long enough for an unstable mode to grow
            settings = {"method.name": "fe", "grid.h": h, "method.fe.mesh_size": FE_MESH, "time.dt": min(dt, T),
                        "time.T": T, "method.fe.curvature": c["variant"], "grid.follow": True,
                        "grid.extent": window_extent(sized.with_changes(**{"grid.h": h}), 1.5),
                        "output.every": T / 4}
        label = f"{c['method']}_{c['variant']}_h{1 / h:.0f}_f{c['factor']:g}"
        case = run_case(sized, out / "runs", label, settings)
        rows.append({**c, "dt": settings["time.dt"], "dt_eff": T / case.steps if case.steps else math.nan,
                     "T": T, "limit": limit, "status": case.status,
                     "area": case.values.get("area", math.nan), "wall_s": case.wall_s, "message": case.message})
    # reference per (method, variant, h): the smallest-dt run that finished
    for r in rows:
        same = [s for s in rows if (s["method"], s["variant"], s["h"]) == (r["method"], r["variant"], r["h"])
                and s["status"] == "ok"]
        ref = min(same, key=lambda s: s["dt"])["area"] if same else math.nan
        r["area_ref"] = ref
        r["class"] = classify(r["status"], r["area"], ref)
    write_rows_csv(out / "stability.csv", rows)
    _plot(out / "stability.png", rows, b0, C2)
    extent = ", ".join(f"{v:g}" for v in sized.extent)
    sizing = (f"FD runs on the study scene's grid extent [{extent}] (from the initial shape, the front speed bound "
              f"2 beta/s0^2 times its T = {sized.T:g}, and a 0.25 margin), each for {FD_STEPS_AT_LIMIT} steps of "
              f"h^2/(4 b0); FE runs to T = {FE_T_QUICK if quick else FE_T:g} in a 3 x 3 window that follows the "
              f"cell (grid.follow), mesh size {FE_MESH:g}")
    (out / "stability.md").write_text(markdown(rows, scene.source, sizing))
    return {"rows": rows, "sizing": why}


def markdown(rows: list[dict[str, Any]], source: Any, sizing: str) -> str:
    """The study's ``stability.md``: how the runs were sized, the classification, the table of ``rows``."""
    return "".join([
        f"# Stability map: {source}\n\nSizing: {sizing}.\n\nClassification: 'blown up' = the run stopped "
        f"(SolverFailure); 'inaccurate' = area at T off by more than {INACCURATE:.0%} from the smallest-dt run at "
        "the same h; else 'stable'.\n\n",
        "dt is the step asked for (time.dt); dt_eff = T/steps is the step taken: the FE stepper halves a step "
        "that would break the level set's CFL or fail Newton, so an FE run never blows up from a too-large "
        "request, it takes more steps.\n\n",
        markdown_table(rows, ["method", "variant", "h", "factor", "dt", "dt_eff", "limit", "class", "area",
                              "wall_s"]),
        "\n![stability](stability.png)\n"])


def _plot(path: Path, rows: list[dict], b0: float, C2: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 6), constrained_layout=True)
    colour = {"stable": "tab:green", "inaccurate": "tab:orange", "blown up": "tab:red"}
    marker = {"FTCS": "o", "semi-implicit": "s", "explicit": "^"}
    seen = set()
    for r in rows:
        m, col = marker[r["variant"]], colour[r["class"]]
        face = col if r["method"] == "fd" else "none"
        off = {"FTCS": 1.0, "semi-implicit": 1.06, "explicit": 0.94}[r["variant"]]
        key = (r["class"], r["method"], r["variant"])
        ax.scatter(r["h"] * off, r["dt"], marker=m, s=60, facecolors=face, edgecolors=col,
                   label=f"{r['method'].upper()} {r['variant']}: {r['class']}" if key not in seen else None)
        seen.add(key)
        if r["method"] == "fe" and math.isfinite(r.get("dt_eff", math.nan)) and r["dt_eff"] < 0.99 * r["dt"]:
            # the FE stepper took smaller steps than asked (CFL halving): draw where it actually ran
            ax.plot([r["h"] * off] * 2, [r["dt"], r["dt_eff"]], color=col, lw=0.6, alpha=0.6)
            ax.scatter(r["h"] * off, r["dt_eff"], marker=".", s=25, color=col)
    h = np.geomspace(min(r["h"] for r in rows) / 1.3, max(r["h"] for r in rows) * 1.3, 50)
    ax.loglog(h, h**2 / (4 * b0), "k-", label="h^2/(4 b0): FTCS diffusion limit")
    ax.loglog(h, h**2 / (4 * C2), "k--", label="h^2/(4 C2): explicit curvature limit")
    ax.loglog(h, h / V_BOUND, "k:", label=f"h/{V_BOUND:g}: advective CFL (|V| <= {V_BOUND:g})")
    ax.set_xlabel("grid spacing h (scaled)")
    ax.set_ylabel("time step dt (scaled)")
    ax.set_title("stability map (colour: outcome; dots: the FE step actually taken)")
    ax.legend(fontsize=7, loc="upper left")
    fig.savefig(path, dpi=110)
    plt.close(fig)
