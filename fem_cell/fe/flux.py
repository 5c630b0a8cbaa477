r"""``|grad b|`` on the cell boundary by the variationally consistent (residual) flux.

For the residual ``F(b; v)`` of :mod:`fem_cell.fe.actin` (volume terms only),
Green's formula gives, for every test function ``v`` that does *not* vanish
on the boundary,

    F(b; v) = integral over dOmega of  f b (grad b . n) v ds.

So with the discrete solution ``b_h`` and the boundary basis functions
``phi_i``, the residual entries ``r_i = F(b_h; phi_i)`` (the rows that the
Dirichlet condition had replaced) are the weighted fluxes, and with
``b = b0`` on the boundary and the lumped boundary mass
``m_i = integral of phi_i ds``

    d b / d n (x_i)  ~=  r_i / (f b0 m_i),        integral of (d b/d n) ds = sum_i r_i / (f b0)

(the second is exact for the discrete solution, since ``sum phi_i = 1`` on the
boundary, which keeps the mass balance of b consistent). ``grad b`` is normal
on the boundary (``b`` is constant there), so ``|grad b| = |d b/d n|``; with
``b <= b0`` inside, ``d b/d n >= 0``. This is the value V_n uses; the
physical flux of b is ``f b0 |grad b|``.

Measured (``docs/fe_solver.md``): first order on straight-sided meshes (the
polygonal boundary), second order with P2 on curved order-2 meshes.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from . import dolfinx_compat as compat
from .locate import nearest_index
from .meshing import CellMesh

__all__ = ["BoundaryFlux", "boundary_flux", "ordered_boundary_points"]


class BoundaryFlux(NamedTuple):
    """Boundary fields of b at the boundary dofs, in counter-clockwise order.

    Attributes
    ----------
    points : (K, 2) ndarray
        Boundary dof positions (P1: the mesh's boundary vertices; P2: vertices
        and edge midpoints interleaved).
    normals : (K, 2) ndarray
        Outward unit normals there (of the boundary spline).
    grad_b : (K,) ndarray
        ``|grad b| = |d b / d n|``.
    integral : float
        ``integral of (d b / d n) ds`` over the boundary (consistent sum; this
        is the one the mass balance of b needs).
    dbdn : (K,) ndarray
        Signed normal derivative ``d b / d n``.
    arclength : (K,) ndarray
        Arc-length position of each point along the boundary spline.
    weights : (K,) ndarray
        Lumped boundary mass ``integral of phi_i ds`` (quadrature weights:
        ``sum(weights * g)`` integrates a boundary field ``g``).
    """

    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    grad_b: NDArray[np.float64]
    integral: float
    dbdn: NDArray[np.float64]
    arclength: NDArray[np.float64]
    weights: NDArray[np.float64]

    @property
    def abs_integral(self) -> float:
        """``integral of |grad b| ds`` by the lumped weights (the flux term of ``integral V_n ds``)."""
        return float(np.dot(self.weights, self.grad_b))


def ordered_boundary_points(cell_mesh: CellMesh, degree: int) -> tuple[NDArray, NDArray, NDArray]:
    """Boundary dof positions of a degree-``degree`` Lagrange space, CCW.

    Returns ``(points, normals, arclength)``.
    """
    rb = cell_mesh.resampled
    m = len(cell_mesh.boundary)
    if degree == 1:
        pts = cell_mesh.boundary
        s = np.arange(m) * (rb.length / m) if rb.arclength is None else rb.arclength[0::2]
    elif degree == 2:
        pts = np.empty((2 * m, 2))
        pts[0::2], pts[1::2] = cell_mesh.boundary, cell_mesh.boundary_mid
        s = np.arange(2 * m) * (rb.length / (2 * m)) if rb.arclength is None else rb.arclength
    else:
        raise ValueError(f"degree must be 1 or 2, got {degree}")
    t = rb.spline(s, 1)
    n = np.column_stack([t[:, 1], -t[:, 0]])
    n /= np.linalg.norm(n, axis=1)[:, None]
    return pts, n, s


def boundary_flux(F_form: Any, bmass_form: Any, b: Any, cell_mesh: CellMesh, b0: float, f: float = 1.0,
                  work: Any = None) -> BoundaryFlux:
    """Residual-based boundary flux of a converged b.

    Parameters
    ----------
    F_form : dolfinx form (rank 1)
        The residual (volume terms, no Dirichlet condition) at ``b``.
    bmass_form : dolfinx form (rank 1)
        ``v ds``: the lumped boundary mass.
    b : dolfinx.fem.Function
        The solution (degree 1 or 2 Lagrange) on ``cell_mesh``.
    cell_mesh : CellMesh
        Its mesh (gives the boundary order and normals).
    b0 : float
        Boundary value of b.
    f : float
        Diffusion factor of the PDE (``params.diffusion_factor``).
    work : PETSc.Vec, optional
        A vector of the right layout to assemble into (avoids an allocation).

    Returns
    -------
    BoundaryFlux
    """
    if b0 == 0 or f == 0:
        raise ValueError(f"b0 and f must be non-zero, got b0={b0}, f={f}")
    V = b.function_space
    degree = compat.element_degree(V)
    vec = work if work is not None else compat.create_vector(F_form)
    compat.assemble_vector(vec, F_form)
    r = vec.array_r.copy()
    compat.assemble_vector(vec, bmass_form)
    mass = vec.array_r.copy()
    if work is None:
        vec.destroy()
    bdofs = compat.boundary_dofs(V, cell_mesh.facets)
    pts, normals, s = ordered_boundary_points(cell_mesh, degree)
    if len(bdofs) != len(pts):
        raise RuntimeError(f"{len(bdofs)} boundary dofs but {len(pts)} boundary points")
    xdof = np.ascontiguousarray(V.tabulate_dof_coordinates()[bdofs, :2])
    idx, d2 = nearest_index(xdof, np.ascontiguousarray(pts, dtype=float))
    dist = np.sqrt(d2)
    tol = 1e-8 * max(1.0, float(np.abs(pts).max()))
    if dist.max() > tol or len(np.unique(idx)) != len(idx):
        raise RuntimeError(f"boundary dofs do not match the boundary points (max distance {dist.max():.3g})")
    dofs = bdofs[idx]
    dbdn = r[dofs] / (f * b0 * mass[dofs])
    integral = float(r[bdofs].sum() / (f * b0))
    return BoundaryFlux(pts.copy(), normals, np.abs(dbdn), integral, dbdn, s, mass[dofs])
