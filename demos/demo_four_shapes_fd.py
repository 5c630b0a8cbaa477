r"""# Four seed shapes by the paper's own finite-difference method (figures 1-3 and table 1)

This demo shows how the crawling-cell moving boundary problem of the paper
(section 3) behaves from four initial shapes -- a circle, an ellipse, a
peanut and a petal -- when solved by the paper's finite-difference method
(:mod:`fem_cell.fd`), and regenerates the paper's figures:

* figure 1: area and half perimeter ``s0 = P/2`` against t,
* figure 2: the velocity ``vx`` of the centroid against t,
* figure 3: the positions of the four domains at several times,

and its table 1 (area, perimeter, vx, vy after 50000 steps).

The model (scaled, ``C1/xi = gamma = 1``)::

    b_t = Laplacian(b^2/2) - b             in Omega(t),  b = b0 on the boundary, b = b0 at t = 0
    psi_t + V_n |grad psi| = 0
    V_n = (beta/s0^2 - Vd/2) + (beta/s0^2 + Vd/2) cos(phi) - C2 kappa - |grad b|

with the paper's b0 = 20, beta = 5, Vd = 2 beta/pi^2, C2 = 1; FTCS (3.1) for
b, ENO2 + Heun for psi, reinitialisation every J = 100 steps, on a 180 x 90
grid over 6 x 3 (h = 1/30), dt = h^2/(5 b0), 50000 steps (t = 0.5556).
The scenes are ``demos/scenes/{circle,ellipse,peanut,petal}.toml``.

Run (about 1 minute per shape on one core)::

    .venv/bin/python demos/demo_four_shapes_fd.py            # the paper's 50000 steps
    CI=1 .venv/bin/python demos/demo_four_shapes_fd.py       # a short run (t = 0.01) as a smoke test

Outputs under ``out_four_shapes_fd/``: one folder per shape (diagnostics.csv,
summary.json, ParaView fields), ``fig1_area_perimeter.png``,
``fig2_velocity.png``, ``fig3_positions.png`` and ``table1.md``
(``--no-run`` remakes the figures and the table from an existing folder).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

import fem_cell  # noqa: F401  (runtime settings first)
from fem_cell.fd import make_stepper
from fem_cell.io import iter_pvd, read_diagnostics
from fem_cell.scene import load_scene
from fem_cell.timeloop import run

# --- parameters -------------------------------------------------------------------------------------------------
SHAPES = ("circle", "ellipse", "peanut", "petal")  # the paper's four initial domains
SCENES = Path(__file__).resolve().parent / "scenes"  # their scene files (the paper's settings)
OUT = Path("out_four_shapes_fd")  # output folder
T_CI = 0.01  # end time of the short run when the environment variable CI is set
SNAPSHOTS = 6  # boundary positions drawn per shape in figure 3 (t = 0, T/5, ..., T)


def run_shape(shape: str, out: Path, T: float | None, overrides: list[str]) -> dict:
    """Run one shape with the FD method; return its summary."""
    sets = ["method.name='fd'", "output.plots=true"] + list(overrides)
    if T is not None:
        sets += [f"time.T={T!r}"]
    scene = load_scene(SCENES / f"{shape}.toml", sets)
    scene = scene.with_changes(**{"output.every": scene.T / (SNAPSHOTS - 1)})
    return run(scene, make_stepper(scene), out / shape)


def boundaries(folder: Path) -> list[tuple[float, "object"]]:
    """Boundary polygons written by the run (``boundary.pvd``)."""
    import meshio

    return [(t, meshio.read(f).points[:, :2]) for t, f in iter_pvd(folder / "boundary.pvd")]


def figures(out: Path, shapes: tuple[str, ...]) -> list[Path]:
    """The paper's figures 1-3 from the runs' outputs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fem_cell.plots import plot_positions

    diags = {s: read_diagnostics(out / s / "diagnostics.csv") for s in shapes}
    paths = []
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for s, d in diags.items():
        line, = ax.plot(d["t"], d["area"], label=f"{s}: area")
        ax.plot(d["t"], 0.5 * d["perimeter"], "--", color=line.get_color(), label=f"{s}: s0 = P/2")
    ax.set_xlabel("t (scaled)")
    ax.set_ylabel("area, half perimeter")
    ax.set_title("Figure 1: area and half perimeter (FD, h = 1/30)")
    ax.legend(fontsize=8, ncol=2)
    paths.append(out / "fig1_area_perimeter.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for s, d in diags.items():
        ax.plot(d["t"], d["vx"], label=s)
    ax.set_xlabel("t (scaled)")
    ax.set_ylabel("vx (centroid difference over 100 steps)")
    ax.set_title("Figure 2: velocity in the x-direction (FD, h = 1/30)")
    ax.legend(fontsize=8)
    paths.append(out / "fig2_velocity.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(len(shapes), 1, figsize=(8, 3.2 * len(shapes)), constrained_layout=True)
    for ax, s in zip(list(getattr(axes, "flat", [axes])), shapes):
        scene = load_scene(out / s / "scene.toml")
        plot_positions(ax, boundaries(out / s), scene.extent)
        ax.legend(fontsize=7, loc="upper right")
        ax.set_title(f"initial domain: {s}")
    fig.suptitle("Figure 3: positions of the domains (FD, h = 1/30)")
    paths.append(out / "fig3_positions.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    return paths


def table(out: Path, shapes: tuple[str, ...], window: float = 0.1) -> str:
    """Table 1 (markdown) from the runs' diagnostics.

    The paper's values at the last step (vertex-count area, ``int div n``
    perimeter, centroid differences over the last 100 steps) oscillate as
    grid nodes cross the boundary, so the means over the last ``window``
    fraction of the run are given beside them (the velocity as the centroid's
    displacement over that window).
    """
    rows = ["| initial domain | steps | t | area | perimeter | vx | vy | mean area | mean perimeter | mean vx | "
            "mean vy |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in shapes:
        d = read_diagnostics(out / s / "diagnostics.csv")
        t = d["t"]
        w = t >= t[-1] * (1.0 - window)
        k = min(int(np.argmax(w)), len(t) - 2)
        dt_w = t[-1] - t[k]
        mvx, mvy = (d["xc"][-1] - d["xc"][k]) / dt_w, (d["yc"][-1] - d["yc"][k]) / dt_w
        rows.append(f"| {s} | {int(d['steps'][-1])} | {t[-1]:.4f} | {d['area'][-1]:.4f} | {d['perimeter'][-1]:.4f} | "
                    f"{d['vx'][-1]:.4f} | {d['vy'][-1]:.4f} | {d['area'][w].mean():.4f} | "
                    f"{d['perimeter'][w].mean():.4f} | {mvx:.4f} | {mvy:.4f} |")
    return "\n".join(rows) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description="The paper's four shapes by its FD method (figures 1-3, table 1).")
    ap.add_argument("--out", type=Path, default=OUT, help=f"output folder (default {OUT})")
    ap.add_argument("--shapes", nargs="+", default=list(SHAPES), choices=SHAPES, help="shapes to run (default all)")
    ap.add_argument("--T", type=float, default=None, help="end time (default: the scenes' 0.5556; CI: 0.01)")
    ap.add_argument("--no-run", action="store_true", help="only remake the table and figures from --out")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="scene override for every shape, e.g. --set method.fd.ghost='linear'")
    args = ap.parse_args()
    T = args.T if args.T is not None else (T_CI if os.environ.get("CI") else None)
    args.out.mkdir(parents=True, exist_ok=True)
    shapes = tuple(args.shapes)
    for s in shapes if not args.no_run else ():
        m = run_shape(s, args.out, T, args.set)
        assert m["status"] == "ok", f"{s}: {m['message']}"
        print(f"{s}: t = {m['t']:.4f}, area = {m['area']:.4f}, perimeter = {m['perimeter']:.4f}, "
              f"vx = {m['vx']:.4f}, vy = {m['vy']:.4f} ({m['steps']} steps, {m['wall_time_s']:.0f} s)")
    text = table(args.out, shapes)
    (args.out / "table1.md").write_text(text)
    print(text)
    for p in figures(args.out, tuple(args.shapes)):
        print("wrote", p)


if __name__ == "__main__":
    main()
