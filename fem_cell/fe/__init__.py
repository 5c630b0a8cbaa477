"""The finite-element moving-boundary solver: ``fem-cell run SCENE --method fe``.

The stages of one step, one module each:

* :mod:`fem_cell.fe.boundary` -- the zero contour; points, phi, kappa, P and V_n on the boundary
* :mod:`fem_cell.fe.meshing`  -- boundary polygon (or a ``.geo`` file) -> gmsh mesh -> DOLFINx mesh
* :mod:`fem_cell.fe.ale`      -- the mesh moved with the boundary (``method.fe.mesh_motion = "ale"``)
* :mod:`fem_cell.fe.transfer` -- b^n (and b^{n-1}) from the old mesh onto the new one, continued outside it
* :mod:`fem_cell.fe.actin`    -- the Newton solve for b (transient and moving-frame steady)
* :mod:`fem_cell.fe.flux`     -- |grad b| on the boundary (variationally consistent residual flux)
* :mod:`fem_cell.fe.timestep` -- CFL limit, halvings, the cap from the previous step
* :mod:`fem_cell.fe.motion`   -- extension of V_n, transport and curvature motion of psi, reinitialisation

and how they make a step:

* :mod:`fem_cell.fe.stages`   -- each stage as a function with typed inputs and outputs
* :mod:`fem_cell.fe.coupling` -- the time coupling (``method.fe.coupling``: Lie, or Heun) that drives them
* :mod:`fem_cell.fe.state`    -- :class:`~fem_cell.fe.state.FEState`, the solver's state between steps
* :mod:`fem_cell.fe.checkpoint` -- the state and b's levels saved and restored
* :mod:`fem_cell.fe.options`  -- :class:`~fem_cell.fe.options.FEOptions`, the ``[method.fe]`` keys
* :mod:`fem_cell.fe.stepper`  -- :class:`FEStepper` (a ``timeloop.Stepper``): boundary, coupling, reinitialisation,
  acceptance, diagnostics

and around them:

* :mod:`fem_cell.fe.dolfinx_compat` -- the one adapter to DOLFINx's API across versions
* :mod:`fem_cell.fe.output`  -- b on its moving mesh for ParaView
* :mod:`fem_cell.fe.exact`   -- exact and reference solutions used to verify it
* :mod:`fem_cell.fe.verify`  -- the convergence studies of ``docs/fe_solver.md``
"""

from __future__ import annotations

# First: the adapter imports DOLFINx in the order its installation needs (dolfinx_solver first for the PyPI
# wheel; VTK (pyvista) before DOLFINx, which every FE module below imports: the other order makes VTK abort
# in std::regex (scalar bars) once both are loaded).
from . import dolfinx_compat  # noqa: F401, I001
from ..scene import Scene
from .stepper import FEStepper, load_stepper

__all__ = ["FEStepper", "make_stepper", "load_stepper"]


def make_stepper(scene: Scene) -> FEStepper:
    """The FE stepper for ``scene`` (what ``fem-cell run SCENE --method fe`` runs)."""
    return FEStepper(scene)
