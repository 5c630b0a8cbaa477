"""Convergence study: FE (P1, P2) and FD families refined on the same scene and end time.

For each family the grid spacing h (and, for FE, the mesh size with it; the
time step follows each method's own stable default, so it shrinks with h:
FD as h^2, FE as h by the CFL) is halved level by level. At the end time we
compare area, perimeter, centroid xc and velocity vx, and the boundary
position (mean distance to the finest boundary of the reference family).

Reference: Richardson extrapolation of the three finest levels of the
reference family (FE P2 when it ran, otherwise FE P1, otherwise FD), with
the order observed from those three levels; each family's own extrapolated
value is reported too, so the families can be compared with each other.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..scene import Scene
from .common import QUANTITIES, Case, contour_distance, fit_extent, lsq_rate, markdown_table, richardson, \
    run_case, write_rows_csv

__all__ = ["Family", "families", "run_families", "convergence", "reference_values"]

log = logging.getLogger(__name__)

#: End time of the study (scaled): the boundary moves ~0.2 (several cells), and
#: the finest FD level (h = 1/60, 36000 steps) still takes about a minute.
STUDY_T = 0.1
QUICK_T = 0.01


class Family:
    """One method at a sequence of resolutions."""

    def __init__(self, name: str, method: str, hs: list[float], extra: dict[str, Any] | None = None):
        self.name, self.method, self.hs, self.extra = name, method, hs, dict(extra or {})

    def settings(self, h: float) -> dict[str, Any]:
        s = {"method.name": self.method, "grid.h": h, **self.extra}
        if self.method == "fe":
            s["method.fe.mesh_size"] = h
        return s


def families(quick: bool = False, fe_available: bool = True) -> list[Family]:
    """The study's families and levels (quick: three coarse levels each)."""
    if quick:
        fam = [Family("FD", "fd", [1 / 10, 1 / 20, 1 / 40])]
        if fe_available:
            fam += [Family("FE P1", "fe", [1 / 10, 1 / 20, 1 / 40], {"method.fe.degree": 1})]
        return fam
    fam = [Family("FD", "fd", [1 / 15, 1 / 30, 1 / 60])]
    if fe_available:
        fam += [Family("FE P1", "fe", [1 / 10, 1 / 20, 1 / 40, 1 / 80], {"method.fe.degree": 1}),
                Family("FE P2", "fe", [1 / 10, 1 / 20, 1 / 40, 1 / 80],
                       {"method.fe.degree": 2, "method.fe.curved": True})]
    return fam


def _fe_available() -> bool:
    """Whether the FE families can run (DOLFINx installed); without it a study runs FD only and says so."""
    import importlib.util

    if importlib.util.find_spec("dolfinx") is not None:
        return True
    log.warning("DOLFINx is not installed: the study runs the FD method only")
    return False


def study_scene(scene: Scene, quick: bool) -> tuple[Scene, str]:
    """The scene sized for the study: end time, and a grid just large enough for the path."""
    T = QUICK_T if quick else min(scene.T, STUDY_T)
    # the extent must be a whole number of cells at every level (h = 1/10 ... 1/80, 1/15 ... 1/60):
    # snap it to multiples of 0.2 = lcm(1/10, 1/15), which every level divides
    coarse = scene.with_changes(**{"grid.h": 0.2})
    extent = fit_extent(coarse.with_changes(**{"time.T": T}), T)
    sized = scene.with_changes(**{"time.T": T, "grid.extent": extent, "output.every": T / 10})
    why = (f"end time T = {T:g} ({'quick' if quick else 'study'} size); grid extent {extent} from the initial "
           f"shape, the front speed bound 2 beta/s0^2 times T, and a 0.25 margin")
    return sized, why


def run_families(scene: Scene, out_dir: Path, fams: list[Family]) -> dict[str, list[Case]]:
    """Run every level of every family; returns ``{family name: [Case per level]}``."""
    out: dict[str, list[Case]] = {}
    for fam in fams:
        out[fam.name] = [run_case(scene, out_dir / "runs", f"{fam.name.replace(' ', '_')}_h{1 / h:.0f}",
                                  fam.settings(h)) for h in fam.hs]
    return out


def reference_values(results: dict[str, list[Case]]) -> tuple[str, dict[str, float], dict[str, float], np.ndarray]:
    """Reference family, its Richardson-extrapolated values and orders, and its finest boundary."""
    for name in ("FE P2", "FE P1", "FD"):
        cases = results.get(name)
        if cases and len(cases) >= 3 and all(c.status == "ok" for c in cases):
            ref, order = {}, {}
            for q in QUANTITIES:
                ref[q], order[q] = richardson([c.values[q] for c in cases])
            return name, ref, order, cases[-1].boundary
    raise RuntimeError("no family completed three levels: no reference")


