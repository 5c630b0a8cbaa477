"""Long-time behaviour: the four seed shapes settle onto one traveling domain.

Each shape is run long enough to settle (area, perimeter and vx flat), in a
3 x 3 window that follows it (FE and FD alike), and the three curves of all four shapes are drawn in
one figure, with the traveling-domain values (the fixed point of section 4)
as horizontal lines when that solver is available.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Any

from ..io import read_diagnostics
from .common import ACCURATE_COLUMNS, markdown_table, run_case, window_extent, write_rows_csv
from .convergence import _fe_available

__all__ = ["longtime", "SHAPES", "LONG_T"]

log = logging.getLogger(__name__)

SHAPES = ("circle", "ellipse", "peanut", "petal")
#: End time: the paper's runs (t = 0.56) are still drifting; by t = 2 all four have settled (see docs).
LONG_T = 2.0
QUICK_T = 0.02
#: Half-width of the FE moving window: the seed shapes reach at most 0.78 from their centre.
WINDOW = 1.5


def longtime(scene, out_dir: str | Path, quick: bool = False, method: str | None = None) -> dict[str, Any]:
    """Run the four seed shapes to ``LONG_T`` and chart their convergence to one traveling domain.

    ``scene`` supplies the model, the grid spacing and the method settings;
    each seed shape is the scene's ``shape.kind`` set to it with its paper
    parameters (the ``[shape]`` defaults), centred at the origin (peanut and
    petal: offset 0, the paper's shapes translated; the window follows the
    cell, so where it starts does not matter).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    method = method or ("fe" if _fe_available() else "fd")
    T = QUICK_T if quick else LONG_T
    rows, runs = [], {}
    for shape in SHAPES:
        s = scene.with_changes(**{"shape.kind": shape, "shape.center": [0.0, 0.0], "time.T": T,
                                  "method.name": method})
        # both methods: a 3 x 3 box around the cell that follows it
        extent = window_extent(s, WINDOW)
        settings = {"grid.extent": extent, "grid.follow": True}
        case = run_case(s, out / "runs", shape, {**settings, "output.every": T / 10})
        runs[shape] = out / "runs" / shape / "diagnostics.csv"
        row = {"shape": shape, "status": case.status, **{k: case.values.get(k, math.nan) for k in
               ("t", "area", "perimeter", "vx", "vy")}, "wall_s": case.wall_s, "extent": str(extent)}
        if runs[shape].exists():  # the settled state: means over the second half (t >= T/2)
            d = read_diagnostics(runs[shape])
            late = d["t"] >= T / 2
            cols = ACCURATE_COLUMNS[method]
            row["mean_area"] = float(d[cols["area"]][late].mean())
            row["mean_perimeter"] = float(d[cols["perimeter"]][late].mean())
            tl, xl = d["t"][late], d[cols["xc"]][late]
            row["mean_vx"] = float((xl[-1] - xl[0]) / (tl[-1] - tl[0])) if late.sum() > 1 else math.nan
        rows.append(row)
    trav = _traveling(scene, out, quick)
    write_rows_csv(out / "longtime.csv", rows)
    _plot(out / "longtime.png", runs, trav, method)
    md = [f"# Long-time behaviour of the four seed shapes ({method.upper()})\n\n",
          f"End time T = {T:g} (area and perimeter flat after t ~ 1). "
          + "Grid: a 3 x 3 window around the cell that follows it (grid.follow), h = 1/30"
          + (", mesh 0.05.\n\n" if method == "fe" else ".\n\n"),
          "Columns 'mean_*': the settled state, averages over t >= T/2 (mean_vx: the centroid's displacement over "
          "that window divided by its length); the others are the values at T.\n\n",
          markdown_table(rows, ["shape", "status", "t", "area", "perimeter", "vx", "vy", "mean_area",
                                "mean_perimeter", "mean_vx", "wall_s"])]
    if trav:
        md.append(f"\nTraveling domain (fixed point): area {trav['area']:.5g}, perimeter {trav['perimeter']:.5g}, "
                  f"k {trav['k']:.5g}. Settled state against it (relative):\n\n")
        for r in rows:
            if "mean_area" in r:
                md.append(f"- {r['shape']}: area {r['mean_area'] / trav['area'] - 1:+.2%}, perimeter "
                          f"{r['mean_perimeter'] / trav['perimeter'] - 1:+.2%}, speed {r['mean_vx'] / trav['k'] - 1:+.2%}\n")
    md.append("\n![long-time](longtime.png)\n")
    (out / "longtime.md").write_text("".join(md))
    return {"rows": rows, "traveling": trav}


def _traveling(scene, out: Path, quick: bool) -> dict[str, float]:
    from ..traveling import run_traveling

    res = run_traveling(scene, mode="fixed-point", out_dir=out / "traveling", quick=quick)
    return {"area": res.area, "perimeter": 2 * res.s0, "k": res.k}


def _plot(path: Path, runs: dict[str, Path], trav: dict | None, method: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    for shape, csv in runs.items():
        if not csv.exists():
            continue
        d = read_diagnostics(csv)
        axes[0].plot(d["t"], d["area"], label=shape)
        axes[1].plot(d["t"], 0.5 * d["perimeter"], label=shape)
        axes[2].plot(d["t"], d["vx"], label=shape)
    if trav:
        for ax, v in zip(axes, (trav["area"], 0.5 * trav["perimeter"], trav["k"])):
            ax.axhline(v, color="k", ls="--", lw=1, label="traveling domain")
    for ax, name in zip(axes, ("area", "half perimeter s0", "vx")):
        ax.set_xlabel("t (scaled)")
        ax.set_ylabel(f"{name} (scaled)")
        ax.legend(fontsize=8)
    fig.suptitle(f"four seed shapes, {method.upper()}: convergence to one traveling domain")
    fig.savefig(path, dpi=110)
    plt.close(fig)
