r"""Time-step control of the FE step.

b is implicit, so only the level set limits dt: the advective CFL of the explicitly moved
part of ``V_n``, ``dt <= cfl h / max|V|`` (the curvature term is semi-implicit by default).
A step is tried with the requested dt, first reduced by halvings to the limit the previous
step's speed set (which saves a Newton solve per step), and halved again while this step's
own speed asks for it or its Newton solve fails, at most :data:`MAX_HALVINGS` times.
"""

from __future__ import annotations

import logging
import math
from typing import Callable, NamedTuple, TypeVar

__all__ = ["MAX_HALVINGS", "StepControl", "Attempt"]

log = logging.getLogger(__name__)

#: Largest number of dt halvings in one step (Newton failure or CFL excess).
MAX_HALVINGS = 6

R = TypeVar("R")


class Attempt(NamedTuple):
    """The outcome of :meth:`StepControl.take`: the step size used and what the trial returned."""

    dt: float
    result: object


class StepControl:
    """CFL limit, halvings and the cap from the previous step.

    Parameters
    ----------
    cfl : float
        Advective CFL number.
    h : float
        Grid spacing of the level set.
    cap : float
        The previous step's limit (:attr:`cap`; ``inf`` for the first step).
    """

    def __init__(self, cfl: float, h: float, cap: float = math.inf):
        self.cfl, self.h = float(cfl), float(h)
        self.cap = float(cap)

    def limit(self, vmax: float) -> float:
        """``cfl h / max|V|``."""
        return self.cfl * self.h / max(vmax, 1e-300)

    def start(self, dt: float) -> float:
        """``dt / 2^k``: the largest that does not exceed the previous step's limit (at most ``MAX_HALVINGS``)."""
        step = dt
        while step > self.cap * (1.0 + 1e-9) and step > dt / 2**MAX_HALVINGS:
            step *= 0.5
        return step

    def take(self, dt: float, trial: Callable[[float], R | None], vmax: Callable[[R], float],
             t: float = 0.0) -> Attempt | None:
        """Run ``trial(step)`` until it succeeds within the CFL limit of its own speed.

        ``trial`` returns ``None`` when its Newton solve failed (the step is halved); otherwise
        ``vmax(result)`` is compared with the limit. The last allowed attempt is accepted even
        above the limit. Returns ``None`` when every attempt failed; on success the cap for the
        next step is set from the accepted speed.
        """
        step = self.start(dt)
        for attempt in range(MAX_HALVINGS + 1):
            result = trial(step)
            if result is None:
                step *= 0.5
                continue
            v = vmax(result)
            lim = self.limit(v)
            if step > lim * (1.0 + 1e-9) and attempt < MAX_HALVINGS:
                while step > lim * (1.0 + 1e-9):
                    step *= 0.5
                log.info("fe: t = %.6g: max|V| = %.3g asks for dt <= %.3g, step halved to %.3g", t, v, lim, step)
                continue
            self.cap = lim
            return Attempt(step, result)
        return None
