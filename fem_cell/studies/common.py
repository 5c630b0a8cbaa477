"""Pieces every study shares: run one case, extrapolate, measure orders, size a scene, write tables."""

from __future__ import annotations

import csv
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.spatial import cKDTree

from ..errors import SolverFailure
from ..scene import Scene
from ..shapes import polygon_perimeter

__all__ = [
    "Case",
    "run_case",
    "warm_up",
    "richardson",
    "lsq_rate",
    "contour_distance",
    "fit_extent",
    "window_extent",
    "write_rows_csv",
    "markdown_table",
    "QUANTITIES",
    "ACCURATE_COLUMNS",
    "accurate_values",
]

log = logging.getLogger(__name__)

#: The scalar quantities compared at the end time.
QUANTITIES = ("area", "perimeter", "xc", "vx")

#: Diagnostics columns that give each method's *accurate* geometry (second order in h): the FD reference's
#: own columns are the paper's formulas (vertex-count area, integral of div n, psi-weighted centroid), whose
#: node-crossing noise would hide the convergence of the boundary itself. The studies compare these; the
#: paper's values stay in each run's diagnostics.csv and in Case.paper_values.
ACCURATE_COLUMNS = {
    "fd": {"area": "area_subcell", "perimeter": "perimeter_contour", "xc": "xa", "yc": "ya"},
    "fe": {"area": "area", "perimeter": "perimeter", "xc": "xc", "yc": "yc"},
}


@dataclass
class Case:
    """One run of a study: its settings, its end state and its cost."""

    label: str
    method: str
    settings: dict[str, Any]
    status: str  # "ok" | "failed"
    values: dict[str, float] = field(default_factory=dict)  # accurate geometry (ACCURATE_COLUMNS) at T
    paper_values: dict[str, float] = field(default_factory=dict)  # the run's own summary values at T
    boundary: np.ndarray | None = None
    wall_s: float = math.nan
    cpu_s: float = math.nan  # CPU time of this process during the run: the cost on a machine that is not idle
    stage_times: dict[str, float] = field(default_factory=dict)
    steps: int = 0
    dt: float = math.nan
    message: str = ""
    max_b: float = math.nan


def run_case(scene: Scene, out_dir: Path, label: str, settings: Mapping[str, Any] | None = None) -> Case:
    """Run ``scene`` (fields and plots off) and return its end state and wall time.

    A :class:`SolverFailure` is not an error here: it is recorded as
    ``status = "failed"`` with its message (the stability map needs it).
    """
    from ..methods import make_stepper
    from ..timeloop import run

    settings = dict(settings or {})
    scene = scene.with_changes(**{"output.fields": False, "output.plots": False, **settings})
    t0, c0 = time.perf_counter(), time.process_time()
    case = Case(label=label, method=scene.method, settings=settings, status="ok")
    try:
        stepper = make_stepper(scene)
        summary = run(scene, stepper, out_dir / label, progress=False)
        case.paper_values = {k: summary[k] for k in ("t", "area", "perimeter", "xc", "yc", "vx", "vy")}
        case.values = accurate_values(out_dir / label / "diagnostics.csv", scene.method)
        case.boundary = np.asarray(stepper.boundary())
        case.stage_times = dict(summary.get("stage_times_s") or {})
        case.steps, case.dt = summary["steps"], summary["dt"]
        d = stepper.diagnostics()
        case.max_b = float(d.get("max_b", math.nan))
    except SolverFailure as exc:
        case.status, case.message = "failed", str(exc).split("; outputs up to")[0]
    case.wall_s, case.cpu_s = time.perf_counter() - t0, time.process_time() - c0
    log.info("%s: %s in %.2f s %s", label, case.status, case.wall_s, case.values)
    return case


#: What a warm-up run changes in each setting: a coarse grid and a few steps.
WARM_UP = {"grid.h": 0.1, "method.fe.mesh_size": 0.15, "time.T": 0.02}


def warm_up(scene: Scene, out_dir: Path, settings_list: list[Mapping[str, Any]]) -> int:
    """One short, coarse run of every distinct setting in ``settings_list`` (grid, mesh, time step aside).

    The compiled kernels (numba, cached on disk per tree) and the FE forms are built on their first call;
    with a cold cache the first timed run would pay for that compilation. Returns the number of runs.
    """
    seen: set[tuple] = set()
    for settings in settings_list:
        key = tuple(sorted((k, repr(v)) for k, v in settings.items()
                           if k not in ("grid.h", "method.fe.mesh_size", "method.fe.cfl")))
        if key in seen:
            continue
        seen.add(key)
        run_case(scene, out_dir, f"warm_up_{len(seen)}", {**settings, **WARM_UP})
    return len(seen)


def accurate_values(csv_path: Path, method: str) -> dict[str, float]:
    """End-of-run accurate geometry from a diagnostics CSV (see :data:`ACCURATE_COLUMNS`).

    ``vx``, ``vy`` are the centroid difference over the last two rows (the
    velocity lag of the method), like the driver's own.
    """
    from ..io import read_diagnostics

    d = read_diagnostics(csv_path)
    cols = ACCURATE_COLUMNS[method]
    out = {"t": float(d["t"][-1])}
    out.update({q: float(d[c][-1]) for q, c in cols.items()})
    dt = d["t"][-1] - d["t"][-2]
    out["vx"] = float((d[cols["xc"]][-1] - d[cols["xc"]][-2]) / dt)
    out["vy"] = float((d[cols["yc"]][-1] - d[cols["yc"]][-2]) / dt)
    return out


