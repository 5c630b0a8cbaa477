"""Wall time per stage of a solver step, shared by the FE and FD steppers.

::

    timer = StageTimer(("mesh", "newton"))
    with timer("mesh"):
        ...
    timer.times()            # {"mesh": seconds, "newton": seconds}

A stage not named at construction is added the first time it is timed.
"""

from __future__ import annotations

import time
from typing import Iterable

__all__ = ["StageTimer"]


class _Stage:
    """The context manager of one stage (one object per stage, reused: no allocation per step)."""

    __slots__ = ("_totals", "_name", "_t0")

    def __init__(self, totals: dict[str, float], name: str):
        self._totals, self._name, self._t0 = totals, name, 0.0

    def __enter__(self) -> "_Stage":
        self._t0 = time.perf_counter()
        return self

    def __exit__(self, *exc: object) -> None:
        self._totals[self._name] += time.perf_counter() - self._t0


class StageTimer:
    """Accumulated wall time per named stage.

    Parameters
    ----------
    names : iterable of str
        The stages, in the order :meth:`times` lists them.
    """

    def __init__(self, names: Iterable[str] = ()):
        self._totals: dict[str, float] = {}
        self._stages: dict[str, _Stage] = {}
        for name in names:
            self._add(name)

    def _add(self, name: str) -> _Stage:
        self._totals.setdefault(name, 0.0)
        stage = self._stages[name] = _Stage(self._totals, name)
        return stage

    def __call__(self, name: str) -> _Stage:
        """``with timer(name):`` adds the block's wall time to stage ``name``."""
        stage = self._stages.get(name)
        return stage if stage is not None else self._add(name)

    def times(self) -> dict[str, float]:
        """Seconds per stage so far (a copy)."""
        return dict(self._totals)
