r"""The stages of one FE step, each a function with typed inputs and outputs.

In the order a step runs them (:mod:`fem_cell.fe.coupling` drives them, :class:`FEStepper`
accepts the result)::

    cell_boundary   the zero contour of psi and its spline at the mesh size   fe.boundary, fe.meshing
    CellMeshes.place  mesh motion (mesh_motion "ale") or a new gmsh mesh,      fe.ale, fe.meshing,
                    then the transfer of b's levels onto it                    fe.transfer
    solve_b         b^{n+1} by Newton on the mesh                              fe.actin
    flux_at         |grad b| on the mesh boundary, read at the sample points   fe.flux, fe.boundary
    speed_at        V_n of the model at the sample points                      fe.boundary, model
    extend          V_n to the grid nodes of the band                          fe.motion
    (transport and curvature: LevelSetMotion.move / predict / correct)         fe.motion
    reinitialise    every J steps                                              fe.motion
    record_step     the step's rates and balances                              model
    diagnostics_row area, perimeter, centroid and the balances                 fe.meshing

Each stage adds its wall time to the :class:`~fem_cell.stages.StageTimer` of :class:`Stages`
under the names of :data:`fem_cell.fe.stepper.STAGES`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..levelset.geometry import area_subcell
from ..levelset.grid import Grid
from ..model import ModelParams, area_rate, mass_rate
from ..stages import StageTimer
from .actin import ActinSolver, NewtonInfo
from .ale import MovingMesh
from .boundary import BoundarySample, BoundarySpeed, boundary_speed, cell_contour, flux_on_boundary
from .flux import BoundaryFlux
from .meshing import CONTOUR_THIN, CellMesh, ResampledBoundary, boundary_moments, mesh_polygon, resample_polygon
from .motion import LevelSetMotion
from .options import MESH_BOUNDARY, MESH_SMOOTHING, FEOptions
from .state import FEState, StepRecord
from .transfer import TransferInfo

__all__ = ["Stages", "CellBoundary", "CellMeshes", "cell_boundary", "solve_b", "flux_at", "speed_at", "extend",
           "reinitialise", "StepRates", "record_step", "diagnostics_row", "spline_of"]

log = logging.getLogger(__name__)

class CellBoundary(NamedTuple):
    """The cell boundary of a level set.

    Attributes
    ----------
    contour : (N, 2) ndarray
        psi's zero contour, counter-clockwise (:func:`fem_cell.fe.boundary.cell_contour`).
    spline : ResampledBoundary
        Its periodic spline, resampled at the mesh size: what the mesh is placed on and the
        speed is sampled on.
    """

    contour: NDArray[np.float64]
    spline: ResampledBoundary


class CellMeshes:
    """The cell meshes b lives on: one mesh moved with the boundary, or a new gmsh mesh per step.

    Parameters
    ----------
    solver : ActinSolver
        The b solver whose mesh this places.
    opts : FEOptions
        ``degree``, ``curved`` and ``mesh_motion``.
    timer : StageTimer

    Attributes
    ----------
    motion : str
        The mesh motion in effect, ``"ale"`` or ``"remesh"`` (:attr:`FEOptions.effective_mesh_motion`).
    moving : MovingMesh or None
        The mesh that follows the boundary (``"ale"``), once there is one.
    moving_contour : (N, 2) ndarray or None
        The contour gmsh meshed it from (a checkpoint builds the same mesh from it).
    count : int
        gmsh meshes made so far.
    """

    def __init__(self, solver: ActinSolver, opts: FEOptions, timer: StageTimer):
        self.solver, self.opts, self.timer = solver, opts, timer
        self.motion = opts.effective_mesh_motion
        self.moving: MovingMesh | None = None
        self.moving_contour: NDArray[np.float64] | None = None
        self.count = 0

    def place(self, spline: ResampledBoundary, contour: NDArray[np.float64], mesh_size: float
              ) -> TransferInfo | None:
        """The solver's mesh on ``spline`` (of ``contour``): the moving mesh's nodes moved onto it while it
        stays within :class:`fem_cell.fe.ale.MeshBounds` (b keeps its nodal values: ``None``), else a new
        gmsh mesh of ``mesh_size`` with b's levels transferred onto it (its :class:`TransferInfo`)."""
        if self.moving is not None:
            with self.timer("mesh"):
                placed = self.moving.place(spline, self.solver.level_positions()[0])
            if placed is not None:
                self.solver.move_mesh(placed.cell_mesh, placed.x)
                return None
        cm = self.make(spline, mesh_size)
        with self.timer("transfer"):
            info = self.solver.set_mesh(cm)
        self.adopt(cm, contour)
        return info

    def make(self, spline: ResampledBoundary, mesh_size: float) -> CellMesh:
        """A gmsh mesh of ``spline`` at ``mesh_size`` (deterministic: the same spline gives the same mesh)."""
        o = self.opts
        with self.timer("mesh"):
            return mesh_polygon(spline, mesh_size, order=o.order, smoothing=MESH_SMOOTHING[o.order],
                                boundary=MESH_BOUNDARY)

    def adopt(self, cm: CellMesh, contour: NDArray[np.float64]) -> None:
        """Count a new gmsh mesh; with mesh motion ``"ale"`` it is the one that moves from now on."""
        self.count += 1
        if self.motion == "ale":
            with self.timer("mesh"):
                self.moving = MovingMesh(cm)
            self.moving_contour = contour


