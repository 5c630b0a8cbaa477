# # Convergence of the FE and FD methods on the paper's circle
#
# This demo shows how to measure the accuracy of fem_cell's two
# time-dependent methods against each other and against a Richardson
# extrapolation:
#
# * the finite-difference reference (the paper's method: FTCS for b,
#   ENO2/Heun for the level set psi) at three grids, dt = h^2/(5 b0);
# * the finite-element method with its defaults (Heun's coupling of the level
#   set and b, b by BDF2 and DOLFINx Newton on a mesh that moves with the
#   boundary, WENO5 transport of psi) with P1 elements, and with curved P2
#   elements (remeshed by gmsh every step), at four mesh sizes, dt from the
#   level-set CFL.
#
# The model (scaled, C1/xi = 1):
#
#     b_t = Laplacian(b^2/2) - gamma b  in Omega(t),  b = b0 on dOmega(t)
#     V_n = (beta/s0^2 - Vd/2) + (beta/s0^2 + Vd/2) cos(phi) - C2 kappa - |grad b|
#
# At the end time T we compare area, perimeter, centroid xc, velocity vx and
# the boundary position; errors are taken against the Richardson
# extrapolation of the finest three levels of the most accurate family, and
# the observed orders are printed. Run time: about 10 minutes at the full
# size, seconds with ``CI=1`` (the tests run it that way).
#
#     python demos/demo_convergence.py            # full study
#     CI=1 python demos/demo_convergence.py       # quick

# +
import os
from pathlib import Path

import fem_cell  # noqa: F401  (threads, caches, logging first)
from fem_cell.scene import load_scene
from fem_cell.studies import convergence

# ## Parameters
SCENE = Path(__file__).parent / "scenes" / "circle.toml"  # the paper's circle: radius 0.5, b0 = 20, ...
QUICK = bool(os.environ.get("CI"))  # a short run (coarse levels, T = 0.01) when CI is set
OUT = Path("out_convergence")  # outputs: convergence.csv, convergence.md, convergence.png, runs/
# -

# ## Run the study
# The study sizes the scene itself: the end time (T = 0.1, or 0.01 quick)
# and a grid just large enough for the cell's path to T.

scene = load_scene(SCENE)
result = convergence(scene, OUT, quick=QUICK)
print(result["sizing"])

# ## Observed orders
# One line per family: the least-squares slope of log(error) against log(h).

for family, orders in result["orders"].items():
    print(f"{family:8s}", "  ".join(f"{q} {orders[q]:5.2f}" for q in ("area", "perimeter", "xc", "vx", "boundary")))
print(f"reference: extrapolated {result['reference_family']}:",
      ", ".join(f"{q} = {v:.6g}" for q, v in result["reference"].items()))
print(f"tables: {OUT / 'convergence.md'}, chart: {OUT / 'convergence.png'}")
