"""PNG plots of a run: the paper's figures 1-3 for one cell (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

__all__ = ["plot_run", "plot_positions", "path_extent"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


#: Margin around the cell's path in the positions panel, as a fraction of the path's larger side.
PATH_MARGIN = 0.05


def path_extent(boundaries: Sequence[tuple[float, np.ndarray]], margin: float = PATH_MARGIN
                ) -> tuple[float, float, float, float]:
    """The frame the cell needs: the bounding box of every boundary, widened by ``margin`` of its larger side."""
    pts = np.vstack([np.asarray(poly, dtype=float) for _, poly in boundaries])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = margin * float(max(hi - lo))
    return lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad


def plot_positions(ax, boundaries: Sequence[tuple[float, np.ndarray]], extent=None, label_every: int = 1,
                   track: tuple[np.ndarray, np.ndarray] | None = None) -> None:
    """Draw the boundary polygons ``(t, (N, 2))`` on ``ax``, coloured by time.

    Parameters
    ----------
    extent : (xmin, xmax, ymin, ymax), optional
        The frame; default the one the cell's path needs (:func:`path_extent`), which a grid that follows
        the cell must use (its starting window would lose the cell once it has crawled out of it).
    track : (xc, yc) arrays, optional
        The centroid's path, drawn as a thin line.
    """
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
    if track is not None:
        xc, yc = (np.asarray(a, dtype=float) for a in track)
        ok = np.isfinite(xc) & np.isfinite(yc)
        ax.plot(xc[ok], yc[ok], color="0.5", lw=0.8, ls="--", label="centroid")
    x0, x1, y0, y1 = extent if extent is not None else path_extent(boundaries)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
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
        Columns of ``diagnostics.csv`` (``t``, ``area``, ``perimeter``, ``xc``, ``yc``, ``vx``...).
    boundaries : sequence of (t, polygon)
        Boundary positions to draw.
    extent : (xmin, xmax, ymin, ymax), optional
        The positions panel's frame (a fixed grid's extent); default the frame of the cell's path.
    """
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    track = (diag["xc"], diag["yc"]) if "xc" in diag and "yc" in diag else None
    plot_positions(axes[0], boundaries, extent, label_every=max(1, len(boundaries) // 5), track=track)
    axes[0].set_title("positions of the domain")
    if boundaries:
        # below the axes: a long path leaves no free corner inside them
        axes[0].legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.45), ncol=4, frameon=False)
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
