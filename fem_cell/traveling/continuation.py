r"""The traveling domain as a branch: Newton on the fixed-point equations and continuation in a parameter.

Unknowns. The fixed point of T is sought in the parametrisation the
fixed-point mode already uses: ``g(phi) = sum_j a_j cos(j phi)``, ``j <
modes`` (default 8). For given ``a`` the shape step solves (4.3) for ``(s0,
k)`` by shooting (they are eliminated: implicit functions of ``a``, computed
to ``rtol ~ 1e-11``), the field step solves for b on the mapped mesh, and the
cosine fit of the consistent flux gives ``T_h(a)``. The equations are

    F(a) = T_h(a) - a = 0        (modes equations, modes unknowns).

:func:`newton_fixed_point` solves them by Newton with a forward-difference
Jacobian (``modes`` extra evaluations of ``T_h`` per iteration). With the
mapped mesher and the number of boundary edges frozen within a solve, ``T_h``
is a smooth function of ``a`` (the mesh topology does not change), so the
difference Jacobian is accurate to about ``eps + noise/eps`` (``eps = 1e-6``
relative, noise of ``T_h`` ~1e-12) and Newton converges quadratically down to
that floor, whatever the contraction factor of Picard iteration. The
spectral radius of ``DT_h = J + I`` is reported: below 1 Picard would
converge too, with that factor per iteration.

Continuation. :func:`continue_branch` follows the fixed point in one model
parameter (``beta``, ``Vd``, ``C2``, ``b0``, ``gamma``) from ``A`` to ``B``:
natural continuation with a secant predictor on ``a`` (linear extrapolation
of the last two points), each point corrected by Newton; a point that
fails is retried with the parameter step halved (up to ``max_halvings``
times). The branch ends, keeping the last good point and saying why, when

* no solution is found (shooting, field Newton or the Newton on ``F``
  fails even at the smallest step),
* the cell shrinks to nothing (area below ``min_area_ratio`` times the area
  at ``A``),
* the shape touches itself (a self-intersecting boundary polygon, or a
  shape the mapped mesh cannot follow).

With ``beta`` as the parameter, ``Vd`` follows the paper's ``2 beta/pi^2`` when
the starting parameters have it so (the scene's default), and stays fixed
otherwise.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from ..errors import SceneError, SolverFailure
from ..model import ModelParams
from ..scene import derived_Vd
from ..shapes import self_intersections
from .fieldstep import FieldResult, FieldSolver, fe_boundary_flux
from .fits import CosineSeries, cosine_fit
from .fixedpoint import PHI_CHECK, TravelingSettings, iterate, paper_initial_g
from .shooting import TravelingShape, solve_shape

__all__ = ["CONTINUABLE", "CosineMap", "NewtonResult", "newton_fixed_point", "BranchPoint", "Branch",
           "continue_branch", "check_points_step", "params_at", "parse_range"]

log = logging.getLogger(__name__)

#: Model parameters the branch can be followed in.
CONTINUABLE = ("beta", "Vd", "C2", "b0", "gamma")


def check_points_step(points: int | None, step: float | None) -> None:
    """:class:`SceneError` (one line) unless the branch's targets are given by ``points >= 2`` or ``step > 0``.

    Neither given: the default of 20 points. The one place of this check (:func:`continue_branch` and
    :func:`run_continuation`).
    """
    if points is not None and step is not None:
        raise SceneError(f"continuation: --points {points} and --step {step:g}: give one of them, not both")
    if points is not None and not int(points) >= 2:
        raise SceneError(f"continuation: --points {points}: must be an integer >= 2")
    if step is not None and not step > 0:
        raise SceneError(f"continuation: --step {step:g}: must be a number > 0")


def parse_range(spec: str) -> tuple[str, float, float]:
    """``"beta=1:20"`` -> ``("beta", 1.0, 20.0)``; a ``model.`` prefix is accepted.

    Raises
    ------
    SceneError
        For a malformed spec, an unknown key, non-finite ends or ``A >= B``.
    """
    key, sep, rng = spec.partition("=")
    key = key.strip().removeprefix("model.")
    lo, colon, hi = rng.partition(":")
    if not sep or not colon:
        raise SceneError(f"--continue {spec!r}: expected KEY=A:B, e.g. beta=1:20")
    if key not in CONTINUABLE:
        raise SceneError(f"--continue {spec!r}: unknown key {key!r}; allowed: {', '.join(CONTINUABLE)}")
    try:
        a, b = float(lo), float(hi)
    except ValueError:
        raise SceneError(f"--continue {spec!r}: A and B must be numbers, got {lo!r} and {hi!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise SceneError(f"--continue {spec!r}: A and B must be finite")
    if a >= b:
        raise SceneError(f"--continue {spec!r}: need A < B, got A = {a:g}, B = {b:g}")
    if a <= 0:
        raise SceneError(f"--continue {spec!r}: {key} must stay positive, got A = {a:g}")
    return key, a, b


def params_at(base: ModelParams, key: str, value: float) -> ModelParams:
    """``base`` with ``key = value``; with ``key = "beta"``, ``Vd`` follows ``2 beta/pi^2`` if it did in ``base``."""
    if key not in CONTINUABLE:
        raise ValueError(f"key must be one of {CONTINUABLE}, got {key!r}")
    changes: dict[str, float] = {key: float(value)}
    if key == "beta" and math.isclose(base.Vd, derived_Vd(base.beta), rel_tol=1e-12):
        changes["Vd"] = derived_Vd(float(value))
    return base.with_(**changes)


def _diameter(shape: TravelingShape) -> float:
    return float(np.ptp(shape.polygon, axis=0).max())


def _residual(ga: CosineSeries, gt: CosineSeries) -> float:
    """The fixed-point residual of :mod:`.fixedpoint`: ``max|T(g) - g| / max(|T(g)|, |g|)`` on [0, pi]."""
    u, v = ga(PHI_CHECK), gt(PHI_CHECK)
    scale = max(float(np.abs(u).max()), float(np.abs(v).max()))
    return float(np.abs(v - u).max() / scale) if scale > 0 else 0.0


class CosineMap:
    """``a -> T_h(a)`` for cosine coefficients ``a`` of g, on a mapped mesh frozen per solve.

    Parameters
    ----------
    params : ModelParams
    settings : TravelingSettings
        ``n``, ``m`` / ``mesh_size``, ``side_factor``, ``degree``, ``curved``,
        ``modes`` (the mesher is always ``"mapped"``: the map must be smooth).
    """

    def __init__(self, params: ModelParams, settings: TravelingSettings):
        self.params, self.st = params, settings
        self.fs: FieldSolver | None = None
        self.evaluations = 0
        self._last: tuple[float, float] | None = None

    def set_params(self, params: ModelParams) -> None:
        """Change the model parameters (the compiled forms are reused)."""
        self.params = params
        self._last = None
        if self.fs is not None:
            self.fs.params = params
            self.fs.solver.params = params

    def freeze(self, shape: TravelingShape) -> float:
        """Fix the mesh for the next solves from a (predicted) shape; returns the mesh size."""
        h = self.st.mesh_size or self.st.side_factor * _diameter(shape) / self.st.m
        if self.fs is None:
            self.fs = FieldSolver(self.params, h, degree=self.st.degree, curved=self.st.curved, mesher="mapped")
        self.fs.mesh_size = h
        self.fs.segments = max(12, int(round(2.0 * shape.s0 / h)))
        return h

    def shape(self, a: NDArray[np.float64]) -> TravelingShape:
        """The shape step for ``g = sum a_j cos(j phi)``.

        The shooting starts from the last shape's ``(s0, k)`` (the difference Jacobian's shapes are all
        next to it), and from the quadrature form if that fails.
        """
        g = CosineSeries(a)
        if self._last is not None:
            try:
                return solve_shape(g, self.params, n=self.st.n, guess=self._last)
            except SolverFailure:
                pass
        sh = solve_shape(g, self.params, n=self.st.n)
        self._last = (sh.s0, sh.k)
        return sh

    def __call__(self, a: NDArray[np.float64], shape: TravelingShape | None = None
                 ) -> tuple[NDArray[np.float64], TravelingShape, FieldResult]:
        """``(T_h(a), shape, field)``.

        Raises
        ------
        SolverFailure
            When the shape or field step fails.
        """
        self.evaluations += 1
        shape = shape if shape is not None else self.shape(a)
        if self.fs is None:
            self.freeze(shape)
        field_ = self.fs.solve(shape)
        if not self.params.solves_b:
            return np.zeros_like(a), shape, field_
        phi, grad, w = fe_boundary_flux(self.fs)
        return cosine_fit(phi, grad, w, len(a)).a, shape, field_


@dataclass
class NewtonResult:
    """Outcome of :func:`newton_fixed_point`.

    Attributes
    ----------
    a : numpy.ndarray
        Cosine coefficients of the fixed point ``g``.
    shape : TravelingShape
    field : FieldResult
    residuals : list of float
        Fixed-point residual (as in :mod:`.fixedpoint`) before each Newton update and at the end.
    converged : bool
    jacobian : numpy.ndarray
        The last difference Jacobian of ``F = T_h - I``.
    contraction : float
        Spectral radius of ``DT_h = J + I`` at the last Jacobian.
    evaluations : int
        Evaluations of ``T_h``.
    mesh_size : float
    """

    a: NDArray[np.float64]
    shape: TravelingShape
    field: FieldResult
    residuals: list[float]
    converged: bool
    jacobian: NDArray[np.float64]
    contraction: float
    evaluations: int
    mesh_size: float

    @property
    def iterations(self) -> int:
        """Newton updates done."""
        return len(self.residuals) - 1


def newton_fixed_point(tmap: CosineMap, a0: NDArray[np.float64], tol: float = 1e-10, max_it: int = 8,
                       eps: float = 1e-6, freeze: bool = True) -> NewtonResult:
    """Newton on ``F(a) = T_h(a) - a = 0`` with a forward-difference Jacobian.

    Parameters
    ----------
    tmap : CosineMap
    a0 : array
        Start (e.g. a few Picard iterations or the predictor).
    tol : float
        Stop when the fixed-point residual is at most ``tol``.
    max_it : int
        Newton updates at most.
    eps : float
        Difference step relative to ``max|a|`` (the scale of g).
    freeze : bool
        Freeze the mesh at the shape of ``a0`` first (one mesh for the whole solve).

    Raises
    ------
    SolverFailure
        If a step of T fails at the start, or Newton does not reach ``tol``.
    """
    a = np.asarray(a0, dtype=float).copy()
    ev0 = tmap.evaluations
    shape = tmap.shape(a)
    h = tmap.freeze(shape) if freeze or tmap.fs is None else tmap.fs.mesh_size
    ta, shape, fld = tmap(a, shape)
    residuals = [_residual(CosineSeries(a), CosineSeries(ta))]
    jac = np.full((len(a), len(a)), np.nan)
    for _ in range(max_it):
        if residuals[-1] <= tol:
            break
        f0 = ta - a
        step = eps * max(float(np.abs(a).max()), 1e-12)
        for j in range(len(a)):
            aj = a.copy()
            aj[j] += step
            tj, *_ = tmap(aj)
            jac[:, j] = ((tj - aj) - f0) / step
        da = np.linalg.solve(jac, -f0)
        # a full Newton step may leave the set where (4.3) has a solution: shorten it then
        for _halving in range(6):
            try:
                a_new = a + da
                ta_new, shape_new, fld_new = tmap(a_new)
                break
            except SolverFailure:
                da = 0.5 * da
        else:
            raise SolverFailure("Newton on the fixed-point equations: no step along the Newton direction keeps a "
                                "solvable shape step")
        a, ta, shape, fld = a_new, ta_new, shape_new, fld_new
        residuals.append(_residual(CosineSeries(a), CosineSeries(ta)))
        log.info("newton on T: residual %.3g", residuals[-1])
    converged = residuals[-1] <= tol
    if converged and freeze and tmap.fs.segments != max(12, int(round(2.0 * shape.s0 / h))):
        # the mesh was frozen at the start's perimeter: solve again on the mesh of the solution's own
        # perimeter, so that the point does not depend on where Newton started
        again = newton_fixed_point(tmap, a, tol, max_it, eps, freeze=True)
        again.residuals[:0] = residuals
        again.evaluations = tmap.evaluations - ev0
        if not np.all(np.isfinite(again.jacobian)) and np.all(np.isfinite(jac)):
            # converged at once on the new mesh: the Jacobian of the first mesh is as good (O(h^2) apart)
            again.jacobian = jac
            again.contraction = float(np.abs(np.linalg.eigvals(jac + np.eye(len(a)))).max())
        return again
    contraction = float(np.abs(np.linalg.eigvals(jac + np.eye(len(a)))).max()) if np.all(np.isfinite(jac)) \
        else math.nan
    return NewtonResult(a, shape, fld, residuals, converged, jac, contraction, tmap.evaluations - ev0, h)


@dataclass
class BranchPoint:
    """One converged point of the branch."""

    value: float
    s0: float
    k: float
    area: float
    perimeter: float
    iterations: int
    residual: float
    contraction: float
    a: NDArray[np.float64]
    polygon: NDArray[np.float64]
    mesh_size: float
    cells: int
    seconds: float
    residuals: list[float] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)

    def row(self) -> dict[str, Any]:
        return {"s0": self.s0, "k": self.k, "area": self.area, "perimeter": self.perimeter,
                "iterations": self.iterations, "residual": self.residual, "contraction": self.contraction,
                "mesh_size": self.mesh_size, "cells": self.cells, **self.extra}


@dataclass
class Branch:
    """The computed branch: ``points`` in order of the parameter; ``reason`` why it ended (``None``: reached B)."""

    key: str
    start: float
    stop: float
    points: list[BranchPoint]
    reason: str | None
    params: ModelParams
    settings: TravelingSettings

    @property
    def complete(self) -> bool:
        return self.reason is None


def _end_reason(pt: BranchPoint, first_area: float, min_area_ratio: float) -> str | None:
    if pt.area < min_area_ratio * first_area:
        return (f"the cell shrinks to nothing (area {pt.area:.3g} < {min_area_ratio:g} x the area "
                f"{first_area:.3g} at the start)")
    poly = pt.polygon[:: max(1, len(pt.polygon) // 1000)]
    if self_intersections(poly):
        return "the boundary touches itself (self-intersecting polygon)"
    return None


def _point(key: str, value: float, res: NewtonResult, seconds: float) -> BranchPoint:
    sh = res.shape
    return BranchPoint(value, sh.s0, sh.k, sh.area, 2.0 * sh.s0, res.iterations, res.residuals[-1],
                       res.contraction, res.a.copy(), sh.polygon.copy(), res.mesh_size,
                       res.field.cell_mesh.num_cells, seconds, list(res.residuals))


def start_point(tmap: CosineMap, tol: float, picard: int = 6) -> NewtonResult:
    """The first point: a few Picard iterations from the paper's ``g``, then Newton.

    Raises
    ------
    SolverFailure
        If no traveling domain is found.
    """
    st = tmap.st
    fp_log = logging.getLogger(iterate.__module__)
    level = fp_log.level
    fp_log.setLevel(logging.ERROR)  # the few Picard steps are a start, not a solve: no "not converged" warning
    try:
        pic = iterate(tmap.params, TravelingSettings(mode="fixed-point", n=st.n, m=st.m, mesh_size=st.mesh_size,
                                                     side_factor=st.side_factor, degree=st.degree,
                                                     curved=st.curved, modes=st.modes, iterations=picard,
                                                     tol=max(tol, 1e-6)),
                      g0=paper_initial_g)
    finally:
        fp_log.setLevel(level)
    a0 = np.asarray(pic.g_next.a, dtype=float)
    return newton_fixed_point(tmap, a0, tol=tol)


def continue_branch(params: ModelParams, key: str, start: float, stop: float, *, points: int | None = None,
                    step: float | None = None, settings: TravelingSettings | None = None, tol: float = 1e-10,
                    max_halvings: int = 4, min_area_ratio: float = 1e-3,
                    on_point: Callable[[BranchPoint, NewtonResult, CosineMap], None] | None = None,
                    callback: Callable[[BranchPoint], None] | None = None) -> Branch:
    """Follow the fixed point of T in ``key`` from ``start`` to ``stop``.

    Parameters
    ----------
    params : ModelParams
        The other parameters (``key`` is overwritten).
    key : str
        One of :data:`CONTINUABLE`.
    start, stop : float
        ``start < stop``.
    points : int, optional
        Number of equally spaced parameter values (default 20 if ``step`` is not given).
    step : float, optional
        Parameter step instead of ``points``.
    settings : TravelingSettings, optional
        Mesh, ``n``, ``modes``, ... (``mode``/``mesher``/``iterations`` are ignored).
    tol : float
        Newton tolerance on the fixed-point residual.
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
    if step is not None:
        n_int = max(1, int(math.ceil((stop - start) / step - 1e-9)))
        targets = [min(start + i * step, stop) for i in range(n_int + 1)]
    else:
        n = 20 if points is None else int(points)
        targets = list(np.linspace(start, stop, n))
    st = settings or TravelingSettings(mode="fixed-point")
    tmap = CosineMap(params_at(params, key, start), st)
    t0 = time.perf_counter()
    try:
        first = start_point(tmap, tol)
    except (SolverFailure, ValueError) as exc:
        raise SceneError(f"continuation: no traveling domain at {key} = {start:g} to start from ({exc})") from None
    if not first.converged:
        raise SceneError(f"continuation: no traveling domain found at {key} = {start:g} to start from (Newton "
                         f"stopped at residual {first.residuals[-1]:.3g} > tol {tol:.3g})")
    pts = [_point(key, start, first, time.perf_counter() - t0)]
    if on_point:
        on_point(pts[0], first, tmap)
    if callback:
        callback(pts[0])
    reason = _end_reason(pts[0], pts[0].area, min_area_ratio)
    i_target = 1
    dp_max = max(np.diff(targets)) if len(targets) > 1 else stop - start
    while reason is None and i_target < len(targets):
        target = targets[i_target]
        value = target
        ok = False
        last_exc = ""
        for _halving in range(max_halvings + 1):
            cur = pts[-1]
            if len(pts) >= 2 and pts[-1].value > pts[-2].value:
                prev = pts[-2]
                a_pred = cur.a + (cur.a - prev.a) * (value - cur.value) / (cur.value - prev.value)
            else:
                a_pred = cur.a.copy()
            tmap.set_params(params_at(params, key, value))
            t1 = time.perf_counter()
            try:
                res = newton_fixed_point(tmap, a_pred, tol=tol)
                if res.converged:
                    ok = True
                    break
                last_exc = f"Newton stopped at residual {res.residuals[-1]:.3g}"
            except SolverFailure as exc:
                last_exc = str(exc)
            log.info("continuation: %s = %.6g failed (%s); halving the step", key, value, last_exc)
            value = cur.value + 0.5 * (value - cur.value)
        if not ok:
            reason = (f"no solution beyond {key} = {pts[-1].value:.6g} (tried down to {key} = {value:.6g} after "
                      f"{max_halvings} step halvings: {last_exc})")
            break
        pt = _point(key, value, res, time.perf_counter() - t1)
        reason = _end_reason(pt, pts[0].area, min_area_ratio)
        if reason is not None:
            break
        if on_point:
            on_point(pt, res, tmap)
        pts.append(pt)
        if callback:
            callback(pt)
        if math.isclose(value, target, rel_tol=0, abs_tol=1e-12 * dp_max):
            i_target += 1
    if reason is not None:
        reason = f"branch ends at {key} = {pts[-1].value:.6g}: {reason}"
        log.warning("%s", reason)
    return Branch(key, start, stop, pts, reason, params, st)


