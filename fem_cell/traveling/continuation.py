r"""Natural-parameter continuation: a secant predictor, the problem's corrector, and step halving.

The method knows nothing of the problem it continues. A solution is a vector ``u`` at a parameter value
``lambda``; the problem supplies

* ``correct(u_pred, lambda) -> (u, solution)``: a solution at ``lambda`` from the predicted ``u_pred`` (e.g.
  Newton at fixed ``lambda``), raising :class:`~fem_cell.errors.SolverFailure` when it finds none;
* ``accept(lambda, solution) -> reason or None``: takes the new point, or says why the branch ends there.

From the last accepted point ``(lambda_k, u_k)`` the next parameter target is tried with the secant predictor
``u_pred = u_k + (u_k - u_{k-1}) (lambda - lambda_k) / (lambda_k - lambda_{k-1})`` (``u_k`` itself from the
first point); when the corrector fails, the step is halved towards ``lambda_k``, at most ``max_halvings``
times, and a target reached by smaller steps is aimed at again from each of them.
"""

from __future__ import annotations

import logging
import math
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from ..errors import SolverFailure

__all__ = ["Corrector", "secant_predictor", "natural_continuation"]

log = logging.getLogger(__name__)

#: ``correct(u_pred, lambda) -> (u, solution)``; raises :class:`~fem_cell.errors.SolverFailure`.
Corrector = Callable[[NDArray[np.float64], float], tuple[NDArray[np.float64], Any]]


def secant_predictor(values: Sequence[float], us: Sequence[NDArray[np.float64]], value: float
                     ) -> NDArray[np.float64]:
    """``u`` at ``value`` extrapolated linearly from the last two points (a copy of the last with one point)."""
    cur = us[-1]
    if len(values) >= 2 and values[-1] != values[-2]:
        return cur + (cur - us[-2]) * (value - values[-1]) / (values[-1] - values[-2])
    return cur.copy()


def natural_continuation(correct: Corrector, start: tuple[float, NDArray[np.float64]], targets: Sequence[float],
                         accept: Callable[[float, Any], str | None], max_halvings: int,
                         name: str = "lambda") -> str | None:
    """Follow a solution from ``start = (targets[0], u_0)`` through ``targets`` (monotone).

    Parameters
    ----------
    correct : Corrector
    start : (float, array)
        The first point, already accepted.
    targets : sequence of float
        Parameter values to reach, from the start's on.
    accept : callable
        ``accept(lambda, solution)`` for every corrected point; a string ends the branch (the point is not kept).
    max_halvings : int
        Halvings of a failing step before the branch ends.
    name : str
        The parameter's name in the messages.

    Returns
    -------
    str or None
        Why the branch ended before the last target, or ``None``.
    """
    values, us = [start[0]], [start[1]]
    dp_max = max(np.diff(targets)) if len(targets) > 1 else 0.0
    i_target = 1
    while i_target < len(targets):
        target = targets[i_target]
        value = target
        last_exc = ""
        for _halving in range(max_halvings + 1):
            try:
                u, solution = correct(secant_predictor(values, us, value), value)
                break
            except SolverFailure as exc:
                last_exc = str(exc)
            log.info("continuation: %s = %.6g failed (%s); halving the step", name, value, last_exc)
            value = values[-1] + 0.5 * (value - values[-1])
        else:
            return (f"no solution beyond {name} = {values[-1]:.6g} (tried down to {name} = {value:.6g} after "
                    f"{max_halvings} step halvings: {last_exc})")
        reason = accept(value, solution)
        if reason is not None:
            return reason
        values.append(value)
        us.append(u)
        if math.isclose(value, target, rel_tol=0, abs_tol=1e-12 * dp_max):
            i_target += 1
    return None
