r"""The paper's section 3 method, one full step at a time: :class:`FDStepper`.

One step from ``(psi^n, b^n)`` (all on the background grid)::

    |grad b|^n   forward differences with ghost values       (fem_cell.fd.gradb)
    b^{n+1}      FTCS (3.1) inside psi^n < 0                  (fem_cell.fd.ftcs)
    n, phi       grad psi / |grad psi|, arctan2               (the formulas of fem_cell.levelset.geometry,
    kappa        div n                                         evaluated in one compiled pass by
    P = 2 s0     int_Omega div n dA (the paper's)              fem_cell.fd.geometry_pass)
    V            (2.6) at every node                          (fem_cell.model.normal_speed)
    U = V n      psi^{n+1} by ENO2 + Heun                     (fem_cell.levelset.advect.advect_eno2)
    every J steps: reinitialise psi in a band of alpha cells  (fem_cell.levelset.reinit)

With ``grid.follow`` the grid moves by whole cells with the cell (every
:data:`FOLLOW_EVERY` steps): psi and b move unchanged, entering nodes get
their distance to the contour and ``b0``.

The choices where the paper is silent are the ``[method.fd]`` keys of the
scene (see ``docs/fd_reference.md``). Stability of FTCS is checked every
step: a non-finite b, or ``max b > b0 (1 + blowup_tol)`` (the maximum
principle forbids ``b > b0``), raises :class:`~fem_cell.errors.SolverFailure`
with the limit ``dt <= h^2/(4 f b0)`` and the dt used.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import SceneError, SolverFailure
from ..levelset.advect import advect_eno2
from ..levelset.contour import zero_contours
from ..levelset.distance import signed_distance
from ..levelset.geometry import (
    DELTA_WIDTH,
    area_subcell,
    area_vertex_count,
    centroid_area,
    centroid_psi_weighted,
    perimeter_contour,
    perimeter_div_n,
    smoothed_delta,
    smoothed_heaviside,
)
from ..levelset.grid import Grid
from ..levelset.reinit import reinitialize
from ..levelset.window import recenter
from ..model import area_rate, mass_rate, normal_speed
from ..scene import Scene, options_from_section
from ..stages import StageTimer
from .geometry_pass import paper_geometry
from .ftcs import ftcs_step, stable_dt_limit
from .gradb import grad_b_forward

__all__ = ["FDStepper", "FDOptions", "load_stepper"]

log = logging.getLogger(__name__)

#: ``method.fd.reinit_subcell`` -> the ``subcell`` argument of :func:`fem_cell.levelset.reinit.reinitialize`.
_SUBCELL = {"second-order": True, "rs": "rs", "none": False}

#: Stages timed by :meth:`FDStepper.stage_times`.
STAGES = ("gradb", "ftcs", "geometry", "speed", "advect", "reinit", "diagnostics")

#: Default dt = h^2 / (DT_FACTOR f b0), as in the paper.
DT_FACTOR = 5.0

#: With ``grid.follow``, the window is re-centred every this many steps: at the paper's dt the cell moves
#: about a cell in 150 steps, so it stays within two cells of the centre.
FOLLOW_EVERY = 10


@dataclass(frozen=True)
class FDOptions:
    """The ``[method.fd]`` settings; keys, defaults and bounds are those of :data:`fem_cell.scene.SCHEMA`."""

    reinit_every: int
    reinit_band: float
    reinit_subcell: str
    reinit_preserve_area: bool
    velocity_lag: int
    ghost: str
    theta_min: float
    gradb_outside: str
    extension_band: float
    perimeter: str
    kappa_clip: bool
    blowup_tol: float

    @classmethod
    def from_scene(cls, scene: Scene) -> "FDOptions":
        """The options of a validated scene (the scene has checked types, choices and bounds)."""
        return options_from_section(cls, scene, "method.fd")


class FDStepper:
    """The paper's finite-difference method as a :class:`fem_cell.timeloop.Stepper`.

    Parameters
    ----------
    scene : Scene
        The run; ``scene["method.fd.*"]`` selects the choices the paper leaves open.

    Attributes
    ----------
    grid : Grid
        Background grid (``scene.extent``, ``scene.h``).
    psi, b : numpy.ndarray
        Level set and actin density at time :attr:`t`, ``(nx, ny)``, ij-indexed.
    """

    name = "fd"

    def __init__(self, scene: Scene):
        self.follow = bool(scene["grid.follow"])
        self.opts = FDOptions.from_scene(scene)
        self.scene = scene
        self.params = scene.params
        self.grid = Grid.from_extent(scene.extent, scene.h)
        self.h = self.grid.h
        self.velocity_lag = int(self.opts.velocity_lag)
        self.t = 0.0
        self.steps = 0
        self.psi = signed_distance(self.grid, scene.polygon)
        self.b = np.full(self.grid.shape, self.params.b0)
        self._b_new = np.empty_like(self.b)
        self._gradb = np.zeros_like(self.b)
        self._V = np.zeros_like(self.b)
        self._geo = tuple(np.empty_like(self.b) for _ in range(4))
        self._P = math.nan
        self._bmax = -math.inf  # largest b since the last diagnostics (the maximum-principle margin)
        self._last_dt = math.nan
        #: (t, area, mass, perimeter, flux) of the previous diagnostics row (its balances)
        self._balance_prev: tuple[float, float, float, float, float] | None = None
        self._pvd = None  # the field collection of the output folder
        log.info("fd: %d x %d nodes, h = %.6g, default dt = %.6g, options %s", *self.grid.shape, self.h,
                 self.suggested_dt(), self.opts)
        self.timer = StageTimer(STAGES)

    # --- Stepper protocol -------------------------------------------------------------------------------------
    def suggested_dt(self) -> float:
        """The paper's ``h^2 / (5 f b0)`` (a fifth below the FTCS limit ``h^2/(4 f b0)``)."""
        f = self.params.diffusion_factor
        return self.h**2 / (DT_FACTOR * f * self.params.b0)

    def advance(self, dt: float) -> float:
        """One step of the paper's method; returns ``dt``."""
        p, o, h = self.params, self.opts, self.h
        if not dt > 0.0:
            raise SolverFailure(f"fd: time step {dt!r} is not positive", t=self.t, step=self.steps)
        timer = self.timer
        gradb = None
        if p.solves_b:
            with timer("gradb"):
                gradb = grad_b_forward(self.b, self.psi, h, p.b0, ghost=o.ghost, theta_min=o.theta_min,
                                       outside=o.gradb_outside, band=o.extension_band, out=self._gradb)
            with timer("ftcs"):
                b_new, bmax, bad = ftcs_step(self.b, self.psi, h, dt, p.b0, p.gamma, p.diffusion_factor,
                                             ghost=o.ghost, theta_min=o.theta_min, out=self._b_new)
            self._bmax = max(self._bmax, bmax)
            if bad or bmax > p.b0 * (1.0 + o.blowup_tol):
                self._blow_up(dt, bmax, bad)
        with timer("geometry"):
            nx_, ny_, phi, kappa, P = paper_geometry(self.psi, h, clip=o.kappa_clip, out=self._geo)
            self._P = self._perimeter(P)
        with timer("speed"):
            V = normal_speed(p, phi, kappa, self._P, gradb)
        with timer("advect"):
            psi = advect_eno2(self.psi, V * nx_, V * ny_, h, dt)
        self._V = V
        self.steps += 1
        if self.steps % o.reinit_every == 0:
            if not np.isfinite(psi).all():
                raise SolverFailure(f"fd: the level set became non-finite at t = {self.t + dt:.6g} "
                                    f"(step {self.steps}); reduce time.dt (used {dt:.4g})",
                                    t=self.t + dt, step=self.steps)
            with timer("reinit"):
                psi = reinitialize(psi, h, band=o.reinit_band, subcell=_SUBCELL[o.reinit_subcell],
                                   preserve_area=o.reinit_preserve_area)
        self.psi = psi
        if p.solves_b:
            self.b, self._b_new = self._b_new, self.b
        self.t += dt
        self._last_dt = dt
        if self.follow and self.steps % FOLLOW_EVERY == 0:
            self._follow()
        return dt

    def _follow(self) -> None:
        """Move the window by whole cells to the area centroid (:func:`fem_cell.levelset.window.recenter`).

        psi and b move with it unchanged; the nodes entering the window are far outside the cell: psi
        gets their signed distance to the zero contour, b the value ``b0`` that FD keeps outside the cell.
        """
        grid, (psi, b), shift = recenter(self.grid, self.psi, self.b, centroid=centroid_area(self.psi, self.grid),
                                         fill=["distance", self.params.b0])
        if shift != (0, 0):
            log.debug("fd: window moved by %s cells at t = %.6g", shift, self.t)
            self.grid, self.psi, self.b = grid, psi, b

    def diagnostics(self) -> dict[str, float]:
        """Area (the paper's vertex count), perimeter (the paper's ``int div n``), psi-weighted centroid.

        Extra columns: ``area_subcell``, ``perimeter_contour``, the area
        centroid ``xa, ya``, ``bmin`` and ``max_gradb_boundary`` (the largest
        |grad b| at nodes next to the boundary), ``maxV`` and ``bmax_excess``,
        ``(max b - b0)/b0`` over the steps since the previous call (<= 0 if
        the discrete maximum principle held).
        """
        with self.timer("diagnostics"):
            return self._diagnostics()

    def _diagnostics(self) -> dict[str, float]:
        psi, g = self.psi, self.grid
        xc, yc = centroid_psi_weighted(psi, g)
        xa, ya = centroid_area(psi, g)
        inside = psi < 0.0
        d = {
            "area": area_vertex_count(psi, g),
            "perimeter": perimeter_div_n(psi, g),
            "xc": xc,
            "yc": yc,
            "area_subcell": area_subcell(psi, g),
            "perimeter_contour": perimeter_contour(psi, g),
            "xa": xa,
            "ya": ya,
            "bmin": float(self.b[inside].min()) if inside.any() else math.nan,
            "max_gradb_boundary": float(self._gradb[inside & (psi > -1.5 * self.h)].max(initial=0.0)),
            "maxV": float(np.abs(self._V).max()),
        }
        bmax = self._bmax if self._bmax > -math.inf else (float(self.b[inside].max()) if inside.any() else
                                                          self.params.b0)
        d["bmax_excess"] = (bmax - self.params.b0) / self.params.b0
        self._bmax = -math.inf
        d.update(self._balances(d["area_subcell"], d["perimeter_contour"]))
        return d

    def _balances(self, area: float, perimeter: float) -> dict[str, float | None]:
        """Residuals of the two exact identities, between this call and the previous one.

        ``flux_integral`` = integral of |grad b| ds and ``mass`` = integral of
        b dx on the grid with the smoothed delta/Heaviside of half-width ``DELTA_WIDTH h`` (1.5 h)
        (b = b0 outside the cell). With the rates averaged over the interval
        (trapezoid rule, second order in the interval length)::

            area_balance = dA/dt - area_rate(P, flux)
            mass_balance = dM/dt - mass_rate(flux, dA/dt, M)

        They vanish as h -> 0 at the order of the FD flux (first, forward
        differences); ``tests/test_fd_stepper.py`` asserts that.
        """
        psi, h, p = self.psi, self.h, self.params
        eps = DELTA_WIDTH * h
        gx, gy = np.gradient(psi, h)
        flux = float((self._gradb * smoothed_delta(psi, eps) * np.hypot(gx, gy)).sum() * h * h)
        b = np.where(psi < 0.0, self.b, p.b0)
        mass = float((b * (1.0 - smoothed_heaviside(psi, eps))).sum() * h * h)
        now = (self.t, area, mass, perimeter, flux)
        prev, self._balance_prev = self._balance_prev, now
        out: dict[str, float | None] = {"flux_integral": flux, "mass": mass, "area_balance": None,
                                        "mass_balance": None}
        if prev is None or self.t <= prev[0]:
            return out
        dt = self.t - prev[0]
        dA, dM = (area - prev[1]) / dt, (mass - prev[2]) / dt
        rate_A = 0.5 * (area_rate(p, perimeter, flux) + area_rate(p, prev[3], prev[4]))
        rate_M = 0.5 * (mass_rate(p, flux, dA, mass) + mass_rate(p, prev[4], dA, prev[2]))
        out["area_balance"], out["mass_balance"] = dA - rate_A, dM - rate_M
        return out

    def boundary(self) -> NDArray[np.float64]:
        """The outer zero contour of psi, ``(N, 2)``, counter-clockwise."""
        cs = zero_contours(self.psi, self.grid)
        if not cs:
            raise SolverFailure(f"fd: the cell vanished (no zero contour) at t = {self.t:.6g}", t=self.t,
                                step=self.steps)
        return cs[0]

    def write_fields(self, out_dir: Path, index: int) -> list[Path]:
        """``fd_NNNN.vti`` (VTK ImageData: psi, b, grad_b, V) plus its entry in ``fd.pvd``."""
        from ..io import PVDCollection, write_image_vti

        out_dir = Path(out_dir)
        f = write_image_vti(out_dir / f"fd_{index:04d}.vti", (self.grid.x0, self.grid.y0), self.h,
                            {"psi": self.psi, "b": self.b, "grad_b": self._gradb, "V": self._V})
        # one collection per output folder, kept across calls (a new one each call listed only the last file)
        pvd = self._pvd
        if pvd is None or pvd.path != out_dir / "fd.pvd":
            pvd = self._pvd = PVDCollection(out_dir / "fd.pvd", append=index > 0)
        pvd.add(self.t, f)
        return [f]

    def stage_times(self) -> dict[str, float]:
        """Seconds spent per stage so far."""
        return self.timer.times()

    def save_state(self, path: Path) -> None:
        """``psi``, ``b``, ``t``, ``steps``, the grid, and what the next diagnostics row builds on (npz).

        The balances' previous values and the largest b since the last row
        are saved too, so that a resumed run writes the same rows as one
        that was never stopped (read back by :func:`load_stepper`).
        """
        prev = self._balance_prev
        np.savez(Path(path), psi=self.psi, b=self.b, t=self.t, steps=self.steps,
                 grid=np.array([self.grid.x0, self.grid.y0, self.grid.h, self.grid.nx, self.grid.ny]),
                 bmax=self._bmax, balance_prev=np.array(prev if prev is not None else [], dtype=float))

    def load_state(self, path: Path) -> None:
        """Restore the state written by :meth:`save_state` (same grid; with ``grid.follow``, moved by whole cells)."""
        with np.load(Path(path)) as z:
            g = z["grid"]
            own = np.array([self.grid.x0, self.grid.y0, self.grid.h, self.grid.nx, self.grid.ny])
            shift = (g[:2] - own[:2]) / self.grid.h
            same = np.allclose(g[2:], own[2:]) and (
                np.allclose(shift, 0.0) or (self.follow and np.allclose(shift, np.rint(shift), atol=1e-6)))
            if not same:
                raise SceneError(f"{path}: the checkpoint's grid {g.tolist()} differs from the scene's")
            self.grid = Grid(float(g[0]), float(g[1]), float(g[2]), int(g[3]), int(g[4]))
            self.psi = z["psi"].copy()
            self.b = z["b"].copy()
            self.t = float(z["t"])
            self.steps = int(z["steps"])
            if "bmax" in z:
                self._bmax = float(z["bmax"])
                prev = z["balance_prev"]
                self._balance_prev = tuple(float(x) for x in prev) if len(prev) else None

    # --- helpers ----------------------------------------------------------------------------------------------
    def _perimeter(self, P_paper: float) -> float:
        P = P_paper if self.opts.perimeter == "paper" else perimeter_contour(self.psi, self.grid)
        if not (P > 0.0 and math.isfinite(P)):
            raise SolverFailure(f"fd: the perimeter became {P!r} at t = {self.t:.6g} (step {self.steps}): "
                                "the cell vanished or the level set blew up", t=self.t, step=self.steps)
        return P

    def _blow_up(self, dt: float, bmax: float, bad: int) -> None:
        p = self.params
        vmax = float(np.nanmax(np.abs(self._V))) if np.isfinite(self._V).any() else math.inf
        cfl = vmax * dt / self.h
        if not np.isfinite(self.psi).all() or not cfl <= 0.5:
            # b inherits the NaNs of psi through theta: the level set failed first
            raise SolverFailure(
                f"fd: the level set blew up at t = {self.t:.6g} (step {self.steps + 1}), and b with it: "
                f"max|V| = {vmax:.4g} gives the advective CFL number max|V| dt/h = {cfl:.3g} > 0.5 of ENO2 + Heun "
                f"(dt = {dt:.6g}, h = {self.h:.6g}). Reduce time.dt below {0.5 * self.h / vmax:.4g}, or keep "
                "method.fd.kappa_clip = true (an unclipped curvature at the medial axis makes V unbounded)",
                t=self.t, step=self.steps)
        limit = stable_dt_limit(self.h, p.b0, p.diffusion_factor)
        what = (f"{bad} non-finite values of b" if bad else
                f"max b = {bmax:.8g} > b0 = {p.b0:g} (the maximum principle forbids b > b0)")
        ratio = self.h**2 / (dt * p.diffusion_factor * p.b0)
        raise SolverFailure(
            f"fd: FTCS blew up at t = {self.t:.6g} (step {self.steps + 1}): {what}. The scheme is stable only for "
            f"dt <= h^2/(4 f b0) = {limit:.6g} (h = {self.h:.6g}, f = {p.diffusion_factor:g}, b0 = {p.b0:g}); this "
            f"run used dt = {dt:.6g} = h^2/({ratio:.3g} f b0). Set time.dt <= {limit:.6g} (the default is "
            f"h^2/(5 f b0) = {self.suggested_dt():.6g})", t=self.t, step=self.steps)


def load_stepper(scene: Scene, path: Path) -> FDStepper:
    """A stepper for ``scene`` restored from a checkpoint written by :meth:`FDStepper.save_state`."""
    st = FDStepper(scene)
    st.load_state(path)
    return st