def run_continuation(scene: Any, spec: str, points: int | None = None, step: float | None = None,
                     out_dir: str | None = "out_branch", progress: bool | None = None,
                     stability_edges: int | None = None,
                     **options: Any) -> Branch:
    """``fem-cell traveling --continue KEY=A:B``: the branch from a scene's parameters and settings.

    Parameters
    ----------
    scene : Scene or None
        ``[model]`` (the other parameters), ``[traveling]`` (mesh, ``n``, ``modes``, ``tol``), ``method.fe``.
    spec : str
        ``"KEY=A:B"`` (see :func:`parse_range`).
    points, step : optional
        Equally spaced points, or the parameter step.
    out_dir : path or None
        Where branch.csv, branch.png, shapes.png, summary.json go.
    stability_edges : int, optional
        Also the leading eigenvalues at every point (:func:`.stability.branch_stability_hook`), on a mesh with
        this many boundary vertices.
    **options
        :class:`TravelingSettings` fields overriding the scene's.

    Raises
    ------
    SceneError
        Bad spec or no traveling domain at ``A``.
    """
    from pathlib import Path

    from tqdm import tqdm

    from . import settings_from_scene

    key, a, b = parse_range(spec)
    check_points_step(points, step)
    base = scene.params if scene is not None else ModelParams()
    st = settings_from_scene(scene, "fixed-point", **{"mesher": "mapped", **options})
    on_point = None
    if stability_edges is not None:
        from .stability import branch_stability_hook, check_edges

        check_edges(stability_edges)
        on_point = branch_stability_hook(stability_edges)
    total = points if points is not None else (int(math.ceil((b - a) / step - 1e-9)) + 1 if step else 20)
    t0 = time.perf_counter()
    with tqdm(total=total, desc=f"branch in {key}", unit="pt",
              disable=None if progress is None else not progress) as bar:
        def cb(pt: BranchPoint) -> None:
            bar.update(1)
            bar.set_postfix({key: f"{pt.value:.4g}", "s0": f"{pt.s0:.5f}", "k": f"{pt.k:.5f}"})

        branch = continue_branch(base, key, a, b, points=points, step=step, settings=st,
                                 tol=min(st.tol, 1e-10), on_point=on_point, callback=cb)
    if out_dir is not None:
        from .branch_output import write_branch

        write_branch(Path(out_dir), branch, extra={"wall_time_s": time.perf_counter() - t0,
                                                    "scene": scene.source if scene is not None else "<defaults>"})
    return branch
