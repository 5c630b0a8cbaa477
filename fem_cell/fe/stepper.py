r"""The FE moving-boundary solver as a :class:`fem_cell.timeloop.Stepper`: :class:`FEStepper`.

One step from ``psi^n`` (background grid) and ``b^n`` (on the previous mesh)::

    contour     zero contour of psi^n (one component, no hole, off the edge)   levelset.contour
    mesh        resampled at mesh_size on a periodic spline -> gmsh -> DOLFINx  remesh.mesh_polygon
    transfer    b^n (and b^{n-1} for BDF2) onto the new mesh, b0 outside        actin.ActinSolver.set_mesh
    newton      b^{n+1}: backward Euler (or BDF2), b = b0 on dOmega^n           actin.ActinSolver.step
    flux        |grad b| at the boundary dofs (residual-based, lumped)          boundary_flux
    boundary    points ~h apart on the boundary spline; |grad b| interpolated
                there in arc length; phi, kappa from psi^n (bilinear
                interpolation of the grid normals and curvature); P = spline length
    speed       V_rest = V_n without the curvature term                         model.normal_speed
    extension   V_rest to every grid node (closest point, constant along n)     levelset.extension
    eno         psi^{n+1}: Godunov ENO2 + Heun for V_rest, then the curvature   levelset.advect,
                motion by the semi-implicit step (Lie splitting)                levelset.curvature_si
                (or "explicit": full V_n extended, ENO2 + Heun)
    reinit      every J steps                                                   levelset.reinit

Without the ``"flux"`` term b is not solved at all (no mesh, no Newton): the
boundary fields come from the spline fitted to the contour.

``b^{n+1}`` is solved on ``Omega^n`` and the boundary then moves with the
flux of ``b^{n+1}`` (a first-order splitting of the geometry from b; the
remeshing itself costs ``O(h^{p+1} / dt)``, see ``docs/fe_solver.md``).

The time step: b is implicit, so only the level set limits dt: the
advective CFL of ``V_rest`` (curvature semi-implicit). :meth:`FEStepper.advance`
takes ``dt / 2^k`` when the CFL of this step's speed or the Newton solve
asks for it (a few halvings at most, then :class:`~fem_cell.errors.SolverFailure`).
"""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import map_coordinates

from .actin import ActinSolver
from ..errors import SceneError, SolverFailure
from ..levelset.advect import advect_normal
from ..levelset.contour import contour_set
from ..levelset.curvature_si import SemiImplicitCurvature
from ..levelset.distance import signed_distance
from ..levelset.extension import extend_from_boundary
from ..levelset.geometry import area_subcell, curvature, normals
from ..levelset.grid import Grid
from ..levelset.reinit import reinitialize
from ..levelset.window import recenter
from ..model import area_rate, mass_rate, normal_speed
from .meshing import mesh_polygon, resample_polygon
from ..scene import Scene
from ..shapes import polygon_area, polygon_centroid, polygon_perimeter

__all__ = ["FEStepper", "load_stepper", "boundary_geometry", "STAGES"]

log = logging.getLogger(__name__)

#: Stages timed by :meth:`FEStepper.stage_times`.
STAGES = ("contour", "mesh", "transfer", "newton", "flux", "extension", "eno", "reinit", "output", "diagnostics")

#: Largest number of dt halvings in one step (Newton failure or CFL excess).
MAX_HALVINGS = 6
#: Reinitialisation band (grid cells).
REINIT_BAND = 20.0
#: V is extended to the nodes within this many cells of the interface (0 beyond). The interface moves
#: at most cfl cells per step and psi is reinitialised every J steps, so the band edge never comes near it.
EXTENSION_BAND = 30.0


