r"""The map T of section 4 and its iteration: paper mode and true fixed-point mode.

One application of T to a guess ``g(phi)`` of the boundary flux:

1. shape step: (4.3) for ``(s0, k)`` and the boundary (:mod:`.shooting`);
2. field step: ``f div(b grad b) + k b_x - gamma b = 0`` on that domain (:mod:`.fieldstep`);
3. the boundary flux against the normal angle, smoothed into the next ``g``.

``mode = "paper"`` follows the published procedure: the flux by
``(b0 - b(Q_i))/h`` at the ``2n`` edge midpoints, a degree-12 polynomial,
the shift (4.4) with ``adjust`` (5.5), a fixed number of iterations (15),
``n = 2000`` and a mesh size equal to the grid size of an ``m x m`` grid
(``m = 210``) on a square of side ``side_factor`` times the domain's
diameter.

``mode = "fixed-point"`` iterates ``g <- (1 - omega) g + omega S(|grad b|)``
with ``S`` a cosine-series fit of the variationally consistent FE flux and no
shift, until the relative change of ``g`` (max over ``[0, pi]``) and of
``s0`` and ``k`` are below ``tol``. The residual ``r_j = max|T(g_j) - g_j| /
max(|T(g_j)|, |g_j|)`` and the contraction factor ``r_j / r_{j-1}`` are recorded per
iteration.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass
from dataclasses import field as dc_field
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from ..errors import SolverFailure
from ..model import ModelParams
from .fieldstep import FieldResult, FieldSolver, fe_boundary_flux, paper_gradient
from .fits import CosineSeries, cosine_fit, polyfit_shift
from .settings import TravelingSettings
from .shooting import TravelingShape, solve_shape

__all__ = ["PHI_CHECK", "TravelingResult", "iterate", "paper_initial_g", "fixed_point_residual"]

log = logging.getLogger(__name__)

#: Angles on which changes of g are measured.
PHI_CHECK = np.linspace(0.0, math.pi, 721)


def paper_initial_g(phi: NDArray[np.float64]) -> NDArray[np.float64]:
    """The paper's first guess ``g(phi) = 1 + phi/pi``."""
    return 1.0 + np.asarray(phi, dtype=float) / math.pi


@dataclass
class TravelingResult:
    """Outcome of :func:`iterate` (and of :func:`fem_cell.traveling.run_traveling`).

    Attributes
    ----------
    shape : TravelingShape
        The last shape step (``s0``, ``k``, ``area``, boundary).
    g : callable
        The input ``g`` of the last iteration (the one ``shape`` solves (4.3) for).
    g_next : callable
        ``T(g)``: the fit of the last field step (what the next iteration would use).
    raw_phi, raw_grad : numpy.ndarray
        The unsmoothed flux of the last field step.
    field : FieldResult
        The last field step (mesh and b).
    history : list of dict
        One record per iteration.
    converged : bool
        Whether the last iteration met the tolerance (residual, and the changes
        of s0 and k): fixed-point mode stops there; paper mode runs its fixed
        number of iterations and reports the same test on the last one.
    settings : TravelingSettings
    params : ModelParams
    mesh_size : float
        Mesh size of the last field step.
    """

    shape: TravelingShape
    g: Callable
    g_next: Callable
    raw_phi: NDArray[np.float64]
    raw_grad: NDArray[np.float64]
    field: FieldResult
    history: list[dict[str, Any]]
    converged: bool
    settings: TravelingSettings
    params: ModelParams
    mesh_size: float
    solver: Any = dc_field(default=None, repr=False)

    @property
    def s0(self) -> float:
        return self.shape.s0

    @property
    def k(self) -> float:
        return self.shape.k

    @property
    def area(self) -> float:
        return self.shape.area

    @property
    def perimeter(self) -> float:
        return 2.0 * self.shape.s0

    def summary(self) -> dict[str, Any]:
        """The JSON-ready summary (s0, k, area, perimeter, iterations, residual history, settings)."""
        return {
            "mode": self.settings.mode,
            "s0": self.s0,
            "k": self.k,
            "area": self.area,
            "perimeter": self.perimeter,
            "iterations": len(self.history),
            "converged": self.converged,
            "mesh_size": self.mesh_size,
            "cells": self.field.cell_mesh.num_cells,
            "residual_history": [r["residual"] for r in self.history],
            "contraction_history": [r["contraction"] for r in self.history],
            "history": self.history,
            "settings": asdict(self.settings),
            "params": {k: v for k, v in asdict(self.params).items()},
        }


