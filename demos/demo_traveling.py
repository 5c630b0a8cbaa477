# # The traveling domain: the cell that keeps its shape
#
# This demo shows how to compute the traveling-domain solution of section 4
# of the paper with fem_cell, in both of its modes, and compare them.
#
# In the frame that moves with the cell at the unknown speed k (in +x),
#
#     f div(b grad b) + k b_x - gamma b = 0   in Omega,   b = b0 on dOmega,
#     k cos(phi) = V_n = (beta/s0^2 - Vd/2) + (beta/s0^2 + Vd/2) cos(phi) - C2 kappa - |grad b|   on dOmega,
#
# with 2 s0 the perimeter. It is the fixed point of the map T: g -> |grad b|(phi):
#
# 1. shape step: for a guess g(phi), solve the ODE (4.3)
#    C2 dphi/ds = A + (B - k) cos(phi) - g(phi), dy/ds = cos(phi), phi(0) = 0, phi(s0) = pi, y(0) = y(s0) = 0
#    for (s0, k) by shooting, and mirror the upper half about the x-axis;
# 2. field step: mesh the domain (gmsh), solve for b by Newton (DOLFINx);
# 3. the boundary flux against the normal angle, smoothed, is the next g.
#
# ``mode = "paper"`` is the published procedure: the gradient by
# (b0 - b(Q_i))/h, a degree-12 polynomial shifted down by (adjust - 1)/10
# times its minimum (4.4), 15 iterations. ``mode = "fixed-point"`` uses the
# variationally consistent FE flux, a cosine-series fit and no shift, and
# iterates to a tolerance: the true fixed point of T.
#
# Outputs (under ``out_traveling/paper/`` and ``out_traveling/fixed-point/``):
# ``summary.json``, ``history.csv``, ``b.xdmf`` (open in ParaView),
# ``b_contour.png`` and ``b_surface.png`` (the paper's figures 4 and 5),
# ``flux.png``, and ``boundary.txt``, a polygon file a time-dependent scene
# can start from (``[shape] kind = "polygon"``).
#
# Run time: about 40 s for the paper mode at the paper's resolution
# (m = 210, about 66k triangles) plus 10 s for the fixed point; a few
# seconds with ``CI=1`` (coarse mesh).

# +
import os
from pathlib import Path

import fem_cell  # noqa: F401  (threads, caches, logging first)
from fem_cell.scene import load_scene
from fem_cell.traveling import run_traveling

# ## Parameters
CI = bool(os.environ.get("CI"))
N = 300 if CI else 2000  # points on the half boundary of the shape step (paper: n = 2000)
M = 40 if CI else 210  # mesh size = 1.1 x diameter / M, the paper's M x M grid (paper: m = 210)
ADJUST = 5.5  # paper mode: the shift (4.4) (paper: 5.5)
ITERATIONS = 4 if CI else 15  # paper mode iterations (paper: 15)
TOL = 1e-8  # fixed-point mode: relative change of g, s0 and k
OUT = Path("out_traveling")
# -

scene = load_scene(None, [f"traveling.n={N}", f"traveling.m={M}", f"traveling.adjust={ADJUST}"])
paper = run_traveling(scene, mode="paper", out_dir=OUT / "paper", iterations=ITERATIONS)
fixed = run_traveling(scene, mode="fixed-point", out_dir=OUT / "fixed-point", tol=TOL)
assert fixed.converged, fixed.history[-1]

# ## What we got
# The paper's values of s0, k and the area are withheld; these are ours.
# The shift (4.4) lowers g, so the paper's cell is larger and slower.

print(f"{'mode':12s} {'s0':>12s} {'k':>12s} {'area':>12s} {'iterations':>10s} {'cells':>8s}")
for name, r in (("paper", paper), ("fixed-point", fixed)):
    print(f"{name:12s} {r.s0:12.7f} {r.k:12.7f} {r.area:12.7f} {len(r.history):10d} "
          f"{r.field.cell_mesh.num_cells:8d}")
print("fixed-point contraction factors:", [f"{c:.3f}" for c in [h["contraction"] for h in fixed.history[1:]]])
print(f"figures: {OUT}/*/b_contour.png, b_surface.png; ParaView: {OUT}/*/b.xdmf; start a run from "
      f"{OUT}/fixed-point/boundary.txt")
