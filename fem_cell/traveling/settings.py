r"""Settings of the traveling-domain solver: :class:`TravelingSettings` and the constants behind the defaults.

The fields that are scene keys take their defaults from :data:`fem_cell.schema.SCHEMA` (``[traveling]``;
``degree`` and ``curved`` from ``[method.fe]``), so a caller that leaves one out gets what a scene without it
runs. The settings that are not scene keys are the named constants below, each with its reason.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from ..schema import SCHEMA, default

__all__ = ["MODES", "DEFAULT_MODE", "MESHERS", "TravelingSettings", "SCENE_FIELDS", "settings_from_scene",
           "SIDE_FACTOR", "PAPER_FIT_DEGREE", "PAPER_ITERATIONS", "FIXED_POINT_MAX_ITERATIONS", "QUICK", "BRANCH_TOL", "BRANCH_POINTS",
           "MAX_HALVINGS", "MIN_AREA_RATIO", "PICARD_START", "STABILITY_EDGES", "STABILITY_COLUMNS"]

#: ``"paper"``: the published procedure (shift (4.4), a fixed number of iterations); ``"fixed-point"``: the
#: true fixed point of T.
MODES = ("paper", "fixed-point")
#: The mode of ``fem-cell traveling`` and of every caller that gives none: the true fixed point.
DEFAULT_MODE = "fixed-point"
#: How the field step meshes a shape (:mod:`.fieldstep`).
MESHERS = SCHEMA["traveling"]["mesher"].choices

#: Side of the paper's square grid over the domain's diameter: the paper's "slightly larger" square.
SIDE_FACTOR = 1.1
#: Degree of the paper's least-squares polynomial fit of the flux (section 4).
PAPER_FIT_DEGREE = 12
#: Iterations of paper mode when ``traveling.iterations`` is not set: the paper's 15.
PAPER_ITERATIONS = 15
#: Most iterations of fixed-point mode when ``traveling.iterations`` is not set: Picard's contraction factor
#: is about 0.05 at the paper's parameters (tests/test_traveling_fixedpoint.py), so 60 iterations reach any
#: tolerance above round-off there.
FIXED_POINT_MAX_ITERATIONS = 60
#: ``run_traveling(quick=True)``: a coarse solve for tests and quick studies.
QUICK = {"m": 40, "n": 300, "mesh_size": None}

#: Newton on the fixed-point equations converges quadratically, so a branch point is solved to this residual
#: even when ``traveling.tol`` (a stopping test of Picard iteration) is looser.
BRANCH_TOL = 1e-10
#: Points of a branch when neither ``--points`` nor ``--step`` is given.
BRANCH_POINTS = 20
#: Halvings of the parameter step before a branch is declared ended (the last step is then 1/16 of the first).
MAX_HALVINGS = 4
#: A branch ends when the area falls below this fraction of its first point's (the cell shrinks to nothing).
MIN_AREA_RATIO = 1e-3
#: Picard iterations from the paper's ``g`` before Newton takes over at a branch's first point: enough to be
#: inside Newton's region of convergence (each one cuts the residual by a factor of about 0.05).
PICARD_START = 6

#: Boundary vertices of the linearised problem's mesh (``--stability-edges``): about 1000 unknowns, within the
#: reach of the dense QZ (:data:`~fem_cell.traveling.stability.DENSE_MAX`).
STABILITY_EDGES = 100
#: Leading eigenvalues (other than the translations) written per branch point.
STABILITY_COLUMNS = 4


@dataclass(frozen=True)
class TravelingSettings:
    """Settings of the traveling-domain iteration (defaults: the scene schema's, the paper's section 4, in
    :data:`DEFAULT_MODE`).

    Attributes
    ----------
    mode : {"paper", "fixed-point"}
    n : int
        Half the number of boundary points of the shape step (paper: 2000).
    m : int
        Grid-equivalent resolution: mesh size ``= side_factor * diameter / m`` (paper: 210).
    mesh_size : float or None
        Explicit mesh size (overrides ``m``); also the ``h`` of the paper gradient.
    side_factor : float
        Side of the paper's square over the domain's diameter (:data:`SIDE_FACTOR`).
    degree : int
        Lagrange degree of b.
    curved : bool
        Curved order-2 boundary cells (degree 2).
    mesher : {"mapped", "gmsh"}
        See :mod:`fem_cell.traveling.fieldstep`.
    adjust : float
        The shift parameter of (4.4), paper mode (paper: 5.5).
    fit_degree : int
        Polynomial degree of the paper fit (:data:`PAPER_FIT_DEGREE`).
    modes : int
        Cosine terms of the fixed-point fit.
    iterations : int or None
        Paper mode: iterations done (default :data:`PAPER_ITERATIONS`); fixed-point mode: the maximum
        (default :data:`FIXED_POINT_MAX_ITERATIONS`).
    tol : float
        Fixed-point tolerance on the relative changes of g, s0 and k.
    damping : float
        ``omega`` in ``(0, 1]`` (fixed-point mode).
    """

    mode: str = DEFAULT_MODE
    n: int = default("traveling.n")
    m: int = default("traveling.m")
    mesh_size: float | None = default("traveling.mesh_size")
    side_factor: float = SIDE_FACTOR
    degree: int = default("method.fe.degree")
    curved: bool = default("method.fe.curved")
    mesher: str = default("traveling.mesher")
    adjust: float = default("traveling.adjust")
    fit_degree: int = PAPER_FIT_DEGREE
    modes: int = default("traveling.modes")
    iterations: int | None = default("traveling.iterations")
    tol: float = default("traveling.tol")
    damping: float = default("traveling.damping")

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        if self.mesher not in MESHERS:
            raise ValueError(f"mesher must be one of {MESHERS}, got {self.mesher!r}")
        for name, ok, allowed in (
            ("n", self.n >= 8, "an integer >= 8"),
            ("m", self.m >= 8, "an integer >= 8"),
            ("mesh_size", self.mesh_size is None or self.mesh_size > 0, "a number > 0 or None"),
            ("side_factor", self.side_factor >= 1.0, "a number >= 1"),
            ("degree", self.degree in (1, 2), "1 or 2"),
            ("curved", not self.curved or self.degree == 2, "true only with degree = 2"),
            ("fit_degree", self.fit_degree >= 0, "an integer >= 0"),
            ("modes", self.modes >= 1, "an integer >= 1"),
            ("iterations", self.iterations is None or self.iterations >= 1, "an integer >= 1 or None"),
            ("tol", self.tol > 0, "a number > 0"),
            ("damping", 0 < self.damping <= 1, "a number in (0, 1]"),
        ):
            if not ok:
                raise ValueError(f"{name} = {getattr(self, name)!r}: must be {allowed}")

    @property
    def max_iterations(self) -> int:
        if self.iterations is not None:
            return self.iterations
        return PAPER_ITERATIONS if self.mode == "paper" else FIXED_POINT_MAX_ITERATIONS

    def mesh_size_for(self, shape: Any) -> float:
        """The field step's mesh size on ``shape``: ``mesh_size``, else ``side_factor`` x its diameter / ``m``."""
        return self.mesh_size or self.side_factor * shape.diameter / self.m

    @property
    def branch_tol(self) -> float:
        """Newton's tolerance at a branch point: ``tol``, at most :data:`BRANCH_TOL`."""
        return min(self.tol, BRANCH_TOL)


#: The :class:`TravelingSettings` fields a scene sets: every ``[traveling]`` key, and the FE element.
SCENE_FIELDS = {**{k: f"traveling.{k}" for k in SCHEMA["traveling"]}, "degree": "method.fe.degree",
                "curved": "method.fe.curved"}


def settings_from_scene(scene: Any, mode: str = DEFAULT_MODE, **options: Any) -> TravelingSettings:
    """:class:`TravelingSettings` from a scene's ``[traveling]`` and ``[method.fe]`` keys, then ``options``.

    Raises
    ------
    ValueError
        For an option that is no field of :class:`TravelingSettings`.
    """
    kw: dict[str, Any] = {}
    if scene is not None:
        kw = {name: scene[key] for name, key in SCENE_FIELDS.items()}
    kw.update(options)
    kw["mode"] = mode
    allowed = {f.name for f in fields(TravelingSettings)}
    unknown = set(kw) - allowed
    if unknown:
        raise ValueError(f"run_traveling: unknown option(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
    return TravelingSettings(**kw)

