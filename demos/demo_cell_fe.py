# # A crawling cell by finite elements, with ParaView output
#
# This demo shows how to run fem_cell's finite-element moving-boundary solver
# on one cell and inspect the result in ParaView. Each time step (the
# defaults of the scene schema, ``fem-cell check`` lists them):
#
# 1. the speed V_n at the boundary of the level set psi (background grid):
#    the boundary flux |grad b| of the last b, the curvature kappa and the
#    normal angle phi give
#
#        V_n = (beta/s0^2 - Vd/2) + (beta/s0^2 + Vd/2) cos(phi) - C2 kappa - |grad b|;
#
# 2. V_n is extended off the boundary, and psi is moved by the Godunov scheme
#    with WENO5 differences and a semi-implicit curvature step to a predicted
#    psi*;
# 3. the cell mesh follows the zero contour of psi*: its nodes are moved onto
#    it (gmsh makes a new mesh, and b is carried over, only when the triangles
#    have drifted too far), and b is advanced by one implicit BDF2 step of
#
#        b_t = Laplacian(b^2/2) - gamma b   in Omega,   b = b0 on dOmega,
#
#    solved by Newton's method in DOLFINx;
# 4. psi is corrected with the average of the speeds at psi and at psi*
#    (Heun's method for the whole coupled step: second order in time).
#
# Outputs (under ``out_cell_fe/``): ``diagnostics.csv``, ``summary.json``,
# ``boundary.pvd`` (the boundary over time), ``fields/`` (b on the moving
# mesh and psi on the grid, as ParaView time series), ``run.png``. In
# ParaView open the ``.pvd`` files and press play; ``fem-cell view
# out_cell_fe`` draws ``cell.png`` and ``crawl.gif`` from the same files.
#
# Run time: about a minute at the paper's end time t = 0.556; a few seconds
# with ``CI=1``.

# +
import os
from pathlib import Path

import fem_cell  # noqa: F401  (threads, caches, logging first)
from fem_cell.fe import make_stepper
from fem_cell.scene import load_scene
from fem_cell.timeloop import run

# ## Parameters
# The scene is the paper's circle; its initial shape is read from the gmsh geometry ``meshes/circle.geo``
# (radius 0.5 at the origin, four exact Circle arcs): ``shape.kind = "polygon"`` with a ``.geo`` file starts
# the level set from n_points vertices on the boundary of the file's surface (``shape.params`` would set the
# file's parameters, e.g. ``{ R = 0.6 }``).
SCENE = Path(__file__).parent / "scenes" / "circle.toml"
SHAPE = Path(__file__).resolve().parent.parent / "meshes" / "circle.geo"
MESH_SIZE = 0.05  # target triangle size of the cell mesh
DEGREE = 1  # Lagrange degree of b
T = 0.02 if os.environ.get("CI") else 0.5555555555555556  # the paper's end time (50000 FD steps)
OUT = Path("out_cell_fe")
# -

scene = load_scene(SCENE, [f"method.fe.mesh_size={MESH_SIZE}", f"method.fe.degree={DEGREE}", f"time.T={T}",
                           "method.name=fe", "shape.kind=polygon", f"shape.file={SHAPE}"])
stepper = make_stepper(scene)
summary = run(scene, stepper, OUT)

# ## What we got
# The paper reports the area, perimeter and velocity after 50000 FD steps
# (t = 0.556); the same quantities from the FE run:

print(f"t = {summary['t']:.4f}: area {summary['area']:.5f}, perimeter {summary['perimeter']:.5f}, "
      f"vx {summary['vx']:.5f}, vy {summary['vy']:.2e} in {summary['steps']} steps, {summary['wall_time_s']:.1f} s")
print("time per stage (s):", {k: round(v, 3) for k, v in summary["stage_times_s"].items()})
print(f"open {OUT}/boundary.pvd and {OUT}/fields/ in ParaView; plot: {summary['png']}")
