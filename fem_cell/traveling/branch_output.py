"""Outputs of a continuation run: branch.csv, branch.png, shapes.png, branch_shapes.npz, summary.json."""

from __future__ import annotations

import csv
import math
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..io import versions, write_summary
from .branch import Branch

__all__ = ["write_branch", "plot_branch", "plot_shapes"]


def _fmt(v) -> str:
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(float(v))  # numpy 2 reprs np.float64 as "np.float64(x)"
    if isinstance(v, complex):
        return "" if not (math.isfinite(v.real) and math.isfinite(v.imag)) else f"{v.real!r}{v.imag:+.17g}j"
    return str(v)


def write_csv(path: Path, branch: Branch) -> Path:
    """One row per point: the parameter (column named by its key), s0, k, area, perimeter, ..."""
    rows = [p.row() for p in branch.points]
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow([branch.key] + keys)
        for p, r in zip(branch.points, rows):
            w.writerow([repr(float(p.value))] + [_fmt(r.get(k, math.nan)) for k in keys])
    return path


def plot_branch(path: Path, branch: Branch) -> Path:
    """s0, k, area against the parameter (stable points filled, unstable open, if known)."""
    import matplotlib  # only for the figures: a heavy import that the numerics never need

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.array([p.value for p in branch.points])
    stable = [p.extra.get("stable") for p in branch.points]
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for ax, name in zip(axes, ("s0", "k", "area")):
        y = np.array([getattr(p, name) for p in branch.points])
        ax.plot(x, y, "-", color="C0", lw=1)
        known = [s is not None for s in stable]
        if any(known):
            st = np.array([bool(s) for s in stable])
            kn = np.array(known)
            ax.plot(x[kn & st], y[kn & st], "o", color="C0", ms=4, label="stable")
            ax.plot(x[kn & ~st], y[kn & ~st], "o", mfc="white", color="C3", ms=4, label="unstable")
            ax.legend(fontsize=8)
        else:
            ax.plot(x, y, ".", color="C0")
        ax.set_xlabel(branch.key)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    title = f"traveling domain branch in {branch.key}"
    if branch.reason:
        title += " (ended early)"
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path


def plot_shapes(path: Path, branch: Branch, count: int = 6) -> Path:
    """Boundaries of about ``count`` points along the branch, centred, in one figure."""
    import matplotlib  # only for the figures: a heavy import that the numerics never need

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    idx = np.unique(np.linspace(0, len(branch.points) - 1, min(count, len(branch.points))).round().astype(int))
    fig, ax = plt.subplots(figsize=(5.5, 5))
    cmap = plt.get_cmap("viridis")
    for j, i in enumerate(idx):
        p = branch.points[i]
        poly = np.vstack([p.polygon, p.polygon[:1]])
        ax.plot(poly[:, 0], poly[:, 1], "-", color=cmap(j / max(1, len(idx) - 1)), lw=1.2,
                label=f"{branch.key} = {p.value:.4g}")
    ax.set_aspect("equal")
    ax.set_xlabel("x (moving frame, motion in +x)")
    ax.set_ylabel("y")
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title(f"traveling domains along the branch in {branch.key}", fontsize=9)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path


def write_branch(out_dir: Path, branch: Branch, extra: dict | None = None) -> dict[str, str]:
    """Write the outputs of ``branch`` into ``out_dir``; returns ``{what: path}``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {"csv": str(write_csv(out_dir / "branch.csv", branch)),
             "png": str(plot_branch(out_dir / "branch.png", branch)),
             "shapes_png": str(plot_shapes(out_dir / "shapes.png", branch))}
    np.savez(out_dir / "branch_shapes.npz", values=np.array([p.value for p in branch.points]),
             **{f"polygon_{i}": p.polygon for i, p in enumerate(branch.points)},
             coefficients=np.array([p.a for p in branch.points]))
    files["shapes_npz"] = str(out_dir / "branch_shapes.npz")
    summary = {"key": branch.key, "start": branch.start, "stop": branch.stop, "points": len(branch.points),
               "complete": branch.complete, "reason": branch.reason,
               "values": [p.value for p in branch.points],
               "newton_residuals": [p.residuals for p in branch.points],
               "settings": asdict(branch.settings), "params": asdict(branch.params),
               "files": files, "versions": versions(), **(extra or {})}
    files["summary"] = str(write_summary(out_dir / "summary.json", summary))
    return files
