"""Outputs of a continuation run: branch.csv, branch.png, shapes.png, branch_shapes.npz, summary.json."""

from __future__ import annotations

import csv
import math
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..io import versions, write_summary
from .continuation import Branch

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
    import matplotlib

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
    import matplotlib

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


def _read(out_dir: Path) -> tuple[str, dict[str, np.ndarray], list[np.ndarray]]:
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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = [_read(d) for d in dirs]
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
