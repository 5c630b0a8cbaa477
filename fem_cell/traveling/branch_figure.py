"""The docs figure of one or more branches, read back from the folders of ``fem-cell traveling --continue``.

Run::

    .venv/bin/python -m fem_cell.traveling.branch_figure DIR [DIR ...] --out branch.png
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

__all__ = ["read_branch", "figure"]


def read_branch(out_dir: Path) -> tuple[str, dict[str, np.ndarray], list[np.ndarray]]:
    """``(key, columns of branch.csv, boundary polygons)`` of a branch folder."""
    with (Path(out_dir) / "branch.csv").open() as f:
        rows = list(csv.DictReader(f))
    key = list(rows[0])[0]
    cols: dict[str, np.ndarray] = {}
    for k in rows[0]:
        try:
            cols[k] = np.array([float(r[k]) if r[k] not in ("", "True", "False") else
                                (1.0 if r[k] == "True" else 0.0 if r[k] == "False" else math.nan) for r in rows])
        except ValueError:
            cols[k] = np.array([r[k] for r in rows])
    with np.load(Path(out_dir) / "branch_shapes.npz") as z:
        polys = [z[f"polygon_{i}"] for i in range(len(rows))]
    return key, cols, polys


def figure(dirs: list[Path], path: Path) -> Path:
    """One figure for several branches: shapes along each (top row), s0 and k, and the leading eigenvalues of
    modes 0, 2, 3 (even) against the parameter (bottom row)."""
    import matplotlib  # only for the figures: a heavy import that the numerics never need

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = [read_branch(d) for d in dirs]
    fig, axes = plt.subplots(3, len(data), figsize=(5.2 * len(data), 13), squeeze=False)
    cmap = plt.get_cmap("viridis")
    for j, (key, cols, polys) in enumerate(data):
        x = cols[key]
        ax = axes[0, j]
        idx = np.unique(np.linspace(0, len(polys) - 1, min(7, len(polys))).round().astype(int))
        for c, i in enumerate(idx):
            poly = np.vstack([polys[i], polys[i][:1]])
            ax.plot(poly[:, 0], poly[:, 1], "-", color=cmap(c / max(1, len(idx) - 1)), lw=1.2,
                    label=f"{key} = {x[i]:.3g}")
        ax.set_aspect("equal")
        ax.legend(fontsize=7, loc="upper right")
        ax.set_title(f"traveling domains along {key} (moving in +x)", fontsize=9)
        ax = axes[1, j]
        ax.plot(x, cols["s0"], "o-", ms=3, label="s0 (half perimeter)")
        ax.plot(x, cols["area"], "s-", ms=3, label="area")
        ax2 = ax.twinx()
        ax2.plot(x, cols["k"], "^-", ms=3, color="C3", label="k (speed)")
        ax2.set_ylabel("k", color="C3")
        ax.set_xlabel(key)
        ax.legend(fontsize=7, loc="upper left")
        ax.grid(alpha=0.3)
        ax = axes[2, j]
        for name, lab in (("lambda_mode_0e", "mode 0"), ("lambda_mode_2e", "mode 2"), ("lambda_mode_3e", "mode 3")):
            if name in cols:
                ax.plot(x, -cols[name], "o-", ms=3, label=f"-lambda, {lab}")
        if "lambda_translation_y" in cols:
            tr = np.maximum(np.abs(cols["lambda_translation_x"]), np.abs(cols["lambda_translation_y"]))
            ax.plot(x, tr, "k.", ms=4, label="|lambda| translations")
        ax.set_yscale("log")
        ax.set_xlabel(key)
        ax.set_ylabel("decay rate")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
        stable = cols.get("stable")
        if stable is not None:
            ax.set_title("all points stable" if np.all(stable == 1.0) else "unstable points present", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


if __name__ == "__main__":
    import argparse

    p = argparse.ArgumentParser(description="docs figure of one or more branches (DIRs of fem-cell traveling "
                                            "--continue)")
    p.add_argument("dirs", nargs="+", type=Path)
    p.add_argument("--out", type=Path, default=Path("branch.png"))
    a = p.parse_args()
    print(figure(a.dirs, a.out))
