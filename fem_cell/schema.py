"""The scene schema: every key of a scene file, its type, default, bounds and meaning, in one table.

:data:`SCHEMA` is the single source of the defaults: the scene reader (:mod:`fem_cell.scene`) fills a
scene from it, and every option class and keyword argument of fem_cell that is a scene setting takes its
default from it (:func:`default`), or has none. This module holds data only: it imports nothing of
fem_cell's physics, so that the model, the solvers and the scene reader can all import it.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any, Callable

from .methods import METHODS

__all__ = ["Key", "SCHEMA", "TOP", "SHAPE_KINDS", "TERMS", "FLUX_FORMS", "default", "derived_Vd", "PAPER_H", "PAPER_B0", "PAPER_T"]

#: The paper's grid spacing (section 3: 180 x 90 cells over 6 x 3).
PAPER_H = 1.0 / 30.0
#: The paper's actin density on the boundary and at t = 0.
PAPER_B0 = 20.0
#: The paper's end time: 50000 steps of dt = h^2/(5 b0) at h = 1/30.
PAPER_T = 50000 * PAPER_H**2 / (5 * PAPER_B0)


@dataclass(frozen=True)
class Key:
    """One scene key: its type, default, and the constraint on its value."""

    kind: str  # "float", "int", "bool", "str", "floats", "strs", "path", "numbers" (a table name -> number)
    default: Any
    doc: str
    choices: tuple | None = None
    length: int | None = None  # for list kinds
    check: Callable[[Any], bool] | None = None
    allowed: str = ""  # human description of `check`
    optional: bool = False  # default None means "chosen by the method / derived"


def _pos(x) -> bool:
    return x > 0


def _nonneg(x) -> bool:
    return x >= 0


POSITIVE = dict(check=_pos, allowed="a number > 0")
NONNEG = dict(check=_nonneg, allowed="a number >= 0")

#: The initial shapes (:mod:`fem_cell.shapes` draws them; "polygon" is read from ``shape.file``).
SHAPE_KINDS = ("circle", "ellipse", "peanut", "petal", "polygon")
#: The terms of V_n a scene may switch on or off (:mod:`fem_cell.model` gives their meaning).
TERMS = ("protrusion", "curvature", "flux")
#: Allowed values of ``model.flux_form`` and the factor f multiplying Laplacian(b^2/2).
FLUX_FORMS = {"half": 1.0, "full": 2.0}


def derived_Vd(beta: float) -> float:
    """The default rear retraction speed ``Vd = 2 beta / pi^2`` (the paper's)."""
    return 2.0 * beta / math.pi**2


#: Every key of a scene, by section. Nested sections are written "method.fe".
#: The section name of the scene's top-level keys (written before any ``[section]`` of the file).
TOP = ""

SCHEMA: dict[str, dict[str, Key]] = {
    TOP: {
        "accuracy": Key("float", 1e-3, "the relative accuracy asked of area, perimeter and speed: sets the time "
                        "step's tolerance and the resolution (cells and triangles per cell diameter) together; "
                        "explicit time.rtol, grid.h or method.fe.mesh_size override it (1e-4: the fine setting)",
                        check=lambda a: 0 < a < 0.1, allowed="a number in (0, 0.1)"),
    },
    "model": {
        "b0": Key("float", PAPER_B0, "actin density on the boundary and at t = 0", **POSITIVE),
        "beta": Key("float", 5.0, "protrusion strength (front speed 2 beta/s0^2)", **POSITIVE),
        "Vd": Key("float", None, "rear retraction speed; default 2 beta/pi^2", optional=True, **POSITIVE),
        "C2": Key("float", 1.0, "curvature coefficient of V_n", **NONNEG),
        "gamma": Key("float", 1.0, "depolymerisation rate", **NONNEG),
        "terms": Key("strs", list(TERMS), "terms of V_n that are on", choices=TERMS),
        "flux_form": Key(
            "str", "half", "'half': Laplacian(b^2/2) of (2.3); 'full': Laplacian(b^2) of (4.1)",
            choices=tuple(FLUX_FORMS),
        ),
    },
    "shape": {
        "kind": Key("str", "circle", "initial shape", choices=SHAPE_KINDS),
        "center": Key(
            "floats", None, "centre (circle, ellipse; default (0,0)) or offset (peanut, petal; default "
            "(1.5,1.5) as printed); for a polygon, where its centroid is moved (default: not moved)",
            length=2, optional=True,
        ),
        "radius": Key("float", 0.5, "circle radius", **POSITIVE),
        "a": Key("float", 0.4, "ellipse semi-axis along x", **POSITIVE),
        "b": Key("float", 0.7, "ellipse semi-axis along y", **POSITIVE),
        "file": Key("path", None, "polygon file, 'x, y' per line (closed implicitly if the last point is not the "
                    "first); or a gmsh .geo file (e.g. meshes/petal.geo): the boundary of its surface, n_points vertices",
                    optional=True),
        "params": Key("numbers", None, "parameters of a .geo shape.file (its DefineConstant names), e.g. "
                      "{ N = 512 }; default: the file's own values", optional=True),
        "n_points": Key("int", 2000, "points sampled on a parametric shape or a .geo shape.file's boundary",
                        check=lambda n: n >= 16, allowed="an integer >= 16"),
    },
    "grid": {
        "extent": Key("floats", [-1.5, 4.5, -1.5, 1.5], "background grid [xmin, xmax, ymin, ymax]", length=4),
        "h": Key("float", PAPER_H, "grid spacing (paper: 1/30, 180 x 90 cells over 6 x 3)", **POSITIVE),
        "follow": Key("bool", False, "shift the grid by whole cells to keep the cell centred"),
    },
    "time": {
        "T": Key("float", PAPER_T, "end time (paper: 50000 steps of h^2/(5 b0) = 0.5556)", **POSITIVE),
        "dt": Key("float", None, "time step; default: each method picks a stable one", optional=True, **POSITIVE),
    },
    "method": {
        "name": Key("str", "fe", "solver: " + ", ".join(f"'{k}' ({d})" for k, (_, d) in METHODS.items()),
                    choices=tuple(METHODS)),
    },
    "method.fe": {
        "mesh_size": Key("float", 0.05, "target triangle size of the cell mesh", **POSITIVE),
        "degree": Key("int", 1, "Lagrange degree of b", choices=(1, 2)),
        "curved": Key("bool", False, "order-2 (curved) boundary cells; for degree 2"),
        "time_scheme": Key("str", "bdf1", "b time stepping: 'bdf1' (backward Euler) or 'bdf2'",
                           choices=("bdf1", "bdf2")),
        "curvature": Key("str", "semi-implicit", "curvature term of the level set", choices=("semi-implicit",
                                                                                                "explicit")),
        "coupling": Key("str", "second", "time coupling of the step: 'first' (b by time_scheme on the domain at "
                        "t^n, then psi moved with that speed: Lie splitting, first order) or 'second' (Heun for "
                        "the whole step: psi* predicted with the speed at t^n, b by BDF2 on the predicted domain, "
                        "psi^{n+1} from the average of the two speeds; second order, time_scheme not used)",
                        choices=("first", "second")),
        "outside": Key("str", "extrapolate", "what b gets, when moved to the new mesh, at points outside the old "
                       "one (where the boundary advanced): 'extrapolate' (the nearest boundary cell's polynomial "
                       "continued outward: O(d^2) at a distance d; straight-sided meshes, curved ones use 'b0') or "
                       "'b0' (the boundary value: O(d), which leaves an O(h) error in the flux that a smaller dt "
                       "does not remove)", choices=("extrapolate", "b0")),
        "mesh_motion": Key("str", "ale", "how the cell mesh follows the boundary: 'ale' (the mesh's nodes move "
                           "with the boundary, b keeps its nodal values and its equation gets the node-velocity "
                           "term; a new gmsh mesh only when triangles or boundary spacing drift too far; curved "
                           "meshes are remeshed every step) or 'remesh' (gmsh meshes every step's boundary and b "
                           "is transferred)", choices=("ale", "remesh")),
        "transfer": Key("str", "recovered", "how a P1 b is read at the new mesh's nodes: 'recovered' (the P1 "
                        "values corrected by nodal gradients recovered from b: the interpolation's O(h^2) bias "
                        "cancelled, the bias that otherwise adds up over the remeshes of a run) or "
                        "'interpolate' (the P1 function as it is); P2 and curved meshes: as they are",
                        choices=("recovered", "interpolate")),
        "transport": Key("str", "weno5", "one-sided differences of the level set's Godunov transport: 'weno5' "
                         "(fifth order where psi is smooth, Jiang-Peng) or 'eno2' (second order, the paper's)",
                         choices=("weno5", "eno2")),
        "extension": Key("str", "cubic", "how the boundary speed is read at a grid node's closest boundary "
                         "point: 'cubic' (the cubic through the nearer edge's vertices and their neighbours; "
                         "third order along the boundary) or 'linear' (between the edge's two vertices: second "
                         "order, and it shrinks a speed that varies like cos(phi) by (kappa ds)^2/12, so the "
                         "cell crawls that much slower)", choices=("cubic", "linear")),
        "contour": Key("str", "cubic", "vertices of the zero contour the mesh is built on: 'cubic' (the root of "
                       "the cubic through four nodes along each grid edge, fourth order) or 'linear' (marching "
                       "squares' linear root, second order and biased inward on a convex cell)",
                       choices=("cubic", "linear")),
        "reinit_area": Key("str", "contour", "what the reinitialisation keeps: 'contour' (a constant shift "
                           "restores the area of the cubic-root contour's spline: the zero set's to O(h^4)) or "
                           "'subcell' (the area of psi's piecewise linear interpolant; moves the zero set by "
                           "O(h^2) where |grad psi| was not 1)", choices=("contour", "subcell")),
        "curvature_order": Key("int", 4, "order of the central differences of the grid's kappa |grad psi| in "
                               "the semi-implicit curvature motion: 4 or 2 (the second-order stencil moves the "
                               "contour with a curvature about (kappa h)^2 / 6 too small)", choices=(4, 2)),
        "cfl": Key("float", 0.5, "advective CFL number of the level set", check=lambda c: 0 < c <= 1,
                   allowed="a number in (0, 1]"),
        "reinit_every": Key("int", 10, "reinitialise psi every J steps", check=lambda n: n >= 1,
                            allowed="an integer >= 1"),
        "newton_rtol": Key("float", 1e-10, "Newton relative tolerance", **POSITIVE),
        "newton_max_it": Key("int", 25, "Newton iterations before dt is halved", check=lambda n: n >= 1,
                             allowed="an integer >= 1"),
    },
    "method.fd": {
        "reinit_every": Key("int", 100, "reinitialise psi every J steps (paper: 100)", check=lambda n: n >= 1,
                            allowed="an integer >= 1"),
        "reinit_band": Key("float", 50.0, "half-width alpha of the reinitialisation band, in grid cells "
                           "(paper: alpha = 50)", **POSITIVE),
        "velocity_lag": Key("int", 100, "velocity from centroid differences over this many steps (paper: 100)",
                            check=lambda n: n >= 1, allowed="an integer >= 1"),
        "reinit_subcell": Key("str", "second-order", "sub-cell fix of the reinitialisation: 'second-order' "
                              "(du Chene-Min-Gibou), 'rs' (Russo-Smereka), 'none' (plain smoothed-sign SSO)",
                              choices=("second-order", "rs", "none")),
        "reinit_preserve_area": Key("bool", True, "add the constant to psi after each reinitialisation that keeps "
                                    "its sub-cell area (removes the O(h^2) per-call drift of the contour)"),
        "ghost": Key("str", "snap", "ghost values of FTCS: 'snap' (linear extrapolation; a node closer than "
                     "theta_min h to the boundary is interpolated), 'linear' (extrapolation with theta clamped "
                     "at theta_min), 'node' (b = b0 at the outside node)", choices=("snap", "linear", "node")),
        "theta_min": Key("float", 0.25, "smallest boundary fraction theta of the ghost extrapolation",
                         check=lambda x: 0 < x <= 1, allowed="a number in (0, 1]"),
        "gradb_outside": Key("str", "extend", "|grad b| at nodes outside the cell: 'extend' (constant along "
                             "normals), 'b0' (b = b0 outside, same forward differences), 'zero'",
                             choices=("extend", "b0", "zero")),
        "extension_band": Key("float", 6.0, "width of the 'extend' band outside the cell, in grid cells",
                              **POSITIVE),
        "perimeter": Key("str", "paper", "perimeter in s0 = P/2: 'paper' (int div n dA) or 'contour' (length "
                         "of the zero contour)", choices=("paper", "contour")),
        "kappa_clip": Key("bool", True, "limit |kappa| to 1/h at the nodes (far from the boundary)"),
        "blowup_tol": Key("float", 1e-3, "stop when max b > b0 (1 + blowup_tol) (maximum principle; the ghost "
                          "extrapolation overshoots b0 by up to ~1e-5 relative in stable runs)", **POSITIVE),
    },
    "output": {
        "dir": Key("str", "out", "output folder (relative to the working directory); --out overrides"),
        "every": Key("float", None, "time between field outputs; default T/10", optional=True, **POSITIVE),
        "fields": Key("bool", True, "write the fields for ParaView (VTK files and .pvd time series)"),
        "plots": Key("bool", True, "write PNG plots"),
        "view": Key("bool", False, "after the run, draw cell.png and crawl.gif with pyvista (as fem-cell view DIR; "
                    "needs output.fields)"),
    },
    "traveling": {
        "n": Key("int", 2000, "points on the half boundary of the shape step (paper: n = 2000)",
                 check=lambda n: n >= 8, allowed="an integer >= 8"),
        "m": Key("int", 210, "mesh size = 1.1 x diameter / m, the paper's m x m grid (paper: 210)",
                 check=lambda n: n >= 8, allowed="an integer >= 8"),
        "mesh_size": Key("float", None, "explicit mesh size (and h of the paper gradient); default from m",
                         optional=True, **POSITIVE),
        "adjust": Key("float", 5.5, "paper mode: the shift (4.4) of the fitted flux (paper: 5.5)"),
        "iterations": Key("int", None, "iterations (paper mode, default 15) or their maximum (fixed-point, "
                          "default 60)", optional=True, check=lambda n: n >= 1, allowed="an integer >= 1"),
        "tol": Key("float", 1e-8, "fixed-point mode: tolerance on the relative change of g, s0 and k", **POSITIVE),
        "mesher": Key("str", "mapped", "'mapped': one disk mesh mapped onto each shape (smooth map T); "
                      "'gmsh': a new mesh per iteration", choices=("mapped", "gmsh")),
        "modes": Key("int", 8, "fixed-point mode: cosine terms of the flux fit", check=lambda n: n >= 1,
                     allowed="an integer >= 1"),
        "damping": Key("float", 1.0, "fixed-point mode: relaxation omega of g <- (1-omega) g + omega T(g)",
                       check=lambda w: 0 < w <= 1, allowed="a number in (0, 1]"),
    },
}


def default(dotted: str) -> Any:
    """The schema default of a key: ``default("method.fe.cfl")`` (a copy; ``None`` for derived defaults)."""
    sec, _, name = dotted.rpartition(".")
    return copy.deepcopy(SCHEMA[sec][name].default)
