r"""The traveling-domain solution of section 4: the cell that keeps its shape and moves in +x at speed k.

In the frame moving with the cell::

    f div(b grad b) + k b_x - gamma b = 0 in Omega,   b = b0 on dOmega,   k cos(phi) = V_n on dOmega

with ``V_n`` of :func:`fem_cell.model.normal_speed` (``kappa = dphi/ds``).
The solution is the fixed point of the map ``T: g -> |grad b|(phi)``
(:mod:`.fixedpoint`), one application of which is a shape step
(:mod:`.shooting`, the ODE (4.3) for ``(s0, k)``), a field step
(:mod:`.fieldstep`, DOLFINx Newton on a gmsh mesh) and a smooth fit
(:mod:`.fits`).

Modules
-------
settings          -- TravelingSettings (defaults from the scene schema), settings_from_scene, named constants
shooting          -- the shape step: (4.3) by solve_ivp + root, from a quadrature-form initial guess
fieldstep         -- mesh the shape, solve for b, boundary flux (consistent FE flux or the paper's (b0 - b(Q))/h)
fits              -- degree-12 polynomial with the shift (4.4); cosine series
fixedpoint        -- iterate (paper mode / fixed-point mode), TravelingResult
parametrisation   -- the unknowns of the fixed point (ShapeParametrisation; NormalAngle: cosine series of g(phi))
fixedpoint_map    -- FixedPointMap: a -> T_h(a) on a mesh frozen per solve
newton            -- Newton on a = T_h(a) with a difference Jacobian; the first point of a branch
continuation      -- natural-parameter continuation (secant predictor, step halving), for any corrector
branch            -- the branch as data: its parameter, targets, points, end reasons
branch_solver     -- continue_branch: the fixed point of T_h followed in a model parameter
moving_frame      -- MovingFrameProblem: the time-dependent problem linearised in the moving frame
modes, classify   -- Mode and Spectrum; the Fourier label of each eigenpair
stability         -- the eigen-solve, the stability of one traveling domain or of every branch point
output, branch_output, stability_output -- the files (CSV, JSON, PNG, XDMF/VTK) of each command
run               -- the commands: run_traveling, run_stability, run_continuation
branch_figure     -- the docs figure of branches, read back from their folders (``python -m``)
convergence, stability_check -- mesh-convergence and FE cross-check studies (``python -m``)
"""

from __future__ import annotations

from .fixedpoint import TravelingResult, iterate, paper_initial_g
from .run import run_traveling
from .settings import MODES, TravelingSettings, settings_from_scene
from .shooting import TravelingShape, circle_solution, solve_shape

__all__ = ["run_traveling", "settings_from_scene", "iterate", "TravelingSettings", "TravelingResult",
           "TravelingShape", "solve_shape", "circle_solution", "paper_initial_g", "MODES"]
