r"""The FE moving-boundary solver as a :class:`fem_cell.timeloop.Stepper`: :class:`FEStepper`.

b on a cell mesh that follows the boundary, the boundary as the zero level set of psi on a
background grid. One step from the :class:`~fem_cell.fe.state.FEState` at ``t^n``::

    boundary        the zero contour of psi^n and its spline                 fe.stages.cell_boundary
    coupling        (method.fe.coupling, fe.coupling) the stages of the step:
                    mesh motion or a new mesh, the transfer of b, the b solve, its flux, the
                    boundary speed, its extension to the grid, the transport and curvature
                    motion of psi (second order: predictor and corrector)
    reinitialise    every J steps                                            fe.stages.reinitialise
    accept          the step's rates and balances; b's levels advanced; the next state
    follow          with grid.follow: the grid shifted by whole cells to the cell

and, after a step, the diagnostics row (fe.stages.diagnostics_row). The defaults are those of
:data:`fem_cell.scene.SCHEMA`: coupling ``"second"`` (Heun for the whole step, b by BDF2 on the
predicted domain), the mesh moved with the boundary (``mesh_motion = "ale"``; a new gmsh mesh only
when it has drifted too far), WENO5 transport and the semi-implicit fourth-order curvature step.

Without the ``"flux"`` term b is not solved at all (no mesh, no Newton): the boundary fields come
from the spline fitted to the contour. The remeshing itself costs ``O(h^{p+1} / dt)``
(``docs/fe_solver.md``).
"""

from __future__ import annotations

import logging
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import SolverFailure
from ..levelset.distance import signed_distance
from ..levelset.grid import Grid
from ..levelset.window import recenter
from ..model import protrusion_coefficients
from ..scene import Scene, check_fe_mesh_size
from ..shapes import polygon_centroid, polygon_perimeter
from ..stages import StageTimer
from . import checkpoint
from .actin import ActinSolver
from .boundary import boundary_geometry, cell_contour
from .coupling import COUPLING_STEPS, Step, check_finite
from .meshing import CONTOUR_THIN, ResampledBoundary, resample_polygon
from .motion import REINIT_BAND, LevelSetMotion
from .options import COUPLINGS, FEOptions
from .stages import CellBoundary, CellMeshes, Stages, diagnostics_row, record_step, reinitialise, spline_of
from .state import FEState, StepRecord

__all__ = ["FEStepper", "FEOptions", "FEState", "StepRecord", "load_stepper", "boundary_geometry", "STAGES",
           "COUPLINGS"]

log = logging.getLogger(__name__)

#: Stages timed by :meth:`FEStepper.stage_times`.
STAGES = ("contour", "mesh", "transfer", "newton", "flux", "boundary", "extension", "eno", "reinit", "output",
          "diagnostics")