@dataclass(frozen=True)
class Stages:
    """What the stages share from step to step (nothing of it is the solver's state).

    Attributes
    ----------
    params : ModelParams
        The model: the boundary speed and the b equation.
    opts : FEOptions
    solver : ActinSolver or None
        The b solver (``None`` without the flux term: b is not solved).
    meshes : CellMeshes or None
        Its meshes (``None`` without the flux term).
    motion : LevelSetMotion
        Extension, transport, curvature motion and reinitialisation of psi.
    timer : StageTimer
    """

    params: ModelParams
    opts: FEOptions
    solver: ActinSolver | None
    meshes: CellMeshes | None
    motion: LevelSetMotion
    timer: StageTimer


def cell_boundary(st: Stages, psi: NDArray[np.float64], grid: Grid, mesh_size: float, t: float, step: int
                  ) -> CellBoundary:
    """psi's zero contour (``method.fe.contour``) and its spline at ``mesh_size``.

    ``t`` and ``step`` name the time in the :class:`~fem_cell.errors.SolverFailure` of a contour the
    mesh cannot follow (none, at the grid's edge, or split).
    """
    with st.timer("contour"):
        contour = cell_contour(psi, grid, t, step, st.opts.contour)
    return CellBoundary(contour, spline_of(st, contour, mesh_size, grid.h))


def spline_of(st: Stages, contour: NDArray[np.float64], mesh_size: float, h: float) -> ResampledBoundary:
    """The spline of a contour at ``mesh_size`` (vertices thinned at :data:`~fem_cell.fe.meshing.CONTOUR_THIN`
    grid cells)."""
    with st.timer("mesh"):
        return resample_polygon(contour, mesh_size, thin=CONTOUR_THIN * h)


def solve_b(st: Stages, dt: float, t: float) -> NewtonInfo:
    """b^{n+1} on the solver's current mesh by one implicit step of ``dt``; a failure is logged (the
    caller halves the step)."""
    with st.timer("newton"):
        newton = st.solver.step(dt)
    if not newton.converged:
        log.warning("fe: Newton %s after %d iterations at t = %.6g, dt = %.3g: halving dt", newton.reason,
                    newton.iterations, t, dt)
    return newton


def flux_at(st: Stages, sample: BoundarySample) -> tuple[BoundaryFlux, NDArray[np.float64]]:
    """The boundary flux |grad b| of the solved b, and its values at the sample points."""
    with st.timer("flux"):
        flux = st.solver.flux()
    return flux, flux_on_boundary(flux, sample)


def speed_at(st: Stages, sample: BoundarySample, psi: NDArray[np.float64], grid: Grid,
             grad_b: NDArray[np.float64] | None) -> BoundarySpeed:
    """The model's V_n at the sample points: phi and kappa from psi, P from the spline, ``|grad b|``."""
    with st.timer("boundary"):
        return boundary_speed(sample, psi, grid, st.params, grad_b, st.opts.semi_implicit)


