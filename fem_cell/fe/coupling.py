r"""The time coupling of the FE step: how the stages of :mod:`fem_cell.fe.stages` make one step.

``method.fe.coupling = "first"`` (:func:`lie_step`): b^{n+1} is solved on the mesh of Omega^n, the
boundary then moves with the flux of b^{n+1} (a first-order splitting of the geometry from b)::

    mesh        of the zero contour of psi^n (moved, or gmsh); b's levels transferred
    b, flux     b^{n+1} by time_scheme on it; |grad b| at the boundary
    speed       V at the boundary of psi^n
    extension   V to the grid
    transport   psi^{n+1}: Godunov + Heun for V, then the semi-implicit curvature step (Lie splitting)

``"second"`` (:func:`heun_step`, the default): Heun's method for the whole step::

    speed       V^n at the boundary of psi^n, with |grad b^n| of the last accepted b (its mesh's
                boundary projected onto this one)
    extension   V^n to the grid
    predictor   psi* = psi^n + dt E(psi^n; V^n) (semi-implicit curvature preconditioner)
    mesh        of the zero contour of psi*; b^n, b^{n-1} transferred; b^{n+1} by BDF2 on it;
                its flux; V* at the boundary of psi*
    corrector   psi^{n+1} = psi^n + dt (E(psi^n; V^n) + E(psi*; V*)) / 2

so b, the geometry it is solved on and the speed are all at the matching time levels (one mesh and
one Newton solve per step, as for "first").

Both take the step through :class:`~fem_cell.fe.timestep.StepControl` (the CFL limit of the step's
own speed, halvings after a failed Newton solve) and return a :class:`Step`: the next psi and
everything an acceptance or an error estimate needs (the predicted psi, both speeds). Neither
changes the :class:`~fem_cell.fe.state.FEState` it is given.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import SolverFailure
from .actin import NewtonInfo
from .boundary import BoundarySample, BoundarySpeed, BoundaryValues, project_onto, sample_boundary
from .flux import BoundaryFlux
from .motion import Predicted
from .stages import CellBoundary, Stages, StepRates, cell_boundary, extend, flux_at, solve_b, speed_at
from .state import FEState, FluxAtStart
from .timestep import MAX_HALVINGS, StepControl
from .transfer import TransferInfo

__all__ = ["Step", "BStage", "HeunTrial", "lie_step", "heun_step", "heun_trial", "b_stage", "COUPLING_STEPS",
           "check_finite"]


class BStage(NamedTuple):
    """The b solve of a trial and the speed it gives at the boundary.

    Attributes
    ----------
    newton : NewtonInfo or None
        ``None`` without the flux term (b is not solved).
    flux : BoundaryFlux or None
    speed : BoundarySpeed
    """

    newton: NewtonInfo | None
    flux: BoundaryFlux | None
    speed: BoundarySpeed


class HeunTrial(NamedTuple):
    """One try of the second-order step at a step size: the predictor, b on the predicted domain, its speed."""

    predicted: Predicted
    contour: NDArray[np.float64]
    transfer: TransferInfo | None
    b: BStage


class Step(NamedTuple):
    """One step of a coupling, not yet accepted.

    Attributes
    ----------
    dt : float
        The step size taken (the requested one, or halved).
    psi : (nx, ny) ndarray
        psi^{n+1}, before the reinitialisation.
    predicted : (nx, ny) ndarray or None
        The second-order coupling's predictor psi* (``psi`` is its corrector); ``None`` for ``"first"``.
    rates : StepRates
        The speeds, b solve and mesh of the step (:func:`fem_cell.fe.stages.record_step`); ``rates.start``
        is the speed at ``t^n`` of the second-order coupling, ``rates.speed`` the b stage's.
    dt_cap : float
        The CFL limit of the accepted speed (the next step's cap).
    flux_end : FluxAtStart or None
        |grad b| of the new b on its mesh's boundary: the next step's start (second order).
    """

    dt: float
    psi: NDArray[np.float64]
    predicted: NDArray[np.float64] | None
    rates: StepRates
    dt_cap: float
    flux_end: FluxAtStart | None


def check_finite(psi: NDArray[np.float64], state: FEState, dt: float) -> None:
    """:class:`SolverFailure` when a step from ``state`` of ``dt`` made psi non-finite."""
    if not np.all(np.isfinite(psi)):
        raise SolverFailure(f"fe: the level set became non-finite at t = {state.t + dt:.6g} "
                            f"(step {state.steps + 1}); reduce time.dt (used {dt:.4g})",
                            t=state.t + dt, step=state.steps + 1)


def b_stage(st: Stages, state: FEState, sample: BoundarySample, psi: NDArray[np.float64], dt: float
            ) -> BStage | NewtonInfo:
    """b solve, flux and speed at the sample points of ``psi``'s boundary; the NewtonInfo of a failed solve."""
    newton = flux = grad_b = None
    if st.solver is not None:
        newton = solve_b(st, dt, state.t)
        if not newton.converged:
            return newton
        flux, grad_b = flux_at(st, sample)
    return BStage(newton, flux, speed_at(st, sample, psi, state.grid, grad_b))


def _take(st: Stages, state: FEState, dt: float, trial: Callable[[float], object],
          vmax: Callable[[object], float]) -> tuple[float, object, float]:
    """``trial`` through the step control from the state's cap: ``(dt taken, its result, the next cap)``."""
    control = StepControl(st.opts.cfl, state.h, state.dt_cap)
    failed: list[NewtonInfo] = []

    def attempt(d: float):
        result = trial(d)
        if isinstance(result, NewtonInfo):
            failed.append(result)
            return None
        return result

    taken = control.take(dt, attempt, vmax, t=state.t)
    if taken is None:
        raise SolverFailure(
            f"fe: Newton did not converge at t = {state.t:.6g} (step {state.steps + 1}) even after {MAX_HALVINGS} "
            f"halvings of dt = {dt:.4g} (last: {failed[-1] if failed else None}); reduce time.dt or refine "
            "method.fe.mesh_size", t=state.t, step=state.steps)
    return taken.dt, taken.result, control.cap


def lie_step(st: Stages, state: FEState, here: CellBoundary, dt: float) -> Step:
    """First-order coupling: b on the mesh of psi^n, then psi moved with the speed it gives."""
    sample = sample_boundary(here.spline, state.h)
    transfer = st.meshes.place(here.spline, here.contour, state.mesh_size) if st.meshes is not None else None
    dt, b, cap = _take(st, state, dt, lambda d: b_stage(st, state, sample, state.psi, d), lambda b: b.speed.vmax)
    Vg = extend(st, state.grid, state.psi, b.speed)
    with st.timer("eno"):
        psi = st.motion.move(state.grid, state.psi, Vg, dt)
    rates = StepRates(dt, b.speed, None, b.newton, b.flux, transfer, here.contour)
    return Step(dt, psi, None, rates, cap, None)


def heun_trial(st: Stages, state: FEState, Vg0: NDArray[np.float64], dt: float) -> HeunTrial | NewtonInfo:
    """Predictor, mesh of psi*, b by BDF2 there, V* at its boundary; the NewtonInfo of a failed solve."""
    with st.timer("eno"):
        pred = st.motion.predict(state.grid, state.psi, Vg0, dt)
    check_finite(pred.psi, state, dt)
    there = cell_boundary(st, pred.psi, state.grid, state.mesh_size, state.t + dt, state.steps + 1)
    sample = sample_boundary(there.spline, state.h)
    transfer = (st.meshes.place(there.spline, there.contour, state.mesh_size) if st.meshes is not None
                else None)
    b = b_stage(st, state, sample, pred.psi, dt)
    if isinstance(b, NewtonInfo):
        return b
    return HeunTrial(pred, there.contour, transfer, b)


def heun_step(st: Stages, state: FEState, here: CellBoundary, dt: float) -> Step:
    """Second-order coupling: Heun's predictor-corrector for psi, b by BDF2 on the predicted domain."""
    sample = sample_boundary(here.spline, state.h)
    grad_b = None
    if st.solver is not None:
        grad_b = (np.zeros(len(sample.points)) if state.flux_start is None
                  else project_onto(state.flux_start.values, sample.points))
    speed0 = speed_at(st, sample, state.psi, state.grid, grad_b)
    Vg0 = extend(st, state.grid, state.psi, speed0)
    dt, trial, cap = _take(st, state, dt, lambda d: heun_trial(st, state, Vg0, d),
                           lambda tr: max(tr.b.speed.vmax, speed0.vmax))
    Vg1 = extend(st, state.grid, trial.predicted.psi, trial.b.speed)
    with st.timer("eno"):
        psi = st.motion.correct(state.grid, state.psi, trial.predicted, Vg1)
    start_abs = state.flux_start.abs_integral if state.flux_start is not None else 0.0
    fl = trial.b.flux
    rates = StepRates(dt, trial.b.speed, (speed0, start_abs), trial.b.newton, fl, trial.transfer, trial.contour)
    flux_end = (FluxAtStart(BoundaryValues(fl.points, fl.grad_b), fl.abs_integral) if fl is not None else None)
    return Step(dt, psi, trial.predicted.psi, rates, cap, flux_end)


#: ``method.fe.coupling`` -> the function that makes a step.
COUPLING_STEPS: dict[str, Callable[[Stages, FEState, CellBoundary, float], Step]] = {
    "first": lie_step, "second": heun_step}
