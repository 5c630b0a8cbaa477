"""Outputs of a traveling-domain run: summary, history, fields for ParaView, plots, the boundary file."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
from dolfinx import fem

from ..fe import dolfinx_compat as compat
from ..io import versions, write_polyline_vtu, write_summary
from ..shapes import write_polygon_file
from .fixedpoint import PHI_CHECK, TravelingResult

__all__ = ["write_outputs", "write_history", "write_b", "plot_b", "plot_flux"]


def write_history(path: Path, result: TravelingResult) -> Path:
    """One CSV row per iteration (s0, k, area, residual, contraction, ...)."""
    keys = list(result.history[0])
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys)
        for rec in result.history:
            # repr of a Python float: numpy 2 writes np.float64 as "np.float64(x)"
            w.writerow(["" if isinstance(v, float) and not math.isfinite(v) else
                        repr(float(v)) if isinstance(v, float) else repr(v) for v in (rec[k] for k in keys)])
    return path


def write_b(out_dir: Path, result: TravelingResult) -> Path:
    """b on its mesh: XDMF when the function and geometry degrees agree, VTK otherwise."""
    b = result.field.b
    msh = b.function_space.mesh
    degree = compat.element_degree(b.function_space)
    if degree == result.field.cell_mesh.order:
        path = out_dir / "b.xdmf"
        with compat.xdmf_file(path, "w", msh.comm) as f:
            f.write_mesh(msh)
            f.write_function(b)
    else:
        path = out_dir / "b.pvd"
        with compat.vtk_file(path, "w", msh.comm) as f:
            f.write_function(b)
    return path


def _vertex_values(result: TravelingResult):
    """Triangulation of the mesh vertices and b there (P1 interpolant) for plotting."""
    b = result.field.b
    msh = b.function_space.mesh
    V1 = compat.function_space(msh, "Lagrange", 1)
    b1 = fem.Function(V1)
    b1.interpolate(b)
    xy = V1.tabulate_dof_coordinates()[:, :2]
    tri = compat.cell_dofs(V1)
    return xy, tri, b1.x.array.copy()


def plot_b(out_dir: Path, result: TravelingResult) -> list[Path]:
    """The paper's figures 4 (contours of b) and 5 (surface of b)."""
    import matplotlib  # only for the figures: a heavy import that the numerics never need

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.tri import Triangulation

    xy, tri, vals = _vertex_values(result)
    t = Triangulation(xy[:, 0], xy[:, 1], tri)
    poly = np.vstack([result.shape.polygon, result.shape.polygon[:1]])
    title = (f"{result.settings.mode}: s0 = {result.s0:.5f}, k = {result.k:.5f}, area = {result.area:.5f}")
    fig, ax = plt.subplots(figsize=(6, 5))
    cs = ax.tricontourf(t, vals, levels=20, cmap="viridis")
    ax.tricontour(t, vals, levels=20, colors="k", linewidths=0.4)
    ax.plot(poly[:, 0], poly[:, 1], "k-", lw=1)
    fig.colorbar(cs, ax=ax, label="b")
    ax.set_aspect("equal")
    ax.set_xlabel("x (moving frame, motion in +x)")
    ax.set_ylabel("y")
    ax.set_title(title, fontsize=9)
    p1 = out_dir / "b_contour.png"
    fig.savefig(p1, dpi=130, bbox_inches="tight")
    plt.close(fig)
    fig = plt.figure(figsize=(7, 5))
    ax = fig.add_subplot(projection="3d")
    ax.plot_trisurf(t, vals, cmap="viridis", linewidth=0.1, antialiased=True)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("b")
    ax.set_title(title, fontsize=9)
    p2 = out_dir / "b_surface.png"
    fig.savefig(p2, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return [p1, p2]


def plot_flux(out_dir: Path, result: TravelingResult) -> Path:
    """Raw boundary flux against the normal angle, its fit T(g) and the last input g."""
    import matplotlib  # only for the figures: a heavy import that the numerics never need

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    order = np.argsort(result.raw_phi)
    ax.plot(result.raw_phi[order], result.raw_grad[order], ".", ms=1.5, color="0.6", label="|grad b| (raw)")
    ax.plot(PHI_CHECK, result.g_next(PHI_CHECK), "-", label="fit: next g = T(g)")
    ax.plot(PHI_CHECK, result.g(PHI_CHECK), "--", label="g (input of the last shape step)")
    ax.set_xlabel("normal angle phi")
    ax.set_ylabel("|grad b|")
    ax.set_xlim(0, math.pi)
    ax.legend(fontsize=8)
    ax.set_title(f"{result.settings.mode} mode, iteration {len(result.history)}", fontsize=9)
    path = out_dir / "flux.png"
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path


def write_outputs(out_dir: Path, result: TravelingResult, fields: bool = True, plots: bool = True,
                  extra: dict | None = None) -> dict[str, str]:
    """Write everything into ``out_dir`` and return ``{what: path}`` (also stored in summary.json)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    files: dict[str, str] = {}
    sh = result.shape
    header = (f"traveling domain ({result.settings.mode} mode): s0 = {sh.s0:.12g}, k = {sh.k:.12g}, "
              f"area = {sh.area:.12g}\nmoving in +x at speed k; centred as in the paper (x(0) = 1/2 int sin phi ds)\n"
              "use as a scene start: [shape] kind = \"polygon\", file = \"boundary.txt\"")
    files["boundary"] = str(write_polygon_file(out_dir / "boundary.txt", sh.polygon, header=header))
    files["boundary_vtu"] = str(write_polyline_vtu(out_dir / "boundary.vtu", sh.polygon,
                                                   {"phi": sh.polygon_phi}))
    files["history"] = str(write_history(out_dir / "history.csv", result))
    if fields:
        files["b"] = str(write_b(out_dir, result))
    if plots:
        for p in plot_b(out_dir, result) + [plot_flux(out_dir, result)]:
            files[p.stem] = str(p)
    summary = result.summary()
    summary.update(extra or {})
    summary["files"] = files
    summary["versions"] = versions()
    files["summary"] = str(write_summary(out_dir / "summary.json", summary))
    return files
