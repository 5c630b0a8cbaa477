"""Work-precision chart: error against wall time for the FE and FD families, measured in one run.

Default reference: the traveling domain. Every long run settles onto it, and
it is computed by a solver that shares no time stepping with either method:
the fixed point of the map ``T`` of section 4 (:func:`fem_cell.traveling.run_traveling`,
``mode="fixed-point"``), on curved P2 meshes where its integrated quantities
converge at order 4 (``docs/traveling.md``: mesh 0.04 is within 1e-8 of the
mesh limit). Each run starts from the scene's shape, runs in a 3 x 3 window
that follows the cell to ``T = 1.5``, and its *settled state* is measured over
``t`` in ``[1, 1.5]``: the mean area, the mean perimeter and the speed (the
least-squares slope of the centroid ``x``). The error of a run is the largest
of the three relative errors against the traveling domain's area, perimeter
and speed ``k``.

Families: FE P1 with first- and second-order coupling in time on a CFL
ladder (remeshed every step), FE P1 second order on an h ladder (remeshed every step, and with the
moving mesh of the default; with the plain P1 transfer of b), the paper's level
set and the contour-area reinitialisation under the FE step, FE P2 curved, and the FD
reference at h = 1/15, 1/30, 1/45. All run in one process, one after the
other, so their wall times compare.

``reference="extrapolated"`` keeps the earlier chart: the error of the state
at a short end time against the Richardson extrapolation of the FE P2 family
of the convergence study.
"""
from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np
from scipy.integrate import trapezoid  # numpy 2 dropped np.trapz

from ..errors import SceneError
from ..scene import Scene
from .common import ACCURATE_COLUMNS, Case, markdown_table, run_case, warm_up, window_extent, write_rows_csv
from .convergence import Family, _fe_available, families, reference_values, run_families, study_scene

__all__ = ["work_precision", "run_error", "settled_state", "settled_scene", "settled_families", "REFERENCES"]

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


def work_precision(scene: Scene, out_dir: str | Path, quick: bool = False,
                   reference: str = "traveling") -> dict[str, Any]:
    """Run all families once, chart error against wall time; write CSV, PNG and markdown.

    Parameters
    ----------
    scene : Scene
        Model, shape and method settings (the families override grid, mesh and time step).
    out_dir : path
    quick : bool
        A small version for the tests (coarse levels, a short settling window).
    reference : {"traveling", "extrapolated"}
        What a run's error is measured against: the traveling domain's fixed
        point (default; the settled state of each run), or the Richardson
        extrapolation of the FE P2 family (the state at a short end time).

    Returns
    -------
    dict
        ``rows`` (one per run: family, settings, wall time, error) and the
        one-sentence ``verdict`` written under the chart.
    """
    if reference not in REFERENCES:
        raise SceneError(f"fem-cell study work-precision: --reference {reference!r} is not one of "
                         f"{', '.join(REFERENCES)}")
    if reference == "traveling":
        return _work_precision_traveling(scene, Path(out_dir), quick)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sized, why = study_scene(scene, quick)
    fe = _fe_available()
    fams = families(quick, fe)
    warm_up(sized, out / "warm-up", [fam.settings(fam.hs[0]) for fam in fams])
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


# --- the settled state against the traveling domain ---------------------------------------------------------

#: What a run's error can be measured against (``fem-cell study work-precision --reference``).
REFERENCES = ("traveling", "extrapolated")
#: End time, and the start of the window over which the settled state is averaged: by t = 1 area,
#: perimeter and speed of the seed shapes are flat to the FE error (``docs/studies/long-time``).
SETTLED_T, SETTLED_FROM = 1.5, 1.0
QUICK_T, QUICK_FROM = 0.6, 0.4
#: Half-width of the window that follows the cell (the settled cell reaches ~0.5 from its centroid).
WINDOW_HALF = 1.5
#: The scene key that selects the FE coupling in time, and its two schemes.
COUPLING_KEY = "method.fe.coupling"
#: The traveling-domain reference: fixed point of T on curved P2 meshes (order 4 in the mesh size;
#: at 0.04 within 1e-8 of the mesh limit, docs/traveling.md).
REFERENCE_SETTINGS = {"degree": 2, "curved": True, "mesh_size": 0.04}
SETTLED_QUANTITIES = ("area", "perimeter", "speed")
#: The cost the settled-state chart compares: CPU seconds of the run (its wall time on an idle core, and
#: nearly independent of what else a shared machine runs; both are in the table).
COST = "cpu_s"