class FEStepper:
    """Finite elements for b on a mesh that follows the boundary (moved, or remeshed), a level set for the boundary.

    Parameters
    ----------
    scene : Scene
        ``[method.fe]`` keys (:class:`FEOptions`).

    Attributes
    ----------
    state : FEState
        The solver's state at :attr:`t` (replaced by each step).
    stages : Stages
        What the stages share: the model, the options, the b solver, its meshes, the level-set motion.
    solver : ActinSolver or None
        The b solver (``None`` without the flux term).
    """

    name = "fe"

    def __init__(self, scene: Scene):
        self.scene = scene
        self.params = p = scene.params
        self.opts = o = FEOptions.from_scene(scene)
        self.velocity_lag = 1
        self.follow = bool(scene["grid.follow"])
        check_fe_mesh_size(scene)
        grid = Grid.from_extent(scene.extent, scene.h)
        lim = REINIT_BAND * grid.h
        self.state = FEState(grid=grid, psi=np.clip(signed_distance(grid, scene.polygon), -lim, lim), t=0.0,
                             steps=0, mesh_size=o.mesh_size)
        timer = StageTimer(STAGES)
        solver = meshes = None
        if p.solves_b:
            solver = ActinSolver(p, degree=o.degree, scheme=o.b_scheme, rtol=o.newton_rtol, max_it=o.newton_max_it,
                                 outside=o.outside, transfer_rule=o.transfer,
                                 ale=o.effective_mesh_motion == "ale")
            meshes = CellMeshes(solver, o, timer)
        motion = LevelSetMotion(p, o.semi_implicit, o.transport, o.extension, o.curvature_order)
        self.stages = Stages(p, o, solver, meshes, motion, timer)
        self._couple = COUPLING_STEPS[o.coupling]
        # the contour (and its spline) of the state's psi: the array itself is the key, not its id, which a
        # later array may reuse once psi is freed
        self._outline: tuple[NDArray[np.float64], NDArray[np.float64], ResampledBoundary | None] | None = None
        self._out_pvd = None

    # --- the state's parts under their Stepper names ------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.state.t

    @property
    def steps(self) -> int:
        return self.state.steps

    @property
    def grid(self) -> Grid:
        return self.state.grid

    @property
    def psi(self) -> NDArray[np.float64]:
        """The level set at :attr:`t`."""
        return self.state.psi

    @property
    def h(self) -> float:
        return self.state.grid.h

    @property
    def record(self) -> StepRecord | None:
        """The last accepted step."""
        return self.state.record

    @property
    def solver(self) -> ActinSolver | None:
        return self.stages.solver

    @property
    def mesh_motion(self) -> str:
        """The mesh motion in effect (curved meshes are remeshed every step)."""
        return self.opts.effective_mesh_motion

    @property
    def remesh_count(self) -> int:
        """gmsh meshes made so far (every step with ``"remesh"``)."""
        return self.stages.meshes.count if self.stages.meshes is not None else 0

    # --- Stepper protocol -------------------------------------------------------------------------------------
    def suggested_dt(self) -> float:
        """``cfl h / max|V|`` with ``max|V|`` estimated from the initial shape.

        ``|A| + |B|`` of the protrusion at the initial perimeter, plus 1 as an
        allowance for ``|grad b|`` (about 0.25 at the paper's parameters);
        with the explicit curvature option also ``dt <= h^2 / (4 C2)``.
        :meth:`advance` halves a step whose actual speed needs it.
        """
        p, o, h = self.params, self.opts, self.h
        P = polygon_perimeter(self.scene.polygon)
        a, b = protrusion_coefficients(p, P)
        vmax = abs(a) + abs(b) + (1.0 if p.solves_b else 0.0)
        if "curvature" in p.terms:
            vmax += 0.0 if o.semi_implicit else p.C2 / max(P / (2 * math.pi), h)
        dt = o.cfl * h / max(vmax, 1e-12)
        if not o.semi_implicit and "curvature" in p.terms and p.C2 > 0:
            dt = min(dt, h**2 / (4.0 * p.C2))
        return dt

    def advance(self, dt: float) -> float:
        """One step of at most ``dt``; returns the step taken."""
        s = self.state
        if not (dt > 0 and math.isfinite(dt)):
            raise SolverFailure(f"fe: time step {dt!r} is not a positive number", t=s.t, step=s.steps)
        step = self._couple(self.stages, s, self._cell_boundary(timed=True), dt)
        check_finite(step.psi, s, step.dt)
        psi = reinitialise(self.stages, step.psi, s.h, s.steps + 1)
        self.state = self._follow(self.accept(s, step, psi))
        return step.dt

    def accept(self, state: FEState, step: Step, psi: NDArray[np.float64]) -> FEState:
        """The state after ``step`` from ``state`` (psi^{n+1} reinitialised: ``psi``); b's levels advanced."""
        record, mesh_prev = record_step(self.stages, state, step.rates)
        if self.solver is not None:
            self.solver.advance_levels()
        self._outline = None
        return replace(state, psi=psi, t=state.t + step.dt, steps=state.steps + 1, dt_cap=step.dt_cap,
                       mesh_contour=step.rates.contour, record=record, mesh_prev=mesh_prev,
                       flux_start=step.flux_end if step.flux_end is not None else state.flux_start)

    def _follow(self, state: FEState) -> FEState:
        """With ``grid.follow``: the grid shifted by whole cells to the contour's centroid."""
        if not self.follow:
            return state
        xc, yc = polygon_centroid(cell_contour(state.psi, state.grid, state.t, state.steps, self.opts.contour))
        grid, (psi,), shift = recenter(state.grid, state.psi, centroid=(xc, yc))
        if shift != (0, 0):  # the entering nodes carry their distance to the contour: clamped like the rest
            lim = REINIT_BAND * grid.h
            np.clip(psi, -lim, lim, out=psi)
        return replace(state, grid=grid, psi=psi)

    def diagnostics(self) -> dict[str, float]:
        """Area, perimeter and centroid of the boundary spline of psi's zero contour at :attr:`t`, and the balances.

        Extra keys: ``area_subcell`` (from psi), ``dt``, ``cells``,
        ``newton_its``, ``mass`` (integral of b on the mesh), ``flux_integral``
        (integral of |grad b| ds), ``maxV``, and the residuals of the two
        exact identities ``area_balance = dA/dt - area_rate(P, flux)``
        (dA/dt from consecutive contour areas) and ``mass_balance = dM/dt -
        mass_rate(flux, dA_mesh/dt, M)`` (consecutive b solves and mesh
        areas), plus ``transfer_excess`` (mass the last transfer changed beyond
        ``b0 dA``).
        """
        with self.stages.timer("diagnostics"):
            d, prev = diagnostics_row(self.state, self._cell_boundary(timed=False).spline)
            self.state = replace(self.state, diag_prev=prev)
        return d

    def boundary(self) -> NDArray[np.float64]:
        """The zero contour of psi, ``(N, 2)``, counter-clockwise."""
        return self._contour()

    def write_fields(self, out_dir: Path, index: int) -> list[Path]:
        """``fe_psi_NNNN.vti`` (psi) and b on its mesh in ``fe_b/`` (DOLFINx ``VTKFile``, one per output).

        Collections ``fe_psi.pvd`` and ``fe_b.pvd`` list them by time (b is
        on the mesh of the domain it was solved on, one step behind psi).
        """
        from ..io import PVDCollection, write_image_vti

        with self.stages.timer("output"):
            out_dir = Path(out_dir)
            if self._out_pvd is None or self._out_pvd[0] != out_dir:
                # index > 0: continue the collections (a resumed run: the time loop rebuilt them to its checkpoint)
                self._out_pvd = (out_dir, PVDCollection(out_dir / "fe_psi.pvd", append=index > 0),
                                 PVDCollection(out_dir / "fe_b.pvd", append=index > 0))
            _, pvd_psi, pvd_b = self._out_pvd
            files = []
            f = write_image_vti(out_dir / f"fe_psi_{index:04d}.vti", (self.grid.x0, self.grid.y0), self.h,
                                {"psi": self.psi})
            pvd_psi.add(self.t, f)
            files.append(f)
            if self.solver is not None and self.solver.cell_mesh is not None:
                from .output import write_function_vtk

                fb = write_function_vtk(out_dir / "fe_b", f"b_{index:04d}", self.solver.b, self.t)
                pvd_b.add(self.t, fb)
                files.append(fb)
        return files

    def stage_times(self) -> dict[str, float]:
        """Seconds spent per stage so far."""
        return self.stages.timer.times()

    def save_state(self, path: Path) -> None:
        """The state and b's levels with their mesh, as :func:`fem_cell.fe.checkpoint.save` writes them (npz)."""
        checkpoint.save(Path(path), self.state, self.solver, self.stages.meshes)

    def load_state(self, path: Path) -> None:
        """Restore a state written by :meth:`save_state` (:func:`fem_cell.fe.checkpoint.load`).

        The checkpoint's grid must be the scene's (the same spacing and node
        counts; with ``grid.follow`` shifted by whole cells), else
        :class:`~fem_cell.errors.SceneError`.
        """
        self.state = checkpoint.load(Path(path), self.state, self.stages, self.follow)
        self._outline = None

    # --- the boundary of the state, computed once per psi -----------------------------------------------------
    def _contour(self) -> NDArray[np.float64]:
        s = self.state
        if self._outline is None or self._outline[0] is not s.psi:
            self._outline = (s.psi, cell_contour(s.psi, s.grid, s.t, s.steps, self.opts.contour), None)
        return self._outline[1]

    def _cell_boundary(self, timed: bool) -> CellBoundary:
        """psi's contour and its spline at the mesh size (kept for the next step); ``timed``: as the stages
        "contour" and "mesh" (the diagnostics time their own)."""
        if timed:
            with self.stages.timer("contour"):
                contour = self._contour()
        else:
            contour = self._contour()
        psi, _, spline = self._outline
        if spline is None:
            spline = (spline_of(self.stages, contour, self.state.mesh_size, self.state.h) if timed else
                      resample_polygon(contour, self.state.mesh_size, thin=CONTOUR_THIN * self.state.h))
            self._outline = (psi, contour, spline)
        return CellBoundary(contour, spline)


def load_stepper(scene: Scene, path: Path) -> FEStepper:
    """An FE stepper for ``scene`` restored from a checkpoint written by :meth:`FEStepper.save_state`."""
    st = FEStepper(scene)
    st.load_state(path)
    return st
