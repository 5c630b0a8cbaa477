# # Sweeps: the traveling domain's speed and size against beta
#
# This demo shows how to run families of computations with ``fem-cell
# sweep`` (here through its Python entry point, :func:`fem_cell.sweep.run_sweep`)
# and how to read their results. The question: how do the speed ``k`` and the
# area of the traveling domain (the cell that keeps its shape, section 4 of
# the paper) depend on the protrusion strength ``beta``, and do
# time-dependent runs settle onto it?
#
# 1. A ``kind = "traveling"`` sweep over ``model.beta`` in [1, 20]: each point
#    is the fixed point of the map T (``fem-cell traveling --mode
#    fixed-point``) in its own process, as many at once as there are cores.
#    The speed is not monotone in beta: the cell at beta = 1 is small and
#    fast, the one at beta = 20 large and slower, with a minimum in between.
# 2. A ``kind = "run"`` sweep of the time-dependent FE solver at a few beta,
#    each started from the paper's circle (radius 0.5, area 0.785: larger than
#    the traveling domain at beta = 5, smaller at beta = 10 and 20), on a grid
#    window that follows the cell (``grid.follow``). Their settled means
#    (``settled_vx``, ``settled_area``: the last half of the run, columns of
#    results.csv) should land on the curves of the first sweep.
#
# Outputs (under ``out_sweep_traveling/``): for each sweep ``results.csv``
# (one row per point), ``runs/<point>/`` with each point's normal outputs,
# ``model.beta.png`` (each quantity against beta); and
# ``speed_area_beta.png``, the figure of docs/sweeps.md.
#
# Run time: tens of minutes on 2 cores (20 traveling domains, three FE runs
# to t = 2; docs/sweeps.md has the figure); a minute or so with ``CI=1``
# (coarse, short).

# +
import os
from pathlib import Path

import fem_cell  # noqa: F401  (threads, caches, logging first)
from fem_cell.io import read_diagnostics
from fem_cell.sweep import read_results, run_sweep

# ## Parameters
CI = bool(os.environ.get("CI"))
SCENES = Path(__file__).resolve().parent / "scenes"
BETAS = [2.0, 10.0] if CI else [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.5, 14.0,
                                 15.0, 16.5, 18.0, 20.0]
TRAVELING_M = 40 if CI else 80  # mesh size = 1.1 x diameter / M (paper: 210)
TRAVELING_N = 300 if CI else 600  # points on the half boundary of the shape step (paper: 2000)
RUN_BETAS = [10.0] if CI else [5.0, 10.0, 20.0]  # time-dependent runs (each must be in BETAS)
T = 0.02 if CI else 2.0  # their end time (the seed shapes settle by t ~ 1 at beta = 5)
WINDOW = 1.5  # half-width of the grid window that follows the cell (radius <= 0.74 at beta <= 20)
WORKERS = None  # points at once; None: one per core
OUT = Path("out_sweep_traveling")
# -

# ## The traveling domain against beta
#
# A sweep file names a base scene, fixed overrides (``[set]``) and axes;
# here the base is the paper's defaults, so it is left out.

OUT.mkdir(parents=True, exist_ok=True)
traveling_file = OUT / "traveling.toml"
traveling_file.write_text(f'''kind = "traveling"
mode = "fixed-point"
[set]
"traveling.m" = {TRAVELING_M}
"traveling.n" = {TRAVELING_N}
"output.fields" = false
"output.plots" = false
[axes]
"model.beta" = {BETAS!r}
''')
run_sweep(traveling_file, OUT / "traveling", workers=WORKERS)
trav = {float(r["model.beta"]): r for r in read_results(OUT / "traveling" / "results.csv") if r["status"] == "ok"}

# ## Time-dependent runs at a few beta
#
# The base scene is the paper's circle; only beta, the grid window and the
# end time change.

runs_file = OUT / "runs.toml"
runs_file.write_text(f'''base = "{SCENES / 'circle.toml'}"
kind = "run"
[set]
"method.name" = "fe"
"grid.extent" = [{-WINDOW}, {WINDOW}, {-WINDOW}, {WINDOW}]
"grid.follow" = true
"time.T" = {T!r}
"output.fields" = false
"output.plots" = false
[axes]
"model.beta" = {RUN_BETAS!r}
''')
run_sweep(runs_file, OUT / "runs", workers=WORKERS)
runs = read_results(OUT / "runs" / "results.csv")

# ## What we got

print(f"{'beta':>6s} {'k':>9s} {'area':>9s} {'s0':>9s}   time-dependent: {'settled vx':>10s} {'settled area':>12s}")
settled = {float(r["model.beta"]): r for r in runs}
for b, r in sorted(trav.items()):
    line = f"{b:6.2f} {float(r['k']):9.5f} {float(r['area']):9.5f} {float(r['s0']):9.5f}"
    s = settled.get(b)
    if s is not None and s["settled_vx"]:
        line += f"   {float(s['settled_vx']):27.5f} {float(s['settled_area']):12.5f}"
    elif s is not None:
        line += f"   ({s['status']}, t = {s['t']}: too short for a settled state)"
    print(line)

# +
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

bs = sorted(trav)
fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), constrained_layout=True)
for ax, q, label in ((axes[0, 0], "k", "speed k"), (axes[0, 1], "area", "area")):
    ax.plot(bs, [float(trav[b][q]) for b in bs], "k.-", label="traveling domain (fixed point)")
    sq = "settled_vx" if q == "k" else "settled_area"
    pts = [(b, float(s[sq])) for b, s in settled.items() if s[sq]]
    if pts:
        ax.plot(*zip(*pts), "o", ms=9, mfc="none", mew=2, label="time-dependent FE, settled (t >= T/2)")
    ax.set_xlabel("beta")
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
for r in runs:  # the approach to the traveling domain: relative deviations from its k and area
    b = float(r["model.beta"])
    d = read_diagnostics(OUT / "runs" / "runs" / r["point"] / "diagnostics.csv")
    axes[1, 0].plot(d["t"], d["vx"] / float(trav[b]["k"]) - 1.0, label=f"beta = {b:g}")
    axes[1, 1].plot(d["t"], d["area"] / float(trav[b]["area"]) - 1.0, label=f"beta = {b:g}")
for ax, name in ((axes[1, 0], "vx / k - 1"), (axes[1, 1], "area / area(traveling) - 1")):
    ax.axhline(0.0, color="k", lw=1)
    ax.set_xlabel("t")
    ax.set_ylabel(name)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, title="FE from the circle r = 0.5", title_fontsize=8)
fig.suptitle("traveling domain against beta, and time-dependent runs settling onto it")
fig.savefig(OUT / "speed_area_beta.png", dpi=110)
print(f"figure: {OUT}/speed_area_beta.png; tables: {OUT}/traveling/results.csv, {OUT}/runs/results.csv")
# -