def settled_families(quick: bool = False) -> list[tuple[str, str, float, dict[str, Any]]]:
    """The runs of the chart: ``(family, method, h, scene overrides)``, in the order they are run.

    FE mesh size 1.5 h (0.05 at the paper's h = 1/30); ``cfl`` is the FE
    step's advective CFL number; FD runs at its stability-bound step.
    """
    def fe(coupling: str, h: float, cfl: float, degree: int = 1, mesh_motion: str = "remesh",
           **level_set: str) -> dict[str, Any]:
        return {"method.name": "fe", "grid.h": h, "method.fe.mesh_size": 1.5 * h, "method.fe.cfl": cfl,
                "method.fe.degree": degree, "method.fe.curved": degree == 2, COUPLING_KEY: coupling,
                "method.fe.mesh_motion": mesh_motion, **{f"method.fe.{k}": v for k, v in level_set.items()}}

    if quick:
        return [("FE P1 first order", "fe", 0.1, fe("first", 0.1, 0.5)),
                ("FE P1 second order", "fe", 0.1, fe("second", 0.1, 0.5)),
                ("FD", "fd", 0.1, {"method.name": "fd", "grid.h": 0.1})]
    rows = []
    for coupling in ("first", "second"):
        for cfl in (0.5, 0.25, 0.125):
            rows.append((f"FE P1 {coupling} order, h = 1/30", "fe", 1 / 30, fe(coupling, 1 / 30, cfl)))
    for h in (1 / 10, 1 / 15, 1 / 20, 1 / 40):
        rows.append(("FE P1 second order, cfl 0.5", "fe", h, fe("second", h, 0.5)))
    # the default: the mesh's nodes moved with the boundary instead of a new mesh every step
    for h in (1 / 10, 1 / 15, 1 / 20, 1 / 30, 1 / 40):
        rows.append(("FE P1 second order, cfl 0.5, moving mesh (ale)", "fe", h,
                     fe("second", h, 0.5, mesh_motion="ale")))
    # the default at larger steps: what the time error costs in accuracy against what the steps save
    for h in (1 / 20, 1 / 30, 1 / 40, 1 / 60):
        rows.append(("FE P1 second order, cfl 0.75, moving mesh (ale)", "fe", h,
                     fe("second", h, 0.75, mesh_motion="ale")))
    rows.append(("FE P1 second order, cfl 1, moving mesh (ale)", "fe", 1 / 30, fe("second", 1 / 30, 1.0,
                                                                                  mesh_motion="ale")))
    # the default at half its step: where the spatial error is left alone
    for h in (1 / 20, 1 / 30, 1 / 40):
        rows.append(("FE P1 second order, cfl 0.25, moving mesh (ale)", "fe", h,
                     fe("second", h, 0.25, mesh_motion="ale")))
    # the default with the level set's second-order pieces: the speed read linearly along the boundary,
    # three-point curvature differences, the reinitialisation that keeps the sub-cell area
    rows.append(("FE P1 second order, ale, linear extension + 3-point curvature + subcell area", "fe", 1 / 30,
                 fe("second", 1 / 30, 0.5, mesh_motion="ale", extension="linear", curvature_order=2,
                    reinit_area="subcell")))
    # b moved to each new mesh by plain P1 evaluation instead of the gradient-recovered one
    rows.append(("FE P1 second order, plain P1 transfer", "fe", 1 / 30,
                 fe("second", 1 / 30, 0.5, transfer="interpolate")))
    # the level set of the paper (ENO2 transport, linear contour roots) under the same FE step
    rows.append(("FE P1 second order, ENO2 + linear contour", "fe", 1 / 30,
                 fe("second", 1 / 30, 0.5, transport="eno2", contour="linear")))
    rows.append(("FE P1 second order, reinit keeps the subcell area", "fe", 1 / 30,
                 fe("second", 1 / 30, 0.5, reinit_area="subcell")))
    for cfl in (0.5, 0.25):
        rows.append(("FE P2 curved second order, h = 1/30", "fe", 1 / 30, fe("second", 1 / 30, cfl, degree=2)))
    for h in (1 / 15, 1 / 30, 1 / 45):
        rows.append(("FD", "fd", h, {"method.name": "fd", "grid.h": h}))
    return rows


def settled_state(csv_path: str | Path, method: str, t_from: float) -> dict[str, float]:
    """Mean area and perimeter and the speed of a run over ``t >= t_from``.

    The means are time averages (trapezoidal in t, so unequal steps weigh by
    their length); the speed is the least-squares slope of the centroid's x
    against t over the same window. Columns: each method's accurate geometry
    (:data:`fem_cell.studies.common.ACCURATE_COLUMNS`).
    """
    from ..io import read_diagnostics

    d = read_diagnostics(Path(csv_path))
    cols = ACCURATE_COLUMNS[method]
    t = np.asarray(d["t"], float)
    late = t >= t_from - 1e-12
    if late.sum() < 3:
        raise ValueError(f"{csv_path}: fewer than 3 diagnostics rows after t = {t_from:g}")
    tl = t[late]
    span = tl[-1] - tl[0]
    out = {"t_from": float(tl[0]), "t_to": float(tl[-1])}
    for q in ("area", "perimeter"):
        out[q] = float(trapezoid(np.asarray(d[cols[q]], float)[late], tl) / span)
    out["speed"] = float(np.polyfit(tl, np.asarray(d[cols["xc"]], float)[late], 1)[0])
    return out


