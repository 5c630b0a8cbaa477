r"""The FE moving-boundary solver as a :class:`fem_cell.timeloop.Stepper`: :class:`FEStepper`.

One step from ``psi^n`` (background grid) and ``b^n`` (on the previous mesh), one module per stage::

    contour     zero contour of psi^n (one component, no hole, off the edge)   fe.boundary.cell_contour
    mesh        resampled at mesh_size on a periodic spline; the previous mesh's  fe.ale, fe.meshing
                nodes moved onto it (mesh_motion "ale"), or gmsh -> DOLFINx
    transfer    after a new gmsh mesh only: b^n (and b^{n-1} for BDF2) onto it   fe.transfer
    newton      b^{n+1}: backward Euler (or BDF2), b = b0 on dOmega^n           fe.actin
    flux        |grad b| at the boundary dofs (residual-based, lumped)          fe.flux
    boundary    points ~h apart on the boundary spline; |grad b| interpolated   fe.boundary
                there in arc length; phi, kappa from psi^n; P = spline length;
                V_n (model.normal_speed) and its explicitly moved part
    dt          CFL limit of this step's speed, halvings, cap for the next      fe.timestep
    extension   V to the grid nodes near the interface (closest point)          fe.motion
    eno         psi^{n+1}: Godunov ENO2 + Heun for V, then the semi-implicit     fe.motion
                curvature step (Lie splitting), or the full V explicitly
    reinit      every J steps                                                   fe.motion

Without the ``"flux"`` term b is not solved at all (no mesh, no Newton): the
boundary fields come from the spline fitted to the contour.

``method.fe.coupling = "first"``: ``b^{n+1}`` is solved on ``Omega^n`` and the
boundary then moves with the flux of ``b^{n+1}`` (a first-order splitting of
the geometry from b). ``"second"`` (the default): Heun's method for the whole step::

    V^n         at the boundary of psi^n, with |grad b^n| of the previous step's b (its boundary
                projected onto this one)                                        fe.boundary
    predictor   psi* = psi^n + dt E(psi^n; V^n) (semi-implicit curvature        fe.motion.predict
                preconditioner)
    mesh        of the zero contour of psi*; b^n, b^{n-1} transferred; b^{n+1} by BDF2 on it;
                its flux; V* at the boundary of psi*
    corrector   psi^{n+1} = psi^n + dt (E(psi^n; V^n) + E(psi*; V*)) / 2       fe.motion.correct

so b, the geometry it is solved on and the speed are all at the matching time
levels (one mesh and one Newton solve per step, as for "first"). The
remeshing itself costs ``O(h^{p+1} / dt)`` (``docs/fe_solver.md``).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import SceneError, SolverFailure
from ..levelset.distance import signed_distance
from ..levelset.geometry import area_subcell
from ..levelset.grid import Grid
from ..levelset.window import recenter
from ..model import area_rate, mass_rate, protrusion_coefficients
from ..scene import SCHEMA, Scene, check_fe_mesh_size, options_from_section
from ..shapes import polygon_centroid, polygon_perimeter
from ..stages import StageTimer
from .actin import ActinSolver, NewtonInfo
from .ale import MovingMesh
from .boundary import (BoundarySample, BoundarySpeed, BoundaryValues, boundary_geometry, boundary_speed, cell_contour,
                       flux_on_boundary, project_onto, sample_boundary)
from .flux import BoundaryFlux
from .meshing import ResampledBoundary, boundary_moments, mesh_polygon, resample_polygon
from .motion import REINIT_BAND, LevelSetMotion, Predicted
from .timestep import MAX_HALVINGS, StepControl
from .transfer import TransferInfo

__all__ = ["FEStepper", "FEOptions", "StepRecord", "load_stepper", "boundary_geometry", "STAGES", "COUPLINGS"]

log = logging.getLogger(__name__)

#: gmsh smoothing passes by geometry order: none for straight meshes (half of gmsh's time; smallest angle
#: 33 instead of 38 degrees), one for curved P2 meshes, whose pointwise flux needs it (docs/performance.md).
MESH_SMOOTHING = {1: 0, 2: 1}
#: How the stepper hands its polygons to gmsh: as a discrete curve (fewer API calls; docs/performance.md).
MESH_BOUNDARY = "discrete"

#: Stages timed by :meth:`FEStepper.stage_times`.
STAGES = ("contour", "mesh", "transfer", "newton", "flux", "boundary", "extension", "eno", "reinit", "output",
          "diagnostics")


@dataclass(frozen=True)
class FEOptions:
    """The ``[method.fe]`` settings; keys, defaults and bounds are those of :data:`fem_cell.scene.SCHEMA`."""

    mesh_size: float
    degree: int
    curved: bool
    time_scheme: str
    curvature: str
    cfl: float
    reinit_every: int
    newton_rtol: float
    newton_max_it: int
    coupling: str
    outside: str
    transfer: str
    mesh_motion: str
    transport: str
    extension: str
    contour: str
    reinit_area: str
    curvature_order: int

    @classmethod
    def from_scene(cls, scene: Scene) -> "FEOptions":
        """The options of a validated scene (the scene has checked types, choices and bounds)."""
        return options_from_section(cls, scene, "method.fe")

    @property
    def order(self) -> int:
        """Geometry order of the cell mesh (2: curved boundary cells)."""
        return 2 if self.curved else 1

    @property
    def semi_implicit(self) -> bool:
        """Whether the curvature term is moved by the semi-implicit step."""
        return self.curvature == "semi-implicit"

    @property
    def b_scheme(self) -> str:
        """The time scheme of b: ``time_scheme``, or BDF2 with the second-order coupling."""
        return "bdf2" if self.coupling == "second" else self.time_scheme


#: The time couplings of the step (``method.fe.coupling``).
COUPLINGS = SCHEMA["method.fe"]["coupling"].choices


class Trial(NamedTuple):
    """One try of the boundary stages at a step size: the b solve and the speed it gives."""

    newton: NewtonInfo | None
    flux: BoundaryFlux | None
    speed: BoundarySpeed


class HeunTrial(NamedTuple):
    """One try of the second-order step at a step size: predictor, b on the predicted domain, its speed."""

    predicted: Predicted
    contour: NDArray[np.float64]
    transfer: TransferInfo | None
    newton: NewtonInfo | None
    flux: BoundaryFlux | None
    speed: BoundarySpeed

    @property
    def vmax(self) -> float:
        return self.speed.vmax


class FluxAtStart(NamedTuple):
    """|grad b| of the last accepted b on the boundary of its mesh (the speed at the start of a step)."""

    values: BoundaryValues
    abs_integral: float


@dataclass
class StepRecord:
    """What the last accepted step did (the extra columns of :meth:`FEStepper.diagnostics`)."""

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


class FEStepper:
    """Finite elements for b on a mesh that follows the boundary (moved, or remeshed), a level set for the boundary.

    Parameters
    ----------
    scene : Scene
        ``[method.fe]`` keys (:class:`FEOptions`).

    Attributes
    ----------
    grid : Grid
    psi : (nx, ny) ndarray
        Level set at :attr:`t`.
    solver : ActinSolver or None
        The b solver (``None`` without the flux term).
    record : StepRecord or None
        The last accepted step.
    """

    name = "fe"

    def __init__(self, scene: Scene):
        self.scene = scene
        self.params = p = scene.params
        self.opts = o = FEOptions.from_scene(scene)
        self.grid = Grid.from_extent(scene.extent, scene.h)
        self.h = self.grid.h
        lim = REINIT_BAND * self.grid.h
        self.psi = np.clip(signed_distance(self.grid, scene.polygon), -lim, lim)
        self.t = 0.0
        self.steps = 0
        self.velocity_lag = 1
        self.follow = bool(scene["grid.follow"])
        check_fe_mesh_size(scene)
        #: the mesh motion in effect: curved meshes are remeshed every step (their boundary edges are arcs)
        self.mesh_motion = "remesh" if o.curved else o.mesh_motion
        self.solver = None
        if p.solves_b:
            self.solver = ActinSolver(p, degree=o.degree, scheme=o.b_scheme, rtol=o.newton_rtol,
                                      max_it=o.newton_max_it, outside=o.outside, transfer_rule=o.transfer,
                                      ale=self.mesh_motion == "ale")
        self._moving: MovingMesh | None = None  # the mesh that follows the boundary (mesh_motion "ale")
        self._moving_contour: NDArray[np.float64] | None = None  # the contour it was made from
        #: gmsh meshes made so far (every step with "remesh")
        self.remesh_count = 0
        self.timer = StageTimer(STAGES)
        self.control = StepControl(o.cfl, self.h)
        self.motion = LevelSetMotion(p, o.semi_implicit, o.transport, o.extension, o.curvature_order)
        self.record: StepRecord | None = None
        self._loaded_contour = np.zeros((0, 2))  # the mesh contour of a checkpoint (load_state)
        self._newton_last: NewtonInfo | None = None
        # (psi, its contour): the array itself, not its id, which a later array may reuse once psi is freed
        self._contour_cache: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        self._resampled_cache: tuple[NDArray[np.float64], ResampledBoundary] | None = None
        self._diag_prev: tuple[float, float] | None = None  # (t, area) of the previous diagnostics
        self._mesh_prev: tuple[float, float] | None = None  # (area, mass) of the previous accepted b
        self._flux_start: FluxAtStart | None = None  # b = b0 at t = 0 has no flux
        self._out_pvd = None

    # --- Stepper protocol -------------------------------------------------------------------------------------
    def suggested_dt(self) -> float:
        """``cfl h / max|V|`` with ``max|V|`` estimated from the initial shape.

        ``|A| + |B|`` of the protrusion at the initial perimeter, plus 1 as an
        allowance for ``|grad b|`` (about 0.25 at the paper's parameters);
        with the explicit curvature option also ``dt <= h^2 / (4 C2)``.
        :meth:`advance` halves a step whose actual speed needs it.
        """
        p, o = self.params, self.opts
        P = polygon_perimeter(self.scene.polygon)
        a, b = protrusion_coefficients(p, P)
        vmax = abs(a) + abs(b) + (1.0 if p.solves_b else 0.0)
        if "curvature" in p.terms:
            vmax += 0.0 if o.semi_implicit else p.C2 / max(P / (2 * math.pi), self.h)
        dt = o.cfl * self.h / max(vmax, 1e-12)
        if not o.semi_implicit and "curvature" in p.terms and p.C2 > 0:
            dt = min(dt, self.h**2 / (4.0 * p.C2))
        return dt

    def advance(self, dt: float) -> float:
        """One step of at most ``dt``; returns the step taken."""
        if not (dt > 0 and math.isfinite(dt)):
            raise SolverFailure(f"fe: time step {dt!r} is not a positive number", t=self.t, step=self.steps)
        timer = self.timer
        with timer("contour"):
            poly = self._contour()
        with timer("mesh"):
            rb = self._resampled(poly)
        sample = sample_boundary(rb, self.h)
        if self.opts.coupling == "second":
            step_dt, psi = self._heun_step(dt, sample)
        else:
            step_dt, psi = self._lie_step(dt, rb, sample, poly)
        self._check_finite(psi, step_dt)
        self.steps += 1
        if self.steps % self.opts.reinit_every == 0:
            with timer("reinit"):
                psi = self.motion.reinit(psi, self.h, self.opts.reinit_area)
        if self.solver is not None:
            self.solver.advance_levels()
        self.psi = psi
        self.t += step_dt
        self._contour_cache = None
        if self.follow:
            self._recenter()
        return step_dt

    def _lie_step(self, dt: float, rb: ResampledBoundary, sample: BoundarySample, poly: NDArray[np.float64]
                  ) -> tuple[float, NDArray[np.float64]]:
        """First-order coupling: b on the mesh of psi^n, then psi moved with the speed it gives."""
        transfer = self._remesh(rb, poly)
        attempt = self.control.take(dt, lambda d: self._trial(sample, d), lambda tr: tr.speed.vmax, t=self.t)
        if attempt is None:
            self._newton_failed(dt)
        step_dt, trial = attempt
        with self.timer("extension"):
            Vg = self.motion.extend(self.grid, self.psi, trial.speed.points, trial.speed.V_explicit)
        with self.timer("eno"):
            psi = self.motion.move(self.grid, self.psi, Vg, step_dt)
        self._accept(trial.newton, trial.flux, trial.speed, transfer, step_dt, poly)
        return step_dt, psi

    def _heun_step(self, dt: float, sample: BoundarySample) -> tuple[float, NDArray[np.float64]]:
        """Second-order coupling: Heun's predictor-corrector for psi, b by BDF2 on the predicted domain."""
        grad_b = None
        if self.solver is not None:
            grad_b = (np.zeros(len(sample.points)) if self._flux_start is None
                      else project_onto(self._flux_start.values, sample.points))
        with self.timer("boundary"):
            speed0 = boundary_speed(sample, self.psi, self.grid, self.params, grad_b, self.opts.semi_implicit)
        with self.timer("extension"):
            Vg0 = self.motion.extend(self.grid, self.psi, speed0.points, speed0.V_explicit)
        attempt = self.control.take(dt, lambda d: self._heun_trial(Vg0, d),
                                    lambda tr: max(tr.vmax, speed0.vmax), t=self.t)
        if attempt is None:
            self._newton_failed(dt)
        step_dt, trial = attempt
        with self.timer("extension"):
            Vg1 = self.motion.extend(self.grid, trial.predicted.psi, trial.speed.points, trial.speed.V_explicit)
        with self.timer("eno"):
            psi = self.motion.correct(self.grid, self.psi, trial.predicted, Vg1)
        start_abs = self._flux_start.abs_integral if self._flux_start is not None else 0.0
        self._accept(trial.newton, trial.flux, trial.speed, trial.transfer, step_dt, trial.contour,
                     start=(speed0, start_abs))
        if trial.flux is not None:
            self._flux_start = FluxAtStart(BoundaryValues(trial.flux.points, trial.flux.grad_b),
                                           trial.flux.abs_integral)
        return step_dt, psi

    def _heun_trial(self, Vg0: NDArray[np.float64], dt: float) -> HeunTrial | None:
        """Predictor, mesh of psi*, BDF2 for b there, V* at its boundary; ``None`` when Newton fails."""
        timer = self.timer
        with timer("eno"):
            pred = self.motion.predict(self.grid, self.psi, Vg0, dt)
        self._check_finite(pred.psi, dt)
        with timer("contour"):
            poly = cell_contour(pred.psi, self.grid, self.t + dt, self.steps + 1, self.opts.contour)
        with timer("mesh"):
            rb = resample_polygon(poly, self.opts.mesh_size, thin=0.25 * self.h)
        sample = sample_boundary(rb, self.h)
        transfer = self._remesh(rb, poly)
        newton = flux = grad_b = None
        if self.solver is not None:
            with timer("newton"):
                newton = self._newton_last = self.solver.step(dt)
            if not newton.converged:
                log.warning("fe: Newton %s after %d iterations at t = %.6g, dt = %.3g: halving dt", newton.reason,
                            newton.iterations, self.t, dt)
                return None
            with timer("flux"):
                flux = self.solver.flux()
            grad_b = flux_on_boundary(flux, sample)
        with timer("boundary"):
            speed = boundary_speed(sample, pred.psi, self.grid, self.params, grad_b, self.opts.semi_implicit)
        return HeunTrial(pred, poly, transfer, newton, flux, speed)

    def _newton_failed(self, dt: float) -> None:
        raise SolverFailure(
            f"fe: Newton did not converge at t = {self.t:.6g} (step {self.steps + 1}) even after {MAX_HALVINGS} "
            f"halvings of dt = {dt:.4g} (last: {self._newton_last}); reduce time.dt or refine "
            "method.fe.mesh_size", t=self.t, step=self.steps)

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
        with self.timer("diagnostics"):
            # the domain the mesh is built on: the boundary spline (the contour polygon's chords would cut a
            # relative O((h kappa)^2) off the area)
            rb = self._resampled(self._contour())
            area, xc, yc = boundary_moments(rb)
            d: dict[str, float | None] = {
                "area": area, "perimeter": rb.length, "xc": float(xc), "yc": float(yc),
                "area_subcell": area_subcell(self.psi, self.grid),
            }
            r = self.record
            for key in ("dt", "cells", "newton_its", "mass", "flux_integral", "maxV"):
                d[key] = getattr(r, key) if r is not None else None
            d["area_balance"] = None
            if self._diag_prev is not None and self.t > self._diag_prev[0] and r is not None:
                dA = (area - self._diag_prev[1]) / (self.t - self._diag_prev[0])
                d["area_balance"] = dA - r.area_rate
            d["mass_balance"] = r.mass_balance if r is not None else None
            d["transfer_excess"] = r.transfer_excess if r is not None else None
            self._diag_prev = (self.t, area)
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

        with self.timer("output"):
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
        return self.timer.times()

    def save_state(self, path: Path) -> None:
        """psi, grid, t, steps, and b with its dof coordinates and the contour its mesh came from (npz).

        Also what the next step and row build on: the step-size cap, the BDF2
        level ``b^{n-1}`` (on the same mesh) and its step, and the previous
        diagnostics and mesh balances, so that a resumed run repeats the
        uninterrupted one to the bit.
        """
        g = self.grid
        extra: dict[str, Any] = {}
        if self.solver is not None and self.solver.cell_mesh is not None:
            s = self.solver
            # the contour b's mesh came from: the last step's, or the checkpoint's before the first step of a resume
            contour = self.record.mesh_contour if self.record is not None else self._loaded_contour
            extra = dict(b=s.b1.x.array.copy(), b_dofs=s.V.tabulate_dof_coordinates()[:, :2], mesh_contour=contour,
                         b2=s.b2.x.array.copy(), have_b2=s._have_b2,
                         dt_prev=s.dt_prev if s.dt_prev is not None else math.nan)
            if self._moving is not None:
                # the moving mesh: the contour gmsh meshed (deterministic, so the same mesh again) and the
                # node positions of the two levels
                x1, x2 = s.level_positions()
                extra.update(ale_contour=self._moving_contour, ale_x1=x1, ale_x2=x2)
            if self._flux_start is not None:
                fs = self._flux_start
                extra.update(flux_points=fs.values.points, flux_grad_b=fs.values.values,
                             flux_abs_integral=fs.abs_integral)
        np.savez(Path(path), psi=self.psi, t=self.t, steps=self.steps,
                 grid=np.array([g.x0, g.y0, g.h, g.nx, g.ny]), dt_cap=self.control.cap,
                 diag_prev=np.array(self._diag_prev if self._diag_prev else [], dtype=float),
                 mesh_prev=np.array(self._mesh_prev if self._mesh_prev else [], dtype=float), **extra)

    def load_state(self, path: Path) -> None:
        """Restore a state written by :meth:`save_state`: psi exactly, b by re-meshing the saved contour.

        The checkpoint's grid must be the scene's (the same spacing and node
        counts; with ``grid.follow`` shifted by whole cells), else
        :class:`~fem_cell.errors.SceneError`.
        """
        from scipy.spatial import cKDTree

        o = self.opts
        with np.load(Path(path)) as z:
            g = z["grid"]
            s0 = self.grid
            shift = (np.array([g[0] - s0.x0, g[1] - s0.y0]) / s0.h) if s0.h > 0 else np.zeros(2)
            same = (np.isclose(g[2], s0.h, rtol=1e-12, atol=0) and int(g[3]) == s0.nx and int(g[4]) == s0.ny
                    and (np.allclose(shift, np.round(shift), atol=1e-6) if self.follow else np.allclose(shift, 0)))
            if not same:
                raise SceneError(f"{path}: the checkpoint's grid {g.tolist()} (x0, y0, h, nx, ny) differs from the "
                                 f"scene's {[s0.x0, s0.y0, s0.h, s0.nx, s0.ny]}")
            self.grid = Grid(float(g[0]), float(g[1]), float(g[2]), int(g[3]), int(g[4]))
            self.psi = z["psi"].copy()
            self.t, self.steps = float(z["t"]), int(z["steps"])
            if "dt_cap" in z:
                self.control.cap = float(z["dt_cap"])
                self._diag_prev = tuple(float(x) for x in z["diag_prev"]) or None
                self._mesh_prev = tuple(float(x) for x in z["mesh_prev"]) or None
            if self.solver is not None and "b" in z and len(z["mesh_contour"]):
                s = self.solver
                self._loaded_contour = z["mesh_contour"].copy()
                ale = "ale_contour" in z and self.mesh_motion == "ale"
                contour = z["ale_contour"] if ale else z["mesh_contour"]
                rb = resample_polygon(contour, o.mesh_size, thin=0.25 * self.h)
                cm = mesh_polygon(rb, o.mesh_size, order=o.order, smoothing=MESH_SMOOTHING[o.order],
                                  boundary=MESH_BOUNDARY)
                s.set_mesh(cm)
                self._new_mesh(cm, contour.copy())
                if ale:
                    s.restore_positions(z["ale_x1"], z["ale_x2"])
                x = s.V.tabulate_dof_coordinates()[:, :2]
                dist, idx = cKDTree(z["b_dofs"]).query(x)
                s.b1.x.array[:] = z["b"][idx]
                s.b.x.array[:] = z["b"][idx]
                if "b2" in z:
                    s.b2.x.array[:] = z["b2"][idx]
                    s._have_b2 = bool(z["have_b2"])
                    s.dt_prev = None if math.isnan(float(z["dt_prev"])) else float(z["dt_prev"])
                s._flux = None  # b set by hand: a flux kept from before is not its
                if dist.max() > 1e-8:
                    log.warning("fe: resumed b by nearest dof (mesh differs by %.3g)", dist.max())
                if "flux_points" in z:
                    self._flux_start = FluxAtStart(BoundaryValues(z["flux_points"].copy(), z["flux_grad_b"].copy()),
                                                   float(z["flux_abs_integral"]))
        self._contour_cache = None

    # --- the stages -------------------------------------------------------------------------------------------
    def _contour(self) -> NDArray[np.float64]:
        if self._contour_cache is not None and self._contour_cache[0] is self.psi:
            return self._contour_cache[1]
        poly = cell_contour(self.psi, self.grid, self.t, self.steps, self.opts.contour)
        self._contour_cache = (self.psi, poly)
        self._resampled_cache = None
        return poly

    def _resampled(self, poly: NDArray[np.float64]) -> ResampledBoundary:
        """The boundary spline of psi's contour ``poly`` at the mesh size (the mesh's; kept for the next step)."""
        c = self._resampled_cache
        if c is not None and c[0] is poly:
            return c[1]
        rb = resample_polygon(poly, self.opts.mesh_size, thin=0.25 * self.h)
        self._resampled_cache = (poly, rb)
        return rb

    def _remesh(self, rb: ResampledBoundary, contour: NDArray[np.float64]) -> TransferInfo | None:
        """Mesh ``rb`` (the spline of ``contour``) and move b onto it (nothing without the flux term).

        With ``mesh_motion = "ale"`` the current mesh is moved onto ``rb`` instead, while it stays
        within :class:`fem_cell.fe.ale.MeshBounds`.
        """
        if self.solver is None:
            return None
        if self._moving is not None:
            with self.timer("mesh"):
                placed = self._moving.place(rb, self.solver.level_positions()[0])
            if placed is not None:
                self.solver.move_mesh(placed.cell_mesh, placed.x)
                return None
        with self.timer("mesh"):
            o = self.opts
            cm = mesh_polygon(rb, o.mesh_size, order=o.order, smoothing=MESH_SMOOTHING[o.order],
                              boundary=MESH_BOUNDARY)
        with self.timer("transfer"):
            info = self.solver.set_mesh(cm)
        self._new_mesh(cm, contour)
        return info

    def _new_mesh(self, cm, contour: NDArray[np.float64]) -> None:
        """Count a gmsh mesh; with mesh_motion "ale" it is the one that moves from now on (its contour is
        what a checkpoint needs to build it again)."""
        self.remesh_count += 1
        if self.mesh_motion == "ale":
            with self.timer("mesh"):
                self._moving = MovingMesh(cm)
            self._moving_contour = contour

    def _trial(self, sample, dt: float) -> Trial | None:
        """b step (if solved), its flux and V_n at the sample points; ``None`` when Newton fails."""
        newton = flux = grad_b = None
        if self.solver is not None:
            with self.timer("newton"):
                newton = self._newton_last = self.solver.step(dt)
            if not newton.converged:
                log.warning("fe: Newton %s after %d iterations at t = %.6g, dt = %.3g: halving dt", newton.reason,
                            newton.iterations, self.t, dt)
                return None
            with self.timer("flux"):
                flux = self.solver.flux()
            grad_b = flux_on_boundary(flux, sample)
        with self.timer("boundary"):
            speed = boundary_speed(sample, self.psi, self.grid, self.params, grad_b, self.opts.semi_implicit)
        return Trial(newton, flux, speed)

    def _check_finite(self, psi: NDArray[np.float64], dt: float) -> None:
        if not np.all(np.isfinite(psi)):
            raise SolverFailure(f"fe: the level set became non-finite at t = {self.t + dt:.6g} "
                                f"(step {self.steps + 1}); reduce time.dt (used {dt:.4g})",
                                t=self.t + dt, step=self.steps + 1)

    def _recenter(self) -> None:
        xc, yc = polygon_centroid(self._contour())
        self.grid, (self.psi,), shift = recenter(self.grid, self.psi, centroid=(xc, yc))
        if shift != (0, 0):  # the entering nodes carry their distance to the contour: clamped like the rest
            lim = REINIT_BAND * self.grid.h
            np.clip(self.psi, -lim, lim, out=self.psi)
        self._contour_cache = None

    def _accept(self, newton: NewtonInfo | None, fl: BoundaryFlux | None, speed: BoundarySpeed,
                transfer: TransferInfo | None, dt: float, contour: NDArray[np.float64],
                start: tuple[BoundarySpeed, float] | None = None) -> None:
        """Record the accepted step; ``start`` (the speed at t^n and its flux integral) for the Heun step,
        whose rates are the averages of the two stages."""
        p = self.params
        flux_abs = fl.abs_integral if fl is not None else 0.0
        rate = area_rate(p, speed.perimeter, flux_abs)
        maxV = float(np.abs(speed.V).max())
        if start is not None:
            rate = 0.5 * (rate + area_rate(p, start[0].perimeter, start[1]))
            maxV = max(maxV, float(np.abs(start[0].V).max()))
        rec = StepRecord(dt=dt, maxV=maxV, area_rate=rate, mesh_contour=contour,
                         flux_integral=flux_abs if fl is not None else None)
        if self.solver is not None:
            s = self.solver
            M, A = s.mass(), s.area
            rec.mass, rec.cells, rec.newton_its = M, s.cell_mesh.num_cells, newton.iterations
            if self._mesh_prev is not None:
                A0, M0 = self._mesh_prev
                rec.mass_balance = (M - M0) / dt - mass_rate(p, fl.integral, (A - A0) / dt, M)
            if transfer is not None:
                rec.transfer_excess = transfer.excess(p.b0)
            self._mesh_prev = (A, M)
        self.record = rec


def load_stepper(scene: Scene, path: Path) -> FEStepper:
    """An FE stepper for ``scene`` restored from a checkpoint written by :meth:`FEStepper.save_state`."""
    st = FEStepper(scene)
    st.load_state(path)
    return st