def boundary_geometry(psi: NDArray[np.float64], grid: Grid, points: NDArray[np.float64]
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Normal angle ``phi`` and curvature ``kappa`` of psi at boundary points.

    The grid normals (central differences) and curvature
    (:func:`fem_cell.levelset.geometry.curvature`) are interpolated
    bilinearly to the points; ``phi = atan2(n_y, n_x)`` of the interpolated
    normal (interpolating the angle itself would break at ``+-pi``). Second
    order for a smooth psi (tested in ``tests/test_fe_stepper.py``), and the
    same grid formulas as the FD reference.
    """
    coords = np.vstack([(points[:, 0] - grid.x0) / grid.h, (points[:, 1] - grid.y0) / grid.h])
    # Only the block of nodes around the points (plus 2 for the 3x3 stencils): the same values at the nodes
    # the interpolation reads as on the whole grid, at a fraction of the cost (the cell covers ~5% of it).
    lo = np.maximum(np.floor(coords.min(axis=1)).astype(int) - 2, 0)
    hi = np.minimum(np.floor(coords.max(axis=1)).astype(int) + 4, grid.shape)
    block = psi[lo[0]:hi[0], lo[1]:hi[1]]
    coords -= lo[:, None]
    nx_, ny_ = normals(block, grid.h)
    kap = curvature(block, grid.h)
    ax = map_coordinates(nx_, coords, order=1, mode="nearest")
    ay = map_coordinates(ny_, coords, order=1, mode="nearest")
    k = map_coordinates(kap, coords, order=1, mode="nearest")
    return np.arctan2(ay, ax), k


class FEStepper:
    """Remesh-every-step finite elements for b, ENO level set for the boundary.

    Parameters
    ----------
    scene : Scene
        ``[method.fe]`` keys: ``mesh_size``, ``degree``, ``curved``,
        ``time_scheme``, ``curvature``, ``cfl``, ``reinit_every``,
        ``newton_rtol``, ``newton_max_it``.

    Attributes
    ----------
    grid : Grid
    psi : (nx, ny) ndarray
        Level set at :attr:`t`.
    solver : ActinSolver or None
        The b solver (``None`` without the flux term).
    """

    name = "fe"

    def __init__(self, scene: Scene):
        self.scene = scene
        self.params = p = scene.params
        self.grid = Grid.from_extent(scene.extent, scene.h)
        self.h = self.grid.h
        lim = REINIT_BAND * self.grid.h
        self.psi = np.clip(signed_distance(self.grid, scene.polygon), -lim, lim)
        self.t = 0.0
        self.steps = 0
        self.velocity_lag = 1
        self.mesh_size = float(scene["method.fe.mesh_size"])
        self.degree = int(scene["method.fe.degree"])
        self.order = 2 if scene["method.fe.curved"] else 1
        self.curvature_mode = scene["method.fe.curvature"]
        self.cfl = float(scene["method.fe.cfl"])
        self.reinit_every = int(scene["method.fe.reinit_every"])
        self.follow = bool(scene["grid.follow"])
        if self.mesh_size > 0.25 * math.sqrt(max(polygon_area(scene.polygon), 0.0)):
            raise SceneError(f"{scene.source}: method.fe.mesh_size = {self.mesh_size:g} is too coarse for a cell "
                             f"of area {polygon_area(scene.polygon):.3g}: use at most a quarter of sqrt(area)")
        self.solver = None
        if p.solves_b:
            self.solver = ActinSolver(p, degree=self.degree, scheme=scene["method.fe.time_scheme"],
                                      rtol=scene["method.fe.newton_rtol"], max_it=scene["method.fe.newton_max_it"])
        self._times = {k: 0.0 for k in STAGES}
        self._si: dict[float, SemiImplicitCurvature] = {}
        self._contour_cache: tuple[int, NDArray[np.float64]] | None = None
        self._last: dict[str, Any] = {}
        self._diag_prev: tuple[float, float] | None = None  # (t, area) of the previous diagnostics
        self._mesh_prev: tuple[float, float] | None = None  # (area, mass) of the previous accepted b
        self._dt_cap = math.inf
        self._out_pvd = None

    # --- Stepper protocol -------------------------------------------------------------------------------------
    def suggested_dt(self) -> float:
        """``cfl h / max|V|`` with ``max|V|`` estimated from the initial shape.

        ``|A| + |B|`` of the protrusion at the initial perimeter, plus 1 as an
        allowance for ``|grad b|`` (about 0.25 at the paper's parameters);
        with the explicit curvature option also ``dt <= h^2 / (4 C2)``.
        :meth:`advance` halves a step whose actual speed needs it.
        """
        from ..model import protrusion_coefficients

        P = polygon_perimeter(self.scene.polygon)
        a, b = protrusion_coefficients(self.params, P)
        vmax = abs(a) + abs(b) + (1.0 if self.params.solves_b else 0.0)
        if "curvature" in self.params.terms:
            vmax += 0.0 if self.curvature_mode == "semi-implicit" else self.params.C2 / max(P / (2 * math.pi), self.h)
        dt = self.cfl * self.h / max(vmax, 1e-12)
        if self.curvature_mode == "explicit" and "curvature" in self.params.terms and self.params.C2 > 0:
            dt = min(dt, self.h**2 / (4.0 * self.params.C2))
        return dt

    def advance(self, dt: float) -> float:
        """One step of at most ``dt``; returns the step taken."""
        if not (dt > 0 and math.isfinite(dt)):
            raise SolverFailure(f"fe: time step {dt!r} is not a positive number", t=self.t, step=self.steps)
        clock = time.perf_counter
        T = self._times
        t0 = clock()
        poly = self._contour()
        t1 = clock()
        T["contour"] += t1 - t0
        transfer = None
        rb = resample_polygon(poly, self.mesh_size, thin=0.25 * self.h)
        if self.solver is not None:
            cm = mesh_polygon(rb, self.mesh_size, order=self.order)
            t2 = clock()
            T["mesh"] += t2 - t1
            transfer = self.solver.set_mesh(cm)
            T["transfer"] += clock() - t2
        # Start from the largest dt / 2^k the last step's speed allowed (saves a Newton solve per step).
        step_dt = dt
        while step_dt > self._dt_cap * (1.0 + 1e-9) and step_dt > dt / 2**MAX_HALVINGS:
            step_dt *= 0.5
        for attempt in range(MAX_HALVINGS + 1):
            fields = self._boundary_fields(rb, step_dt)
            if fields is None:  # Newton failed: halve
                step_dt *= 0.5
                continue
            vmax = float(np.abs(fields["V_move"]).max())
            limit = self.cfl * self.h / max(vmax, 1e-300)
            if step_dt > limit * (1.0 + 1e-9) and attempt < MAX_HALVINGS:
                while step_dt > limit * (1.0 + 1e-9):
                    step_dt *= 0.5
                log.info("fe: t = %.6g: max|V| = %.3g asks for dt <= %.3g, step halved to %.3g", self.t, vmax,
                         limit, step_dt)
                continue
            break
        else:
            info = self._last.get("newton")
            raise SolverFailure(
                f"fe: Newton did not converge at t = {self.t:.6g} (step {self.steps + 1}) even after {MAX_HALVINGS} "
                f"halvings of dt = {dt:.4g} (last: {info}); reduce time.dt or refine method.fe.mesh_size",
                t=self.t, step=self.steps)
        self._dt_cap = self.cfl * self.h / max(float(np.abs(fields["V_move"]).max()), 1e-300)
        t3 = clock()
        Vg = extend_from_boundary(self.grid, self.psi, fields["points"], fields["V_move"], band=EXTENSION_BAND,
                                  fill=0.0)
        t4 = clock()
        T["extension"] += t4 - t3
        psi = self._move(Vg, step_dt)
        t5 = clock()
        T["eno"] += t5 - t4
        if not np.all(np.isfinite(psi)):
            raise SolverFailure(f"fe: the level set became non-finite at t = {self.t + step_dt:.6g} "
                                f"(step {self.steps + 1}); reduce time.dt (used {step_dt:.4g})",
                                t=self.t + step_dt, step=self.steps + 1)
        self.steps += 1
        if self.steps % self.reinit_every == 0:
            psi = self._reinit(psi)
            T["reinit"] += clock() - t5
        # accept
        if self.solver is not None:
            self.solver.advance_levels()
        self._accept(fields, transfer, step_dt)
        self.psi = psi
        self.t += step_dt
        self._contour_cache = None
        if self.follow:
            xc, yc = polygon_centroid(self._contour())
            self.grid, (self.psi,), _ = recenter(self.grid, self.psi, centroid=(xc, yc))
            self._contour_cache = None
        return step_dt

    def diagnostics(self) -> dict[str, float]:
        """Area, perimeter and centroid of the zero-contour polygon of psi at :attr:`t`, and the balances.

        Extra keys: ``area_subcell`` (from psi), ``dt``, ``cells``,
        ``newton_its``, ``mass`` (integral of b on the mesh), ``flux_integral``
        (integral of |grad b| ds), ``maxV``, and the residuals of the two
        identities of issue 5: ``area_balance = dA/dt - area_rate(P, flux)``
        (dA/dt from consecutive contour areas) and ``mass_balance = dM/dt -
        mass_rate(flux, dA_mesh/dt, M)`` (consecutive b solves and mesh
        areas), plus ``transfer_excess`` (mass the last transfer changed beyond
        ``b0 dA``).
        """
        t0 = time.perf_counter()
        poly = self._contour()
        area = polygon_area(poly)
        xc, yc = polygon_centroid(poly)
        d: dict[str, float | None] = {
            "area": area, "perimeter": polygon_perimeter(poly), "xc": float(xc), "yc": float(yc),
            "area_subcell": area_subcell(self.psi, self.grid),
        }
        L = self._last
        d["dt"] = L.get("dt")
        d["cells"] = L.get("cells")
        d["newton_its"] = L.get("newton_its")
        d["mass"] = L.get("mass")
        d["flux_integral"] = L.get("flux_abs")
        d["maxV"] = L.get("maxV")
        d["area_balance"] = None
        if self._diag_prev is not None and self.t > self._diag_prev[0] and "area_rate" in L:
            dA = (area - self._diag_prev[1]) / (self.t - self._diag_prev[0])
            d["area_balance"] = dA - L["area_rate"]
        d["mass_balance"] = L.get("mass_balance")
        d["transfer_excess"] = L.get("transfer_excess")
        self._diag_prev = (self.t, area)
        self._times["diagnostics"] += time.perf_counter() - t0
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

        t0 = time.perf_counter()
        out_dir = Path(out_dir)
        if self._out_pvd is None or self._out_pvd[0] != out_dir:
            # index > 0: continue the collections (a resumed run; the time loop rebuilt them up to its checkpoint)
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
        self._times["output"] += time.perf_counter() - t0
        return files

    def stage_times(self) -> dict[str, float]:
        """Seconds spent per stage so far."""
        return dict(self._times)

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
            extra = dict(b=s.b1.x.array.copy(), b_dofs=s.V.tabulate_dof_coordinates()[:, :2],
                         mesh_contour=self._last.get("mesh_contour", np.zeros((0, 2))),
                         b2=s.b2.x.array.copy(), have_b2=s._have_b2,
                         dt_prev=s.dt_prev if s.dt_prev is not None else math.nan)
        np.savez(Path(path), psi=self.psi, t=self.t, steps=self.steps,
                 grid=np.array([g.x0, g.y0, g.h, g.nx, g.ny]), dt_cap=self._dt_cap,
                 diag_prev=np.array(self._diag_prev if self._diag_prev else [], dtype=float),
                 mesh_prev=np.array(self._mesh_prev if self._mesh_prev else [], dtype=float), **extra)

    def load_state(self, path: Path) -> None:
        """Restore a state written by :meth:`save_state`: psi exactly, b by re-meshing the saved contour.

        The checkpoint's grid must be the scene's (the same spacing and node
        counts; with ``grid.follow`` shifted by whole cells), else
        :class:`~fem_cell.errors.SceneError`.
        """
        from scipy.spatial import cKDTree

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
                self._dt_cap = float(z["dt_cap"])
                self._diag_prev = tuple(float(x) for x in z["diag_prev"]) or None
                self._mesh_prev = tuple(float(x) for x in z["mesh_prev"]) or None
            if self.solver is not None and "b" in z and len(z["mesh_contour"]):
                s = self.solver
                self._last["mesh_contour"] = z["mesh_contour"].copy()
                rb = resample_polygon(z["mesh_contour"], self.mesh_size, thin=0.25 * self.h)
                s.set_mesh(mesh_polygon(rb, self.mesh_size, order=self.order))
                x = s.V.tabulate_dof_coordinates()[:, :2]
                dist, idx = cKDTree(z["b_dofs"]).query(x)
                s.b1.x.array[:] = z["b"][idx]
                s.b.x.array[:] = z["b"][idx]
                if "b2" in z:
                    s.b2.x.array[:] = z["b2"][idx]
                    s._have_b2 = bool(z["have_b2"])
                    s.dt_prev = None if math.isnan(float(z["dt_prev"])) else float(z["dt_prev"])
                if dist.max() > 1e-8:
                    log.warning("fe: resumed b by nearest dof (mesh differs by %.3g)", dist.max())
        self._contour_cache = None

    # --- the step's pieces ------------------------------------------------------------------------------------
    def _contour(self) -> NDArray[np.float64]:
        if self._contour_cache is not None and self._contour_cache[0] == id(self.psi):
            return self._contour_cache[1]
        cs = contour_set(self.psi, self.grid)
        if not cs.polygons:
            raise SolverFailure(f"fe: the cell vanished (no zero contour) at t = {self.t:.6g}", t=self.t,
                                step=self.steps)
        if cs.touches_edge:
            raise SolverFailure(f"fe: the cell reached the edge of the grid at t = {self.t:.6g}; enlarge "
                                "grid.extent or set grid.follow = true", t=self.t, step=self.steps)
        if cs.n_components != 1 or cs.n_holes:
            raise SolverFailure(f"fe: the cell's boundary split into {cs.n_components} pieces with {cs.n_holes} "
                                f"hole(s) at t = {self.t:.6g} (step {self.steps}): a topology change the FE "
                                "mesh cannot follow", t=self.t, step=self.steps)
        poly = cs.polygons[0]
        self._contour_cache = (id(self.psi), poly)
        return poly

    def _boundary_fields(self, rb, dt: float) -> dict[str, Any] | None:
        """b step (if solved), |grad b|, phi, kappa, V at the boundary points; None when Newton fails."""
        clock = time.perf_counter
        p = self.params
        grad_b = None
        out: dict[str, Any] = {}
        if self.solver is not None:
            t0 = clock()
            info = self.solver.step(dt)
            self._times["newton"] += clock() - t0
            self._last["newton"] = info
            if not info.converged:
                log.warning("fe: Newton %s after %d iterations at t = %.6g, dt = %.3g: halving dt", info.reason,
                            info.iterations, self.t, dt)
                return None
            t1 = clock()
            fl = self.solver.flux()
            out.update(newton_its=info.iterations, flux=fl)
        else:
            t1 = clock()
            fl = None
        # V is evaluated at points about h apart on the boundary spline (not only at the mesh's boundary
        # dofs): the extension interpolates linearly between them, and a mesh-size spacing would put an
        # O(mesh_size^2) floor under the motion. |grad b| is interpolated periodically in arc length.
        L = rb.length
        n = max(len(rb.points), int(math.ceil(L / self.h)))
        s = np.arange(n) * (L / n)
        pts = rb.spline(s)
        if fl is not None:
            grad_b = np.interp(s, fl.arclength, fl.grad_b, period=L)
        phi, kappa = boundary_geometry(self.psi, self.grid, pts)
        P = L
        V_full = normal_speed(p, phi, kappa, P, grad_b)
        if self.curvature_mode == "semi-implicit":
            V_move = normal_speed(p, phi, np.zeros_like(kappa), P, grad_b)  # the curvature term is implicit
        else:
            V_move = V_full
        self._times["flux"] += clock() - t1
        out.update(points=pts, phi=phi, kappa=kappa, P=P, V_full=V_full, V_move=V_move, grad_b=grad_b)
        return out

    def _reinit(self, psi: NDArray[np.float64]) -> NDArray[np.float64]:
        """Reinitialise in the band, then clamp ``|psi| <= REINIT_BAND h`` beyond it.

        V is extended to a band only (:data:`EXTENSION_BAND`), so psi far
        from the interface does not move; the clamp keeps those stale values
        of the right sign and harmless when the interface comes near.
        """
        psi = reinitialize(psi, self.h, band=REINIT_BAND)
        lim = REINIT_BAND * self.h
        return np.clip(psi, -lim, lim, out=psi)

    def _move(self, Vg: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
        """psi^{n+1}: ``psi_t + V |grad psi| = 0`` by Godunov ENO2 + Heun, then (semi-implicit mode)
        the curvature motion ``psi_t = C2 kappa |grad psi|`` by the semi-implicit step.

        Splitting the two (Lie) instead of handing V to the semi-implicit step as its explicit part keeps
        the dominant protrusion motion second order in time (Heun): on the flux-free circle the centroid
        error went from 6.3e-3 to 1.3e-3 at h = 1/30 (translation and curvature flow commute for a circle).
        """
        p = self.params
        psi = advect_normal(self.psi, Vg, self.h, dt)
        if self.curvature_mode == "semi-implicit" and "curvature" in p.terms and p.C2 > 0:
            si = self._si.get(dt)
            if si is None or si.grid.shape != self.grid.shape:
                si = self._si[dt] = SemiImplicitCurvature(self.grid, dt, p.C2)
            psi = si.step(psi, None)
        return psi

    def _accept(self, fields: dict[str, Any], transfer, dt: float) -> None:
        p, L = self.params, self._last
        L["dt"] = dt
        L["maxV"] = float(np.abs(fields["V_full"]).max())
        fl = fields.get("flux")
        flux_abs = fl.abs_integral if fl is not None else 0.0
        L["flux_abs"] = flux_abs if fl is not None else None
        L["area_rate"] = area_rate(p, fields["P"], flux_abs)
        L["mesh_contour"] = self._contour()
        if self.solver is not None:
            s = self.solver
            M, A = s.mass(), s.area
            L["mass"], L["cells"], L["newton_its"] = M, s.cell_mesh.num_cells, fields["newton_its"]
            if self._mesh_prev is not None:
                A0, M0 = self._mesh_prev
                dAdt = (A - A0) / dt
                L["mass_balance"] = (M - M0) / dt - mass_rate(p, fl.integral, dAdt, M)
            if transfer is not None:
                L["transfer_excess"] = transfer.excess(p.b0)
            self._mesh_prev = (A, M)


def load_stepper(scene: Scene, path: Path) -> FEStepper:
    """An FE stepper for ``scene`` restored from a checkpoint written by :meth:`FEStepper.save_state`."""
    st = FEStepper(scene)
    st.load_state(path)
    return st
