"""Plots of a sweep: each quantity against each numeric axis, one line per value of the other axes."""

from __future__ import annotations

import math
import threading
from pathlib import Path
from typing import Mapping, Sequence

from .spec import Sweep

__all__ = ["QUANTITIES", "plot_sweep", "preload"]

#: The quantities drawn, by kind (a settled_* panel only when some point has the value).
QUANTITIES = {
    "run": ("area", "perimeter", "vx", "settled_area", "settled_perimeter", "settled_vx"),
    "traveling": ("k", "area", "s0", "perimeter"),
}


def _num(s: str) -> float:
    try:
        return float(s)
    except (TypeError, ValueError):
        return math.nan


def _import_pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def preload() -> threading.Thread:
    """Import matplotlib in a background thread, while the points run.

    The import takes about as long as drawing the plots; done at the start of
    a sweep it overlaps the points instead of adding to the sweep's serial tail.
    """
    thread = threading.Thread(target=_import_pyplot, name="fem_cell-preload-matplotlib", daemon=True)
    thread.start()
    return thread


def plot_sweep(out_dir: str | Path, sweep: Sweep, rows: Sequence[Mapping[str, str]]) -> list[Path]:
    """Write ``out_dir/<axis key>.png`` for every numeric axis with more than one value.

    Only points with status ``ok`` are drawn; each panel is one quantity, each
    line one combination of the values of the other axes.
    """
    plt = _import_pyplot()
    out = Path(out_dir)
    ok = [r for r in rows if r.get("status") == "ok"]
    quantities = [q for q in QUANTITIES[sweep.kind] if any(math.isfinite(_num(r.get(q, ""))) for r in ok)]
    written = []
    for x in sweep.numeric_axes:
        if len(set(sweep.axes[x])) < 2 or not quantities:
            continue
        others = [k for k in sweep.axes if k != x]
        groups: dict[tuple, list[Mapping[str, str]]] = {}
        for r in ok:
            groups.setdefault(tuple(r[k] for k in others), []).append(r)
        n = len(quantities)
        ncol = 2 if n == 4 else min(3, n)
        nrow = math.ceil(n / ncol)
        # fixed margins: a layout engine (constrained or tight) costs more than the drawing itself
        fig, axes = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 3.6 * nrow), squeeze=False)
        for ax, q in zip(axes.flat, quantities):
            for key, grp in groups.items():
                pts = sorted((_num(r[x]), _num(r.get(q, ""))) for r in grp)
                label = ", ".join(f"{k} = {v}" for k, v in zip(others, key)) or None
                ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", ms=4, label=label)
            ax.set_xlabel(x)
            ax.set_ylabel(q)
            ax.grid(alpha=0.3)
            if others and len(groups) > 1:
                ax.legend(fontsize=7)
        for ax in list(axes.flat)[n:]:
            ax.set_visible(False)
        failed = len(rows) - len(ok)
        fig.suptitle(f"{Path(sweep.source).name}: {sweep.kind} against {x}"
                     + (f" ({failed} point(s) not ok, not drawn)" if failed else ""), fontsize=10)
        fig.subplots_adjust(left=0.85 / (4.6 * ncol), right=0.98, bottom=0.45 / (3.6 * nrow), top=1 - 0.45 / (3.6 * nrow),
                            wspace=0.38, hspace=0.38)
        path = out / f"{x}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
