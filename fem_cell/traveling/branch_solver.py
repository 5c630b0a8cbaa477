r"""The traveling domain followed in a model parameter: the fixed point of T_h, continued.

The problem: at each parameter value, Newton on ``a = T_h(a)`` (:mod:`.newton`, on the map of
:mod:`.fixedpoint_map`), started at the first point from a few Picard iterations. The method:
natural-parameter continuation (:mod:`.continuation`; secant predictor, the step halved up to
``max_halvings`` times where Newton fails). :func:`continue_branch` follows the parameter ``key``
(``beta``, ``Vd``, ``C2``, ``b0``, ``gamma``) from ``start`` to ``stop`` and ends the branch, keeping the last
good point and saying why, when

* no solution is found (shooting, field Newton or the Newton on ``F`` fails even at the smallest step),
* the cell shrinks to nothing (area below ``min_area_ratio`` times the area at ``start``),
* the shape touches itself (a self-intersecting boundary polygon, or a shape the mapped mesh cannot follow).

With ``beta`` as the parameter, ``Vd`` follows the paper's ``2 beta/pi^2`` when the starting parameters have it
so (the scene's default), and stays fixed otherwise.
"""

from __future__ import annotations

import logging
import time
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from ..errors import SceneError, SolverFailure
from ..model import ModelParams
from .branch import CONTINUABLE, Branch, BranchPoint, branch_targets, check_points_step, end_reason, params_at
from .continuation import natural_continuation
from .fixedpoint_map import FixedPointMap
from .newton import NewtonResult, newton_fixed_point, start_point
from .settings import MAX_HALVINGS, MIN_AREA_RATIO, TravelingSettings

__all__ = ["continue_branch", "branch_point"]

log = logging.getLogger(__name__)

#: ``on_point(point, newton, tmap)``: called with each converged point before the next one is sought.
OnPoint = Callable[[BranchPoint, NewtonResult, FixedPointMap], None]


def branch_point(value: float, res: NewtonResult, seconds: float) -> BranchPoint:
    """The :class:`~fem_cell.traveling.branch.BranchPoint` of a converged Newton solve at ``value``."""
    sh = res.shape
    return BranchPoint(value, sh.s0, sh.k, sh.area, 2.0 * sh.s0, res.iterations, res.residuals[-1],
                       res.contraction, res.a.copy(), sh.polygon.copy(), res.mesh_size,
                       res.field.cell_mesh.num_cells, seconds, list(res.residuals))


def continue_branch(params: ModelParams, key: str, start: float, stop: float, *, points: int | None = None,
                    step: float | None = None, settings: TravelingSettings | None = None, tol: float | None = None,
                    max_halvings: int = MAX_HALVINGS, min_area_ratio: float = MIN_AREA_RATIO,
                    on_point: OnPoint | None = None,
                    callback: Callable[[BranchPoint], None] | None = None) -> Branch:
    """Follow the fixed point of T in ``key`` from ``start`` to ``stop``.

    Parameters
    ----------
    params : ModelParams
        The other parameters (``key`` is overwritten).
    key : str
        One of :data:`~fem_cell.traveling.branch.CONTINUABLE`.
    start, stop : float
        ``start < stop``.
    points : int, optional
        Number of equally spaced parameter values (default
        :data:`~fem_cell.traveling.settings.BRANCH_POINTS` if ``step`` is not given).
    step : float, optional
        Parameter step instead of ``points``.
    settings : TravelingSettings, optional
        Mesh, ``n``, ``modes``, ... (``mode``/``mesher``/``iterations`` are ignored).
    tol : float, optional
        Newton tolerance on the fixed-point residual; default ``settings.branch_tol``.
    max_halvings : int
        Halvings of the parameter step before the branch is declared ended.
    min_area_ratio : float
        The branch ends when the area falls below this fraction of the first point's.
    on_point : callable, optional
        ``on_point(point, newton, tmap)`` after each converged point, before the next (e.g. stability:
        it may add entries to ``point.extra``).
    callback : callable, optional
        Called with each accepted point (progress).

    Raises
    ------
    SceneError
        Bad key or range, or no traveling domain at ``start``.
    """
    if key not in CONTINUABLE:
        raise SceneError(f"continuation: unknown key {key!r}; allowed: {', '.join(CONTINUABLE)}")
    if not start < stop:
        raise SceneError(f"continuation: need start < stop, got {start:g} >= {stop:g}")
    check_points_step(points, step)
    targets = branch_targets(start, stop, points, step)
    st = settings or TravelingSettings(mode="fixed-point")
    tol = st.branch_tol if tol is None else tol
    tmap = FixedPointMap(params_at(params, key, start), st)
    t0 = time.perf_counter()
    try:
        first = start_point(tmap, tol)
    except (SolverFailure, ValueError) as exc:
        raise SceneError(f"continuation: no traveling domain at {key} = {start:g} to start from ({exc})") from None
    if not first.converged:
        raise SceneError(f"continuation: no traveling domain found at {key} = {start:g} to start from (Newton "
                         f"stopped at residual {first.residuals[-1]:.3g} > tol {tol:.3g})")
    pts = [branch_point(start, first, time.perf_counter() - t0)]
    if on_point:
        on_point(pts[0], first, tmap)
    if callback:
        callback(pts[0])

    def correct(a_pred: NDArray[np.float64], value: float) -> tuple[NDArray[np.float64], tuple[NewtonResult, float]]:
        tmap.set_params(params_at(params, key, value))
        t1 = time.perf_counter()
        res = newton_fixed_point(tmap, a_pred, tol=tol)
        if not res.converged:
            raise SolverFailure(f"Newton stopped at residual {res.residuals[-1]:.3g}")
        return res.a, (res, t1)

    def accept(value: float, solution: tuple[NewtonResult, float]) -> str | None:
        res, t1 = solution
        pt = branch_point(value, res, time.perf_counter() - t1)
        reason = end_reason(pt, pts[0].area, min_area_ratio)
        if reason is not None:
            return reason
        if on_point:
            on_point(pt, res, tmap)
        pts.append(pt)
        if callback:
            callback(pt)
        return None

    reason = end_reason(pts[0], pts[0].area, min_area_ratio)
    if reason is None:
        reason = natural_continuation(correct, (start, pts[0].a), targets, accept, max_halvings, name=key)
    if reason is not None:
        reason = f"branch ends at {key} = {pts[-1].value:.6g}: {reason}"
        log.warning("%s", reason)
    return Branch(key, start, stop, pts, reason, params, st)