def richardson(values: Sequence[float], ratio: float = 2.0) -> tuple[float, float]:
    """Richardson extrapolation from the three finest of a sequence refined by ``ratio``.

    Parameters
    ----------
    values : sequence of float
        ``q(h), q(h/r), q(h/r^2), ...``, coarse to fine; at least three.

    Returns
    -------
    (q_ref, p) : tuple of float
        The extrapolated value and the observed order
        ``p = log_r((q1 - q2)/(q2 - q3))`` of the three finest levels. When
        the differences do not shrink monotonically (p undefined), the finest
        value and ``nan`` are returned.
    """
    if len(values) < 3:
        raise ValueError(f"Richardson extrapolation needs >= 3 levels, got {len(values)}")
    q1, q2, q3 = values[-3:]
    d1, d2 = q1 - q2, q2 - q3
    if d2 == 0.0:
        return float(q3), math.inf
    if d1 * d2 <= 0 or abs(d2) >= abs(d1):
        return float(q3), math.nan
    p = math.log(d1 / d2) / math.log(ratio)
    return float(q3 - d2 / (ratio**p - 1.0)), float(p)


def lsq_rate(h: Sequence[float], err: Sequence[float]) -> float:
    """Least-squares slope of log(err) against log(h) (the observed order)."""
    h, err = np.asarray(h, float), np.asarray(err, float)
    ok = (err > 0) & np.isfinite(err)
    if ok.sum() < 2:
        return math.nan
    return float(np.polyfit(np.log(h[ok]), np.log(err[ok]), 1)[0])


def _resample(poly: np.ndarray, n: int) -> np.ndarray:
    closed = np.vstack([poly, poly[:1]])
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))]
    u = np.linspace(0.0, s[-1], n, endpoint=False)
    return np.c_[np.interp(u, s, closed[:, 0]), np.interp(u, s, closed[:, 1])]


def contour_distance(a: np.ndarray, b: np.ndarray, n: int = 4000) -> tuple[float, float]:
    """Mean and max (Hausdorff) distance between two closed curves, both resampled to ``n`` points."""
    pa, pb = _resample(a, n), _resample(b, n)
    dab = cKDTree(pb).query(pa)[0]
    dba = cKDTree(pa).query(pb)[0]
    return float(0.5 * (dab.mean() + dba.mean())), float(max(dab.max(), dba.max()))


def fit_extent(scene: Scene, T: float, margin: float = 0.25) -> list[float]:
    """A grid extent just large enough for the cell's path up to ``T``.

    The cell moves in +x no faster than the front protrusion speed
    ``2 beta/s0^2`` (the largest term of V_n), so the box of the initial
    shape is extended by that speed times T to the right, by ``margin`` on
    every side, and snapped outward to the scene's grid lines (multiples of
    h from the scene's origin) so the grid spacing is unchanged.
    """
    h = scene.h
    x0, _, y0, _ = scene.extent
    lo, hi = scene.polygon.min(axis=0), scene.polygon.max(axis=0)
    s0 = 0.5 * polygon_perimeter(scene.polygon)
    vmax = 2 * scene.params.beta / s0**2 if "protrusion" in scene.params.terms else 0.0
    box = [lo[0] - margin, hi[0] + margin + vmax * T, lo[1] - margin, hi[1] + margin]
    snap = [x0 + h * math.floor((box[0] - x0) / h), x0 + h * math.ceil((box[1] - x0) / h),
            y0 + h * math.floor((box[2] - y0) / h), y0 + h * math.ceil((box[3] - y0) / h)]
    return [round(v, 12) for v in snap]


def window_extent(scene: Scene, half: float = 1.5) -> list[float]:
    """A ``2 half`` square around the initial cell, on the scene's grid lines, for ``grid.follow = true``."""
    x0, _, y0, _ = scene.extent
    h = scene.h
    cx = x0 + h * round((float(scene.polygon[:, 0].mean()) - x0) / h)
    cy = y0 + h * round((float(scene.polygon[:, 1].mean()) - y0) / h)
    return [round(v, 12) for v in (cx - half, cx + half, cy - half, cy + half)]


def write_rows_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> Path:
    """Write dict rows (union of keys as header) to CSV."""
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in keys})
    return path


def markdown_table(rows: Sequence[Mapping[str, Any]], columns: Sequence[str], fmt: str = "{:.4g}") -> str:
    """A markdown table of ``rows`` restricted to ``columns``."""
    def cell(v: Any) -> str:
        if isinstance(v, float):
            return "-" if not math.isfinite(v) else fmt.format(v)
        return str(v)

    head = "| " + " | ".join(columns) + " |\n|" + "---|" * len(columns) + "\n"
    return head + "".join("| " + " | ".join(cell(r.get(c, "")) for c in columns) + " |\n" for r in rows)
