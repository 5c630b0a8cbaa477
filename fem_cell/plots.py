"""PNG plots of a run: the paper's figures 1-3 for one cell (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

__all__ = ["plot_run", "plot_positions"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_positions(ax, boundaries: Sequence[tuple[float, np.ndarray]], extent=None, label_every: int = 1) -> None:
    """Draw the boundary polygons ``(t, (N, 2))`` on ``ax``, coloured by time."""
    plt = _plt()
    if not boundaries:
        return
    ts = np.array([t for t, _ in boundaries])
    norm = plt.Normalize(ts.min(), max(ts.max(), ts.min() + 1e-12))
    cmap = plt.get_cmap("viridis")
    for k, (t, poly) in enumerate(boundaries):
        closed = np.vstack([poly, poly[:1]])
        ax.plot(closed[:, 0], closed[:, 1], color=cmap(norm(t)), lw=1.2,
                label=f"t = {t:.3f}" if k % label_every == 0 else None)
    if extent is not None:
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x (scaled)")
    ax.set_ylabel("y (scaled)")


def plot_run(out_dir: str | Path, diag: Mapping[str, np.ndarray], boundaries: Sequence[tuple[float, np.ndarray]],
             title: str = "", extent=None) -> Path:
    """Write ``run.png``: positions, area and half perimeter vs t, and vx vs t.

    Parameters
    ----------
    out_dir : path
        Folder for ``run.png``.
    diag : mapping
        Columns of ``diagnostics.csv`` (``t``, ``area``, ``perimeter``, ``vx``...).
    boundaries : sequence of (t, polygon)
        Boundary positions to draw.
    """
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    plot_positions(axes[0], boundaries, extent, label_every=max(1, len(boundaries) // 5))
    axes[0].set_title("positions of the domain")
    if boundaries:
        axes[0].legend(fontsize=7, loc="upper right")
    t = diag["t"]
    axes[1].plot(t, diag["area"], label="area")
    axes[1].plot(t, 0.5 * diag["perimeter"], label="half perimeter s0")
    axes[1].set_xlabel("t (scaled)")
    axes[1].set_ylabel("area, s0 (scaled)")
    axes[1].set_title("area and half perimeter (paper fig. 1)")
    axes[1].legend()
    ok = np.isfinite(diag["vx"])
    axes[2].plot(t[ok], diag["vx"][ok], label="vx")
    axes[2].plot(t[ok], diag["vy"][ok], label="vy", alpha=0.7)
    axes[2].set_xlabel("t (scaled)")
    axes[2].set_ylabel("centroid velocity (scaled)")
    axes[2].set_title("velocity (paper fig. 2)")
    axes[2].legend()
    if title:
        fig.suptitle(title)
    path = Path(out_dir) / "run.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
