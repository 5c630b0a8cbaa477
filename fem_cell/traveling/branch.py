r"""The branch of traveling domains as data: its parameter, targets, points, and why it ended.

Nothing here solves anything: :mod:`.branch_solver` computes a :class:`Branch`, :mod:`.branch_output` writes it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import SceneError
from ..model import ModelParams
from ..schema import derived_Vd
from ..shapes import self_intersections
from .settings import BRANCH_POINTS, TravelingSettings

__all__ = ["CONTINUABLE", "check_points_step", "parse_range", "params_at", "branch_targets", "BranchPoint",
           "Branch", "end_reason"]

#: Model parameters the branch can be followed in.
CONTINUABLE = ("beta", "Vd", "C2", "b0", "gamma")


def check_points_step(points: int | None, step: float | None) -> None:
    """:class:`SceneError` (one line) unless the branch's targets are given by ``points >= 2`` or ``step > 0``.

    Neither given: :data:`~fem_cell.traveling.settings.BRANCH_POINTS` points. The one place of this check
    (:func:`~fem_cell.traveling.branch_solver.continue_branch` and :func:`~fem_cell.traveling.run.run_continuation`).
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


def branch_targets(start: float, stop: float, points: int | None = None, step: float | None = None) -> list[float]:
    """The parameter values a branch aims at: ``points`` equally spaced from ``start`` to ``stop`` (default
    :data:`~fem_cell.traveling.settings.BRANCH_POINTS`), or ``start, start + step, ...`` up to ``stop``."""
    if step is not None:
        n_int = max(1, int(math.ceil((stop - start) / step - 1e-9)))
        return [min(start + i * step, stop) for i in range(n_int + 1)]
    return list(np.linspace(start, stop, BRANCH_POINTS if points is None else int(points)))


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


def end_reason(pt: BranchPoint, first_area: float, min_area_ratio: float) -> str | None:
    """Why the branch ends at ``pt`` (the cell shrank to nothing, the boundary touches itself), or ``None``."""
    if pt.area < min_area_ratio * first_area:
        return (f"the cell shrinks to nothing (area {pt.area:.3g} < {min_area_ratio:g} x the area "
                f"{first_area:.3g} at the start)")
    poly = pt.polygon[:: max(1, len(pt.polygon) // 1000)]
    if self_intersections(poly):
        return "the boundary touches itself (self-intersecting polygon)"
    return None