def extend(st: Stages, grid: Grid, psi: NDArray[np.float64], speed: BoundarySpeed) -> NDArray[np.float64]:
    """The explicitly moved part of V_n extended to the grid nodes of psi's band (0 beyond)."""
    with st.timer("extension"):
        return st.motion.extend(grid, psi, speed.points, speed.V_explicit)


def reinitialise(st: Stages, psi: NDArray[np.float64], h: float, steps: int) -> NDArray[np.float64]:
    """psi reinitialised (``method.fe.reinit_area``) when ``steps`` is a multiple of ``reinit_every``."""
    if steps % st.opts.reinit_every:
        return psi
    with st.timer("reinit"):
        return st.motion.reinit(psi, h, st.opts.reinit_area)


class StepRates(NamedTuple):
    """What :func:`record_step` needs of a step: its size, speeds, b solve and mesh.

    Attributes
    ----------
    dt : float
    speed : BoundarySpeed
        The speed of the b stage (of psi^n with b^{n+1}, or of psi* with its b).
    start : (BoundarySpeed, float) or None
        The second-order coupling's speed at ``t^n`` and its flux integral (the rates average the two).
    newton : NewtonInfo or None
    flux : BoundaryFlux or None
    transfer : TransferInfo or None
        The transfer onto a new gmsh mesh (``None``: the mesh moved, or no b).
    contour : (N, 2) ndarray
        The contour the mesh was placed on.
    """

    dt: float
    speed: BoundarySpeed
    start: tuple[BoundarySpeed, float] | None
    newton: NewtonInfo | None
    flux: BoundaryFlux | None
    transfer: TransferInfo | None
    contour: NDArray[np.float64]


def record_step(st: Stages, state: FEState, step: StepRates) -> tuple[StepRecord, tuple[float, float] | None]:
    """The accepted step's :class:`StepRecord` and the ``(area, mass)`` of its mesh for the next balance."""
    p = st.params
    fl = step.flux
    flux_abs = fl.abs_integral if fl is not None else 0.0
    rate = area_rate(p, step.speed.perimeter, flux_abs)
    maxV = float(np.abs(step.speed.V).max())
    if step.start is not None:
        speed0, abs0 = step.start
        rate = 0.5 * (rate + area_rate(p, speed0.perimeter, abs0))
        maxV = max(maxV, float(np.abs(speed0.V).max()))
    b: dict = {}
    mesh_prev = state.mesh_prev
    if st.solver is not None:
        s = st.solver
        M, A = s.mass(), s.area
        b = dict(mass=M, cells=s.cell_mesh.num_cells, newton_its=step.newton.iterations)
        if mesh_prev is not None:
            A0, M0 = mesh_prev
            b["mass_balance"] = (M - M0) / step.dt - mass_rate(p, fl.integral, (A - A0) / step.dt, M)
        if step.transfer is not None:
            b["transfer_excess"] = step.transfer.excess(p.b0)
        mesh_prev = (A, M)
    rec = StepRecord(dt=step.dt, maxV=maxV, area_rate=rate, mesh_contour=step.contour,
                     flux_integral=flux_abs if fl is not None else None, **b)
    return rec, mesh_prev


def diagnostics_row(state: FEState, spline: ResampledBoundary) -> tuple[dict[str, float | None], tuple[float, float]]:
    """The diagnostics of :meth:`FEStepper.diagnostics` and the ``(t, area)`` the next row's balance needs.

    ``spline``: the boundary spline of ``state.psi`` (the domain the mesh is built on: the contour
    polygon's chords would cut a relative ``O((h kappa)^2)`` off the area).
    """
    area, xc, yc = boundary_moments(spline)
    d: dict[str, float | None] = {
        "area": area, "perimeter": spline.length, "xc": float(xc), "yc": float(yc),
        "area_subcell": area_subcell(state.psi, state.grid),
    }
    r = state.record
    for key in ("dt", "cells", "newton_its", "mass", "flux_integral", "maxV"):
        d[key] = getattr(r, key) if r is not None else None
    d["area_balance"] = None
    prev = state.diag_prev
    if prev is not None and state.t > prev[0] and r is not None:
        d["area_balance"] = (area - prev[1]) / (state.t - prev[0]) - r.area_rate
    d["mass_balance"] = r.mass_balance if r is not None else None
    d["transfer_excess"] = r.transfer_excess if r is not None else None
    return d, (state.t, area)