def convergence(scene: Scene, out_dir: str | Path, quick: bool = False) -> dict[str, Any]:
    """Run the convergence study and write ``convergence.csv``, ``convergence.md`` and ``convergence.png``.

    Returns
    -------
    dict
        ``rows`` (one per case with errors), ``orders`` (least-squares
        observed order per family and quantity), ``reference`` and its family.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sized, why = study_scene(scene, quick)
    fams = families(quick, _fe_available())
    results = run_families(sized, out, fams)
    ref_name, ref, ref_order, ref_boundary = reference_values(results)

    rows, orders = [], {}
    for fam in fams:
        cases = results[fam.name]
        for h, c in zip(fam.hs, cases):
            row = {"family": fam.name, "h": h, "status": c.status, "wall_s": c.wall_s, "steps": c.steps, "dt": c.dt}
            is_ref = fam.name == ref_name and c is cases[-1]
            for q in QUANTITIES:
                v = c.values.get(q, math.nan)
                row[q] = v
                # where extrapolation failed the reference IS this run: its error is not measurable
                row[f"err_{q}"] = math.nan if is_ref and not math.isfinite(ref_order[q]) else abs(v - ref[q])
            row["err_boundary"] = (math.nan if is_ref or c.boundary is None
                                   else contour_distance(c.boundary, ref_boundary)[0])
            rows.append(row)
        fam_rows = [r for r in rows if r["family"] == fam.name]
        orders[fam.name] = {q: lsq_rate([r["h"] for r in fam_rows], [r[f"err_{q}"] for r in fam_rows])
                            for q in (*QUANTITIES, "boundary")}
        self_ref = {q: richardson([c.values.get(q, math.nan) for c in cases]) if len(cases) >= 3 else (math.nan,) * 2
                    for q in QUANTITIES}
        orders[fam.name]["self"] = self_ref

    write_rows_csv(out / "convergence.csv", rows)
    _plot(out / "convergence.png", rows, fams, ref_name)
    md = [f"# Convergence study: {scene.source}\n\n", f"Sizing: {why}.\n\n",
          "Quantities: the accurate geometry of each method (FE: the boundary spline the mesh is built on; FD: "
          "sub-cell area, contour length, area centroid; vx from the centroid difference over the last diagnostic "
          "interval); "
          "the FD reference's paper formulas are in each run's diagnostics.csv.\n\n",
          f"Reference: Richardson extrapolation of the three finest {ref_name} levels "
          f"(observed orders there: " + ", ".join(f"{q} {ref_order[q]:.2f}" for q in QUANTITIES) + "; where the "
          "order is nan the differences were not monotone, the reference is the finest run itself and its "
          "error is shown as '-'). Boundary error: mean distance to the finest reference boundary.\n\n",
          "| quantity | reference |\n|---|---|\n" + "".join(f"| {q} | {ref[q]:.8g} |\n" for q in QUANTITIES)]
    for fam in fams:
        fam_rows = [r for r in rows if r["family"] == fam.name]
        md.append(f"\n## {fam.name}\n\n")
        md.append(markdown_table(fam_rows, ["h", "status", "area", "err_area", "perimeter", "err_perimeter", "xc",
                                            "err_xc", "vx", "err_vx", "err_boundary", "wall_s"]))
        o = orders[fam.name]
        md.append("\nObserved order (least squares over the levels, against the reference): "
                  + ", ".join(f"{q} {o[q]:.2f}" for q in (*QUANTITIES, "boundary")) + ".\n")
        md.append("Self-extrapolation of this family: " + ", ".join(
            f"{q} {o['self'][q][0]:.6g} (p = {o['self'][q][1]:.2f})" for q in QUANTITIES) + ".\n\n")
    md.append("\n![convergence](convergence.png)\n")
    (out / "convergence.md").write_text("".join(md))
    return {"rows": rows, "orders": orders, "reference": ref, "reference_family": ref_name, "sizing": why}


def _plot(path: Path, rows: list[dict], fams: list[Family], ref_name: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    qs = (*QUANTITIES, "boundary")
    fig, grid = plt.subplots(2, 3, figsize=(14, 8), constrained_layout=True)
    axes = grid.ravel()
    axes[-1].axis("off")
    all_h = sorted({r["h"] for r in rows})
    for ax, q in zip(axes, qs):
        for fam in fams:
            fr = [r for r in rows if r["family"] == fam.name and r["status"] == "ok" and r[f"err_{q}"] > 0]
            if fr:
                ax.loglog([r["h"] for r in fr], [r[f"err_{q}"] for r in fr], "o-", label=fam.name)
        hs = np.array([1 / 80, 1 / 10])
        ax.loglog(hs, 0.5 * hs, "k:", lw=0.8, label="O(h)")
        ax.loglog(hs, 0.5 * hs**2, "k--", lw=0.8, label="O(h^2)")
        ax.set_xticks(all_h, [f"1/{1 / h:.0f}" for h in all_h], fontsize=7)
        ax.minorticks_off()
        ax.set_xlabel("h (scaled)")
        ax.set_ylabel(f"|error| in {q}" + (" (mean distance)" if q == "boundary" else ""))
        ax.set_title(q)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"errors at T against the Richardson-extrapolated {ref_name} reference")
    fig.savefig(path, dpi=110)
    plt.close(fig)
