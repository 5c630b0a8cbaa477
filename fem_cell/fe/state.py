r"""The state of the FE solver between two steps: :class:`FEState`.

A step is a function of the state: the coupling (:mod:`fem_cell.fe.coupling`) computes the next
psi, the step size and what the step did from an :class:`FEState` without changing it, and the
stepper replaces the state by the next one when it accepts the step. The background grid and the
mesh size are part of the state, not of the stepper, so that a run may re-choose either.

What the state does not hold is the b side: the levels ``b^n, b^{n-1}`` of b, the cell mesh they
live on and the moving mesh are DOLFINx objects, kept in place by the b solver
(:class:`~fem_cell.fe.actin.ActinSolver`) and the :class:`~fem_cell.fe.stages.CellMeshes` around
it. A trial step moves or replaces the mesh and solves for b on it; only the acceptance
(``ActinSolver.advance_levels``) changes the levels a later trial starts from.
:mod:`fem_cell.fe.checkpoint` saves both sides.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..levelset.grid import Grid
from .boundary import BoundaryValues

__all__ = ["FEState", "FluxAtStart", "StepRecord"]


class FluxAtStart(NamedTuple):
    """|grad b| of the last accepted b on the boundary of its mesh (the speed at the start of a step).

    Attributes
    ----------
    values : BoundaryValues
        ``|grad b|`` at the mesh's boundary points.
    abs_integral : float
        ``integral of |grad b| ds`` on that boundary.
    """

    values: BoundaryValues
    abs_integral: float


@dataclass(frozen=True, eq=False)
class StepRecord:
    """What the last accepted step did (the extra columns of :meth:`FEStepper.diagnostics`).

    Attributes
    ----------
    dt : float
        The step taken.
    maxV : float
        ``max |V_n|`` over the boundary speeds of the step (both stages for the second-order coupling).
    area_rate : float
        The exact ``dA/dt`` of :func:`fem_cell.model.area_rate` at that speed (averaged over the stages).
    mesh_contour : (N, 2) ndarray
        The zero contour the step's cell mesh was placed on.
    flux_integral, mass, cells, newton_its, mass_balance, transfer_excess : float or int or None
        The b solve's figures (``None`` without the flux term, or before there are two to compare).
    """

    dt: float
    maxV: float
    area_rate: float
    mesh_contour: NDArray[np.float64]
    flux_integral: float | None = None
    mass: float | None = None
    cells: int | None = None
    newton_its: int | None = None
    mass_balance: float | None = None
    transfer_excess: float | None = None


@dataclass(frozen=True, eq=False)
class FEState:
    """The FE solver's state at time :attr:`t` (replaced, never changed, by a step).

    Attributes
    ----------
    grid : Grid
        The background grid of the level set (shifted by whole cells with ``grid.follow``).
    psi : (nx, ny) ndarray
        The level set at :attr:`t`; its zero contour is the cell boundary.
    t : float
    steps : int
        Steps taken.
    mesh_size : float
        The target triangle size of the cell meshes made from now on.
    dt_cap : float
        The CFL limit of the last accepted step's speed: the next step starts at most there
        (:class:`~fem_cell.fe.timestep.StepControl`).
    mesh_contour : (N, 2) ndarray
        The zero contour b's current mesh was placed on (empty before the first mesh).
    flux_start : FluxAtStart or None
        ``|grad b|`` of the last accepted b: the flux in the speed at the start of the next step
        (the second-order coupling; ``None`` at ``t = 0``, where ``b = b0`` has no flux).
    record : StepRecord or None
        The last accepted step.
    mesh_prev : (float, float) or None
        ``(area, mass)`` of the last accepted b's mesh (the next step's mass balance).
    diag_prev : (float, float) or None
        ``(t, area)`` of the previous diagnostics row (its area balance).
    """

    grid: Grid
    psi: NDArray[np.float64]
    t: float
    steps: int
    mesh_size: float
    dt_cap: float = math.inf
    mesh_contour: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))
    flux_start: FluxAtStart | None = None
    record: StepRecord | None = None
    mesh_prev: tuple[float, float] | None = None
    diag_prev: tuple[float, float] | None = None

    @property
    def h(self) -> float:
        """The grid spacing."""
        return self.grid.h