def fixed_point_residual(g: Callable, g_next: Callable) -> float:
    """``max|T(g) - g| / max(|T(g)|, |g|)`` on [0, pi] (at :data:`PHI_CHECK`): the fixed-point residual."""
    g_old, g_new = g(PHI_CHECK), g_next(PHI_CHECK)
    scale = max(float(np.max(np.abs(g_new))), float(np.max(np.abs(g_old))))
    return float(np.max(np.abs(g_new - g_old)) / scale) if scale > 0 else 0.0


def iterate(params: ModelParams, settings: TravelingSettings | None = None,
            g0: Callable[[NDArray[np.float64]], NDArray[np.float64]] | None = None,
            callback: Callable[[dict[str, Any]], None] | None = None) -> TravelingResult:
    """Iterate the map T from ``g0`` (default the paper's ``1 + phi/pi``).

    Parameters
    ----------
    params : ModelParams
    settings : TravelingSettings, optional
    g0 : callable, optional
        Initial guess on ``[0, pi]``.
    callback : callable, optional
        Called with each iteration's record (progress reporting).

    Raises
    ------
    SolverFailure
        When a shape or field step fails (the message names the iteration).
    """
    st = settings or TravelingSettings()
    g = g0 or paper_initial_g
    fs: FieldSolver | None = None
    history: list[dict[str, Any]] = []
    prev_shape: TravelingShape | None = None
    prev_res = math.nan
    converged = False
    for it in range(1, st.max_iterations + 1):
        t0 = time.perf_counter()
        try:
            shape = solve_shape(g, params, n=st.n)
            h = st.mesh_size_for(shape)
            if fs is None:
                fs = FieldSolver(params, h, degree=st.degree, curved=st.curved, mesher=st.mesher)
            fs.mesh_size = h
            res_field = fs.solve(shape)
            if st.mode == "paper":
                phi, grad = paper_gradient(res_field, shape, h, params.b0)
                g_next, shift = polyfit_shift(phi, grad, st.fit_degree, st.adjust)
            else:
                phi, grad, w = fe_boundary_flux(fs)
                fit = cosine_fit(phi, grad, w, st.modes)
                shift = 0.0
                if st.damping < 1.0 and isinstance(g, CosineSeries) and len(g.a) == len(fit.a):
                    fit = CosineSeries((1.0 - st.damping) * g.a + st.damping * fit.a)
                g_next = fit
        except SolverFailure as exc:
            raise SolverFailure(f"traveling iteration {it}: {exc}") from None
        if not params.solves_b:
            # without the flux term in V_n, |grad b| does not move the boundary: T(g) = 0
            g_next, shift = CosineSeries([0.0]), 0.0
        res = fixed_point_residual(g, g_next)
        ds0 = abs(shape.s0 / prev_shape.s0 - 1.0) if prev_shape else math.nan
        dk = abs(shape.k / prev_shape.k - 1.0) if prev_shape else math.nan
        rec = {
            "iteration": it, "s0": shape.s0, "k": shape.k, "area": shape.area,
            "residual": res, "contraction": res / prev_res if it > 1 and prev_res > 0 else math.nan,
            "ds0": ds0, "dk": dk, "shift": shift, "grad_min": float(grad.min()), "grad_max": float(grad.max()),
            "mesh_size": h, "cells": res_field.cell_mesh.num_cells, "newton": res_field.newton.iterations,
            "seconds": time.perf_counter() - t0,
        }
        history.append(rec)
        log.info("traveling %s it %d: s0 = %.8f k = %.8f area = %.8f residual %.3g", st.mode, it, shape.s0,
                 shape.k, shape.area, res)
        if callback is not None:
            callback(rec)
        last = (shape, g, g_next, phi, grad, res_field, h)
        prev_shape, prev_res = shape, res
        if st.mode == "fixed-point" and res <= st.tol and ds0 <= st.tol and dk <= st.tol:
            converged = True
            break
        g = g_next
    if st.mode == "paper":
        # the paper runs a fixed number of iterations: whether they reached a fixed point of its map is the same test
        rec = history[-1]
        converged = bool(rec["residual"] <= st.tol and rec["ds0"] <= st.tol and rec["dk"] <= st.tol)
    elif not converged:
        log.warning("fixed-point iteration stopped after %d iterations with residual %.3g > tol %.3g",
                    len(history), history[-1]["residual"], st.tol)
    shape, g_in, g_next, phi, grad, res_field, h = last
    return TravelingResult(shape, g_in, g_next, phi, grad, res_field, history, converged, st, params, h, fs)