def _traveling_reference(scene: Scene, out: Path, quick: bool) -> dict[str, float]:
    from ..traveling import run_traveling

    opts = dict(REFERENCE_SETTINGS)
    res = run_traveling(scene.with_changes(**{"output.fields": False, "output.plots": False}), mode="fixed-point",
                        out_dir=out / "traveling", progress=False, quick=quick, **opts)
    if not res.converged:
        raise RuntimeError("the traveling-domain fixed point did not converge; no reference for the chart")
    return {"area": float(res.area), "perimeter": float(res.perimeter), "speed": float(res.k), "s0": float(res.s0)}


def settled_scene(scene: Scene, quick: bool = False) -> Scene:
    """The scene of the settled-state runs: its shape in the window that follows it, to ``SETTLED_T``
    (``QUICK_T``), one output at the end."""
    T = QUICK_T if quick else SETTLED_T
    window = window_extent(scene.with_changes(**{"grid.h": 0.2 if not quick else 0.1}), WINDOW_HALF)
    return scene.with_changes(**{"time.T": T, "grid.extent": window, "grid.follow": True, "output.every": T})


def _work_precision_traveling(scene: Scene, out: Path, quick: bool) -> dict[str, Any]:
    from ..scene import SCHEMA

    sec, _, name = COUPLING_KEY.rpartition(".")
    if name not in SCHEMA.get(sec, {}):
        raise SceneError(f"fem-cell study work-precision: this fem_cell has no {COUPLING_KEY} key")
    out.mkdir(parents=True, exist_ok=True)
    T, t_from = (QUICK_T, QUICK_FROM) if quick else (SETTLED_T, SETTLED_FROM)
    base = settled_scene(scene, quick)
    ref = _traveling_reference(base, out, quick)
    runs = settled_families(quick)
    warm_up(base, out / "warm-up", [settings for _, _, _, settings in runs])
    rows = []
    for family, method, h, settings in runs:
        label = f"{family}_h{1 / h:.0f}_cfl{settings.get('method.fe.cfl', 0):g}".replace(" ", "_").replace(",", "")
        label = label.replace("=", "").replace("/", "-")
        case = run_case(base, out / "runs", label, settings)
        row: dict[str, Any] = {"family": family, "method": method, "h": h,
                               "cfl": settings.get("method.fe.cfl", math.nan), "steps": case.steps, "dt": case.dt,
                               "wall_s": case.wall_s, "cpu_s": case.cpu_s, "status": case.status}
        if case.status == "ok":
            st = settled_state(out / "runs" / label / "diagnostics.csv", method, t_from)
            for q in SETTLED_QUANTITIES:
                row[q] = st[q]
                row[f"err_{q}"] = st[q] / ref[q] - 1.0
            row["error"] = max(abs(row[f"err_{q}"]) for q in SETTLED_QUANTITIES)
        else:
            row["error"] = math.nan
            row["message"] = case.message
        row.update({f"time_{k}": v for k, v in case.stage_times.items()})
        rows.append(row)
        write_rows_csv(out / "work_precision.csv", rows)  # after every run: a stopped study keeps its rows
    verdict = _settled_verdict(rows)
    _settled_plot(out / "work_precision.png", rows, verdict, T, t_from)
    md = [f"# Work-precision against the traveling domain: {scene.source}\n\n",
          f"Reference: the traveling domain's fixed point ({', '.join(f'{k} {v}' for k, v in REFERENCE_SETTINGS.items())}): "
          f"area {ref['area']:.8g}, perimeter {ref['perimeter']:.8g}, speed k {ref['speed']:.8g}.\n\n",
          f"Each run: the scene's shape, a {2 * WINDOW_HALF:g} x {2 * WINDOW_HALF:g} window following the cell, "
          f"T = {T:g}; settled state over t in [{t_from:g}, {T:g}] (time-mean area and perimeter, least-squares "
          "speed of the centroid). Error: the largest relative error of the three. Cost: the CPU seconds of the "
          "run's process (cpu_s; the chart and the verdict), with its wall seconds beside them (wall_s, which "
          "also counts what else the machine ran meanwhile); one run after the other.\n\n",
          _pct_table(rows), f"\n![work-precision](work_precision.png)\n\n{verdict}\n"]
    (out / "work_precision.md").write_text("".join(md))
    return {"rows": rows, "verdict": verdict, "reference": ref, "reference_family": "traveling domain"}


