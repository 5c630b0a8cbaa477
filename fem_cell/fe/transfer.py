r"""Transfer of b between the meshes of consecutive steps.

The mesh of ``Omega^{n+1}`` is new every step; the previous time levels of b
(``b^n``, and ``b^{n-1}`` for BDF2) live on older meshes. They are moved onto
the new function space by evaluating them at its dof coordinates. New dofs
outside the old mesh (where the boundary advanced, at a distance d of at most
``V dt``) get, by default, the polynomial of the old cell at the nearest
boundary edge continued to the point (``outside = "extrapolate"``: an
O(d^2) error, exact for polynomials of the element's degree); the
alternative ``"b0"``, the boundary value, errs by O(d |grad b|), and over a
run that leaves an O(h) error in the flux that a smaller dt does not remove
(``tests/test_fe_actin.py``, the growing exact disk).

Evaluating a P1 function at new points errs by ``-1/2 sum_k lambda_k d_k^T H d_k`` (``d_k`` from the
point to the cell's vertices, H the Hessian of b): O(h^2) every step and of one sign where b is convex,
so over the ``T / dt`` remeshes of a run it adds up to ``O(h^2 / dt)``. The default ``rule =
"recovered"`` cancels that term with nodal gradients recovered from b itself (the area-weighted mean of
the triangles' gradients at each vertex, :meth:`fem_cell.fe.locate.CellLocator.evaluate_recovered`):
exact for quadratics when the gradients are, and its error is the gradients' error times the cell size
(``tests/test_fe_transfer.py`` measures both rules' orders). ``"interpolate"`` is the plain evaluation;
P2 spaces are evaluated as they are (already exact for quadratics). On straight-sided meshes the points are located
by :class:`fem_cell.fe.locate.CellLocator` (the same cells and values as DOLFINx's point evaluation,
``tests/test_fe_locate.py``), on curved ones by DOLFINx.

:func:`transfer` is the whole stage: old functions in, new functions out.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Sequence

import numpy as np
from dolfinx import fem

from . import dolfinx_compat as compat
from .locate import CellLocator
from ..schema import SCHEMA, default

__all__ = ["Transferred", "TransferInfo", "transfer"]


class Transferred(NamedTuple):
    """The result of :func:`transfer`.

    Attributes
    ----------
    functions : list of dolfinx.fem.Function
        One per input level, on the new space, in the input order.
    outside : int
        New dofs outside the old mesh (set by the ``outside`` rule).
    """

    functions: list[Any]
    outside: int


class TransferInfo(NamedTuple):
    """The mass book-keeping of one transfer (what moving b to a new mesh did).

    Attributes
    ----------
    mass_old, mass_new : float
        ``integral of b`` on the old mesh and of the transferred b on the new one.
    area_old, area_new : float
        Mesh areas.
    outside : int
        New dofs outside the old mesh (set by the ``outside`` rule).
    """

    mass_old: float
    mass_new: float
    area_old: float
    area_new: float
    outside: int

    @property
    def mass_change(self) -> float:
        """``mass_new - mass_old``."""
        return self.mass_new - self.mass_old

    def excess(self, b0: float) -> float:
        """Mass change not explained by the swept area at density ``b0``: ``dM - b0 dA``."""
        return self.mass_change - b0 * (self.area_new - self.area_old)


#: What new dofs outside the old mesh get (``method.fe.outside``).
OUTSIDE_RULES = SCHEMA["method.fe"]["outside"].choices
#: How P1 values are read at the new dofs (``method.fe.transfer``).
TRANSFER_RULES = SCHEMA["method.fe"]["transfer"].choices


def transfer(levels: Sequence[Any], old_mesh: Any, new_space: Any, b0: float,
             outside: str = default("method.fe.outside"), rule: str = default("method.fe.transfer")) -> Transferred:
    """Move functions from ``old_mesh`` onto ``new_space``; new dofs outside the old mesh by the ``outside`` rule.

    Parameters
    ----------
    levels : sequence of dolfinx.fem.Function
        The old time levels (``b^n``, optionally ``b^{n-1}``), all on one space over ``old_mesh``.
    old_mesh : dolfinx.mesh.Mesh
        Their mesh.
    new_space : dolfinx.fem.FunctionSpace
        The (Lagrange) space on the new mesh.
    b0 : float
        The boundary value: what ``outside = "b0"`` gives the new dofs outside the old mesh.
    outside : {"extrapolate", "b0"}
        ``"b0"``: the boundary value (an O(d) error at a distance d outside, where b continues with
        its boundary slope). ``"extrapolate"``: the polynomial of the old cell at the nearest boundary
        edge, extended to the point (O(d^2) for P1); on straight-sided meshes only, curved meshes use ``"b0"``.
    rule : {"recovered", "interpolate"}
        P1 on straight-sided meshes: ``"recovered"`` corrects the interpolated values with recovered nodal
        gradients (the module docstring), ``"interpolate"`` evaluates the P1 function as it is. Other
        spaces are evaluated as they are.

    Returns
    -------
    Transferred
    """
    if outside not in OUTSIDE_RULES:
        raise ValueError(f"outside must be one of {OUTSIDE_RULES}, got {outside!r}")
    if rule not in TRANSFER_RULES:
        raise ValueError(f"rule must be one of {TRANSFER_RULES}, got {rule!r}")
    pts = new_space.tabulate_dof_coordinates()[:, :2]
    old_space = levels[0].function_space
    if compat.geometry_degree(old_mesh) == 1 and compat.element_degree(old_space) in (1, 2):
        # straight triangles: the bins of the old mesh (built once, here, the one time it is the old mesh)
        # and barycentric coordinates instead of DOLFINx's tree, collisions and evaluation from scratch
        loc = CellLocator(old_space)
        cells, lam = loc.locate(pts)
        inside = cells >= 0

        recovered = rule == "recovered" and loc.degree == 1

        def evaluator(u):
            """``(cells, lam) -> values`` of u; the recovered gradients computed once per level."""
            if recovered:
                G = loc.nodal_gradients(u.x.array)
                return lambda c, lm: loc.evaluate_recovered(u.x.array, G, c, lm)
            return lambda c, lm: loc.evaluate(u.x.array, c, lm)
    else:
        # curved cells: DOLFINx's interpolation between the meshes (0.9+), b0 outside the old one (a curved
        # cell's polynomial cannot be continued through its affine map)
        out = [fem.Function(new_space) for _ in levels]
        return Transferred(out, compat.interpolate_nonmatching(out, list(levels), b0))
    beyond = None
    if outside == "extrapolate" and not inside.all():
        beyond = loc.nearest_boundary_cell(pts[~inside])
    out = []
    for u in levels:
        values = evaluator(u)
        vals = np.full(len(pts), b0)
        vals[inside] = values(cells[inside], lam[inside])
        if beyond is not None:
            vals[~inside] = values(*beyond)
        f = fem.Function(new_space)
        f.x.array[:] = vals
        out.append(f)
    return Transferred(out, int((~inside).sum()))
