"""Work-precision chart: error against wall time for the FE and FD families, measured in one run.

The families of the convergence study (FD at several grids, FE P1 and P2 at
several mesh sizes) plus FE runs at other CFL numbers (the time step at a
fixed mesh), all on the same scene, end time and machine, in one process.
The error of a run is the largest relative error of area, perimeter and
centroid xc at T against the Richardson-extrapolated reference of the
convergence study. The per-stage time split of the FE runs is drawn beside
the chart.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..scene import Scene
from .common import Case, markdown_table, run_case, write_rows_csv
from .convergence import Family, _fe_available, families, reference_values, run_families, study_scene

__all__ = ["work_precision", "run_error"]

#: Quantities whose relative errors make the error of a run.
ERROR_QUANTITIES = ("area", "perimeter", "xc")


def run_error(case: Case, ref: dict[str, float]) -> float:
    """Largest relative error of area, perimeter and xc against ``ref`` (xc relative to the distance moved)."""
    if case.status != "ok":
        return math.nan
    errs = []
    for q in ERROR_QUANTITIES:
        scale = abs(ref[q]) if q != "xc" else max(abs(ref["xc"] - case.values.get("xc0", 0.0)), 1e-12)
        errs.append(abs(case.values[q] - ref[q]) / scale)
    return float(max(errs))


def work_precision(scene: Scene, out_dir: str | Path, quick: bool = False) -> dict[str, Any]:
    """Run all families once, chart error against wall time; write CSV, PNG and markdown.

    Returns
    -------
    dict
        ``rows`` (one per run: family, settings, wall time, error) and the
        one-sentence ``verdict`` written under the chart.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sized, why = study_scene(scene, quick)
    fe = _fe_available()
    fams = families(quick, fe)
    results = run_families(sized, out, fams)
    ref_name, ref, _, _ = reference_values(results)
    if fe:  # the time step at fixed mesh: CFL numbers around the default
        h = fams[1].hs[-2]
        extra = [Family(f"FE P1 cfl {c:g}", "fe", [h], {"method.fe.degree": 1, "method.fe.cfl": c})
                 for c in ((0.25, 1.0) if not quick else (1.0,))]
        for fam in extra:
            results.update(run_families(sized, out, [fam]))
        fams += extra

    x0 = float(sized.polygon[:, 0].mean())
    rows = []
    for fam in fams:
        for h, c in zip(fam.hs, results[fam.name]):
            c.values["xc0"] = x0
            row = {"family": fam.name, "h": h, "dt": c.dt, "steps": c.steps, "wall_s": c.wall_s,
                   "error": run_error(c, ref), "status": c.status}
            row.update({f"time_{k}": v for k, v in c.stage_times.items()})
            rows.append(row)
    write_rows_csv(out / "work_precision.csv", rows)
    verdict = _verdict(rows)
    _plot(out / "work_precision.png", rows, fams, ref_name, verdict)
    md = [f"# Work-precision: {scene.source}\n\nSizing: {why}.\n\n",
          f"Error of a run: the largest relative error of {', '.join(ERROR_QUANTITIES)} at T against the "
          f"Richardson-extrapolated {ref_name} reference (xc relative to the distance moved). "
          "Wall times measured in one process on this machine.\n\n",
          markdown_table(rows, ["family", "h", "dt", "steps", "wall_s", "error", "status"]),
          f"\n![work-precision](work_precision.png)\n\n{verdict}\n"]
    (out / "work_precision.md").write_text("".join(md))
    return {"rows": rows, "verdict": verdict, "reference_family": ref_name, "sizing": why}


def _verdict(rows: list[dict]) -> str:
    """One sentence: which family reaches each error level cheapest."""
    ok = [r for r in rows if r["status"] == "ok" and np.isfinite(r["error"]) and r["error"] > 0]
    fd = [r for r in ok if r["family"] == "FD"]
    fe = [r for r in ok if r["family"].startswith("FE")]
    if not fd or not fe:
        return "Only one method ran; no comparison."
    best_fd = min(fd, key=lambda r: r["error"])
    # cheapest FE run at least as accurate as the most accurate FD run
    better = [r for r in fe if r["error"] <= best_fd["error"]]
    if better:
        r = min(better, key=lambda r: r["wall_s"])
        return (f"At the accuracy of the finest FD run (error {best_fd['error']:.2g}, {best_fd['wall_s']:.1f} s), "
                f"{r['family']} at h = {r['h']:.3g} is as accurate in {r['wall_s']:.1f} s, "
                f"{best_fd['wall_s'] / r['wall_s']:.1f}x faster.")
    r = min(fe, key=lambda r: r["error"])
    return (f"No FE run reached the finest FD run's error {best_fd['error']:.2g} ({best_fd['wall_s']:.1f} s); "
            f"the most accurate FE run ({r['family']}, h = {r['h']:.3g}) has error {r['error']:.2g} in "
            f"{r['wall_s']:.1f} s.")


def _plot(path: Path, rows: list[dict], fams: list[Family], ref_name: str, verdict: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 4.8), constrained_layout=True,
                                 gridspec_kw={"width_ratios": [1.4, 1]})
    for fam in fams:
        fr = [r for r in rows if r["family"] == fam.name and r["status"] == "ok" and r["error"] > 0]
        if fr:
            ax.loglog([r["wall_s"] for r in fr], [r["error"] for r in fr], "o-" if len(fr) > 1 else "s",
                      label=fam.name)
            for r in fr:
                ax.annotate(f"h={r['h']:.3g}", (r["wall_s"], r["error"]), fontsize=6, alpha=0.7)
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("max relative error (area, perimeter, xc)")
    ax.set_title(f"work-precision (reference: extrapolated {ref_name})")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    fe_rows = [r for r in rows if r["family"].startswith("FE") and r["status"] == "ok"]
    stages = sorted({k for r in fe_rows for k in r if k.startswith("time_")})
    if fe_rows and stages:
        labels = [f"{r['family']}\nh={r['h']:.3g}" for r in fe_rows]
        times = np.array([[r.get(k, 0.0) or 0.0 for k in stages] for r in fe_rows])
        share = times / np.maximum(times.sum(axis=1, keepdims=True), 1e-300)
        bottom = np.zeros(len(fe_rows))
        for j, k in enumerate(stages):
            bx.bar(range(len(fe_rows)), share[:, j], bottom=bottom, label=k[5:])
            bottom += share[:, j]
        bx.set_xticks(range(len(fe_rows)), labels, fontsize=6, rotation=60)
        bx.set_ylabel("share of the FE run time")
        bx.set_title("FE time split by stage")
        bx.legend(fontsize=7)
    else:
        bx.axis("off")
    fig.text(0.01, -0.02, verdict, fontsize=9, wrap=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