def _pct_table(rows: list[dict]) -> str:
    cols = ["family", "h", "cfl", "steps", "wall_s", "cpu_s", "err_area", "err_perimeter", "err_speed", "error", "status"]
    head = "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n"

    def cell(r: dict, c: str) -> str:
        v = r.get(c, "")
        if c == "h":
            return f"1/{1 / v:.0f}"
        if isinstance(v, float):
            if not math.isfinite(v):
                return "-"
            if c.startswith("err_"):
                return f"{v:+.3%}"
            if c == "error":
                return f"{v:.3%}"
            return f"{v:.4g}"
        return str(v)

    return head + "".join("| " + " | ".join(cell(r, c) for c in cols) + " |\n" for r in rows)


def _settled_verdict(rows: list[dict]) -> str:
    """What the chart says, as measured: FE against FD at equal error, and the targets' levels."""
    ok = [r for r in rows if r["status"] == "ok" and np.isfinite(r["error"])]
    fd = sorted((r for r in ok if r["method"] == "fd"), key=lambda r: r["h"], reverse=True)
    fe = [r for r in ok if r["method"] == "fe"]
    parts = []
    for f in fd:
        better = [r for r in fe if r["error"] <= f["error"]]
        if better:
            r = min(better, key=lambda r: r[COST])
            parts.append(f"FD h = 1/{1 / f['h']:.0f} (error {f['error']:.2%}, {f[COST]:.1f} CPU s) is matched by "
                         f"{r['family']} (h = 1/{1 / r['h']:.0f}, cfl {r['cfl']:g}: {r['error']:.2%} in "
                         f"{r[COST]:.1f} CPU s), {f[COST] / r[COST]:.1f}x cheaper.")
        else:
            parts.append(f"No FE run reached the error of FD h = 1/{1 / f['h']:.0f} ({f['error']:.2%}).")
    for level in (1e-3, 1e-4):
        reach = [r for r in fe if r["error"] <= level]
        if reach:
            r = min(reach, key=lambda r: r[COST])
            parts.append(f"Cheapest FE run within {level:.2%}: {r['family']} (h = 1/{1 / r['h']:.0f}, cfl "
                         f"{r['cfl']:g}), {r[COST]:.1f} CPU s.")
        else:
            parts.append(f"No FE run came within {level:.2%}.")
    return " ".join(parts) if parts else "No run finished."


def _settled_plot(path: Path, rows: list[dict], verdict: str, T: float, t_from: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(15, 8), constrained_layout=True,
                                 gridspec_kw={"width_ratios": [1.3, 1]})
    fams = list(dict.fromkeys(r["family"] for r in rows))
    markers = dict(zip(fams, itertools.cycle("os^vDP*Xph<>")))
    for fam in fams:
        fr = sorted((r for r in rows if r["family"] == fam and r["status"] == "ok" and r["error"] > 0),
                    key=lambda r: r[COST])
        if not fr:
            continue
        ax.loglog([r[COST] for r in fr], [r["error"] for r in fr], marker=markers[fam], ls="-", label=fam)
        for r in fr:
            note = f"1/{1 / r['h']:.0f}" + (f", cfl {r['cfl']:g}" if r["method"] == "fe" else "")
            ax.annotate(note, (r[COST], r["error"]), fontsize=6, alpha=0.75, xytext=(3, 3),
                        textcoords="offset points")
    ax.set_xlabel("CPU time of the run (s)")
    ax.set_ylabel("max relative error (area, perimeter, speed)")
    ax.set_title(f"settled state (t in [{t_from:g}, {T:g}]) against the traveling domain")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2)  # below: off the curves
    ok = [r for r in rows if r["status"] == "ok"]
    y = np.arange(len(ok))
    for j, q in enumerate(SETTLED_QUANTITIES):
        bx.barh(y + (j - 1) * 0.27, [100 * r[f"err_{q}"] for r in ok], height=0.27, label=q)
    bx.axvline(0, color="k", lw=0.6)
    # FD's percent errors beside FE's hundredths: linear within 0.01 %, logarithmic beyond
    bx.set_xscale("symlog", linthresh=0.01)
    bx.set_yticks(y, [r["family"] + ("" if "h = " in r["family"] else f", 1/{1 / r['h']:.0f}")
                      + ("" if r["method"] != "fe" or "cfl" in r["family"] else f", cfl {r['cfl']:g}")
                      for r in ok], fontsize=5.5)
    bx.invert_yaxis()
    bx.set_xlabel("signed relative error (%, symlog: linear within 0.01 %)")
    bx.set_title("error by quantity")
    bx.grid(True, axis="x", which="both", alpha=0.3)
    bx.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.07), ncol=3)
    fig.text(0.01, -0.04, verdict, fontsize=8, wrap=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
