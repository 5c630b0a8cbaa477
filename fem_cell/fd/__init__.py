"""The paper's own finite-difference method (section 3), the reference the FE solver is judged against.

* :mod:`fem_cell.fd.ftcs`      -- FTCS (3.1) for b with ghost values at the boundary
* :mod:`fem_cell.fd.gradb`     -- |grad b| by the paper's forward differences, extended outside the cell
* :mod:`fem_cell.fd.reference` -- the steady radial solution on a fixed disk (verification)
* :mod:`fem_cell.fd.stepper`   -- :class:`FDStepper`, one full paper step (a ``timeloop.Stepper``)
"""

from __future__ import annotations


from ..scene import Scene
from .stepper import FDStepper, load_stepper

__all__ = ["FDStepper", "make_stepper", "load_stepper"]


def make_stepper(scene: Scene) -> FDStepper:
    """The FD stepper for ``scene`` (what ``fem-cell run SCENE --method fd`` runs)."""
    return FDStepper(scene)
