r"""Field step of the traveling-domain map: b in the moving frame on the shape of the shape step.

On the domain of :func:`~fem_cell.traveling.shooting.solve_shape` this
solves, with the FE core (:func:`fem_cell.fe.actin.ActinSolver.solve_steady`,
Newton + PETSc's own LU)::

    f div(b grad b) + k b_x - gamma b = 0  in Omega,   b = b0 on dOmega

(``f = 1`` for Laplacian(b^2/2), ``f = 2`` for the printed Laplacian(b^2)) and
returns ``|grad b|`` against the normal angle in two ways:

* :func:`fe_boundary_flux` -- the variationally consistent (residual) flux
  of :mod:`fem_cell.fe.flux`, the same as the time-dependent FE solver;
* :func:`paper_gradient` -- the paper's ``(b0 - b(Q_i))/h`` at the edge
  midpoints ``P_i`` of the ``2n``-gon, ``Q_i = P_i - h n_i``, with the normal
  angle ``(phi_i + phi_{i+1})/2``; ``b(Q_i)`` by FE point evaluation.

Meshes. Two meshers are offered:

* ``"mapped"`` (default): one gmsh mesh of the unit disk, built once, is
  mapped onto every new shape by ``rho (cos t, sin t) -> rho X(t L / 2 pi)``,
  ``X(s)`` the boundary by arc length (a bijection for a domain star-shaped
  about the origin, as the convex traveling shapes are). The mesh topology
  is then the same in every iteration, so the discrete map ``T_h`` is a smooth
  function of ``g`` and its fixed point can be resolved to round-off.
* ``"gmsh"``: a new gmsh mesh of every shape (:func:`fem_cell.fe.meshing.mesh_polygon`),
  as the paper made a new grid each iteration; ``T_h`` then jumps with the
  mesh, and a fixed-point iteration stalls at that noise level.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import SolverFailure
from ..fe import dolfinx_compat as compat
from ..fe.actin import ActinSolver, NewtonInfo
from ..fe.exact import circle
from ..fe.meshing import CellMesh, ResampledBoundary, mesh_polygon, resample_polygon
from ..fe.spline import PeriodicSpline
from ..model import ModelParams
from ..schema import default
from .settings import MESHERS
from .shooting import TravelingShape

__all__ = ["arclength_boundary", "DiskMap", "FieldSolver", "FieldResult", "fe_boundary_flux",
           "paper_gradient", "fold_angle"]

log = logging.getLogger(__name__)


def fold_angle(phi: NDArray[np.float64]) -> NDArray[np.float64]:
    """Map normal angles to ``[0, pi]`` by the symmetry about the x-axis (``phi -> |phi|`` mod ``2 pi``)."""
    return np.abs(np.remainder(np.asarray(phi, dtype=float) + math.pi, 2.0 * math.pi) - math.pi)


def arclength_boundary(shape: TravelingShape, size: float, segments: int | None = None) -> ResampledBoundary:
    """The shape's boundary as a periodic spline in exact arc length, resampled at about ``size``
    (or at exactly ``segments`` points).

    The shape step returns points equally spaced in arc length, so the
    spline's parameter is the arc length itself (no chord-length estimate).
    """
    pts = shape.polygon
    length = 2.0 * shape.s0
    s = np.linspace(0.0, length, len(pts) + 1)
    spline = PeriodicSpline.interpolate(s, np.vstack([pts, pts[:1]]))
    m = segments if segments is not None else max(12, int(math.ceil(length / size)))
    st = np.linspace(0.0, length, 2 * m + 1)[:-1]
    samples = spline(st)
    return ResampledBoundary(samples[0::2].copy(), samples[1::2].copy(), length, spline)


class DiskMap:
    """A unit-disk mesh mapped onto star-shaped domains (the ``"mapped"`` mesher).

    Parameters
    ----------
    segments : int
        Boundary edges ``M`` (the mesh size on a domain of perimeter ``L`` is
        about ``L / M``).
    order : int
        Geometry order (2: curved boundary).
    """

    def __init__(self, segments: int, order: int = 1):
        if segments < 12:
            raise ValueError(f"segments must be >= 12, got {segments}")
        self.segments, self.order = int(segments), int(order)
        # size a little above 2 pi / M so that ceil(length / size) is exactly M
        size = 2.0 * math.pi / (segments - 0.5)
        ref = mesh_polygon(resample_polygon(circle(1.0, n=max(4000, 8 * segments)), size), size, order=order)
        if len(ref.boundary) != segments:
            raise RuntimeError(f"reference disk has {len(ref.boundary)} boundary edges, expected {segments}")
        self.cell_mesh = ref
        self.mesh = ref.mesh
        x = self.mesh.geometry.x
        self._rho = np.hypot(x[:, 0], x[:, 1])
        self._rho[np.abs(self._rho - 1.0) < 1e-6] = 1.0  # boundary nodes exactly on the unit circle
        self._theta = np.remainder(np.arctan2(x[:, 1], x[:, 0]), 2.0 * math.pi)
        # boundary vertex i of the reference sits at angle 2 pi i / M (arc length on the unit circle)
        self._theta_b = np.remainder(np.arctan2(ref.boundary[:, 1], ref.boundary[:, 0]), 2 * math.pi)
        self._p1_cells = compat.geometry_dofmap(self.mesh)[:, :3]

    def map_to(self, rb: ResampledBoundary) -> CellMesh:
        """Move the mesh onto the boundary ``rb`` (in place) and return its :class:`CellMesh`."""
        if len(rb.points) != self.segments:
            raise ValueError(f"rb has {len(rb.points)} points, the reference disk {self.segments}")
        scale = rb.length / (2.0 * math.pi)
        xb = rb.spline(self._theta * scale)
        x = self.mesh.geometry.x
        x[:, 0] = self._rho * xb[:, 0]
        x[:, 1] = self._rho * xb[:, 1]
        p = x[self._p1_cells]
        det = (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0])
        if det.min() <= 0:
            raise SolverFailure("traveling field step: the mapped disk mesh folded (the shape is not star-shaped "
                                "about the origin); use mesher = 'gmsh'")
        boundary = rb.spline(self._theta_b * scale)
        mid = rb.midpoints if self.order == 2 else 0.5 * (boundary + np.roll(boundary, -1, axis=0))
        return CellMesh(self.mesh, self.cell_mesh.facets, boundary, mid, self.order, rb.length / self.segments, rb)


@dataclass
class FieldResult:
    """Outcome of one field step.

    Attributes
    ----------
    cell_mesh : CellMesh
    b : dolfinx.fem.Function
        The solution (owned by the solver; valid until the next solve).
    newton : NewtonInfo
    """

    cell_mesh: CellMesh
    b: Any
    newton: NewtonInfo


class FieldSolver:
    """Solves the moving-frame problem on successive shapes, reusing the compiled forms.

    Parameters
    ----------
    params : ModelParams
    mesh_size : float
        Target triangle size.
    degree : int
        Lagrange degree of b (1 or 2).
    curved : bool
        Order-2 (curved) boundary cells (needs ``degree = 2``).
    mesher : {"mapped", "gmsh"}
        See the module docstring.
    rtol : float
        Newton tolerance (relative increment).
    """

    def __init__(self, params: ModelParams, mesh_size: float, degree: int = default("method.fe.degree"),
                 curved: bool = default("method.fe.curved"), mesher: str = default("traveling.mesher"),
                 rtol: float = 1e-11):
        if mesher not in MESHERS:
            raise ValueError(f"mesher must be one of {MESHERS}, got {mesher!r}")
        if not (mesh_size > 0 and math.isfinite(mesh_size)):
            raise ValueError(f"mesh_size must be a positive number, got {mesh_size}")
        if curved and degree < 2:
            raise ValueError("curved = True needs degree = 2")
        self.params, self.mesh_size, self.degree = params, float(mesh_size), int(degree)
        self.order = 2 if curved else 1
        self.mesher = mesher
        self.solver = ActinSolver(params, degree=degree, rtol=rtol)
        self._disk: DiskMap | None = None
        self._prev: NDArray[np.float64] | None = None
        #: Mapped mesher: a fixed number of boundary edges (``None``: ``round(L / mesh_size)`` with hysteresis).
        #: Newton on T fixes it so that every evaluation of ``T_h`` within one solve uses the same mesh.
        self.segments: int | None = None

    def solve(self, shape: TravelingShape) -> FieldResult:
        """Mesh ``shape`` and solve for b with speed ``shape.k``.

        Newton starts from the previous solution (same dofs on the mapped
        mesh; transferred by point evaluation after a gmsh remesh).

        Raises
        ------
        SolverFailure
            If Newton does not converge.
        """
        if self.mesher == "mapped":
            # M = round(L / h) boundary edges, with a little hysteresis: the reference disk is rebuilt only
            # while the perimeter still changes (early iterations), so at a fixed point M depends on the
            # fixed point alone, not on the start
            target = 2.0 * shape.s0 / self.mesh_size if self.segments is None else self.segments
            if self._disk is not None and abs(target - self._disk.segments) > 0.55:
                self._disk, self._prev = None, None
            if self._disk is None:
                self._disk = DiskMap(max(12, int(round(target))), self.order)
            cm = self._disk.map_to(arclength_boundary(shape, 0.0, segments=self._disk.segments))
            self.solver.set_mesh(cm, initial=self.params.b0)
            b_init = self._prev
        else:
            cm = mesh_polygon(arclength_boundary(shape, self.mesh_size), self.mesh_size, order=self.order)
            first = self.solver.cell_mesh is None
            self.solver.set_mesh(cm)  # transfers the previous solution (kept as b1), b0 outside
            b_init = None if first else self.solver.b1.x.array.copy()
        info = self.solver.solve_steady(k=shape.k, b_init=b_init)
        if not info.converged:
            raise SolverFailure(f"traveling field step: Newton for b did not converge ({info.reason} after "
                                f"{info.iterations} iterations, increment {info.increment:.3g}) at k = {shape.k:.6g}")
        self.solver.advance_levels()  # b1 <- b (the next remesh transfers it)
        self._prev = self.solver.b.x.array.copy()
        log.info("field step: %d cells, Newton %d iterations", cm.num_cells, info.iterations)
        return FieldResult(cm, self.solver.b, info)

    def close(self) -> None:
        self.solver.close()


def fe_boundary_flux(field: FieldSolver) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``(phi, |grad b|, weights)`` at the boundary dofs by the consistent residual flux.

    ``phi`` is the normal angle folded to ``[0, pi]``; ``weights`` are the
    lumped boundary masses (arc-length quadrature weights).
    """
    fl = field.solver.flux()
    phi = fold_angle(np.arctan2(fl.normals[:, 1], fl.normals[:, 0]))
    return phi, fl.grad_b.copy(), fl.weights.copy()


def paper_gradient(result: FieldResult, shape: TravelingShape, h: float, b0: float
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The paper's boundary gradient ``(b0 - b(Q_i)) / h`` at the ``2n`` edge midpoints.

    Parameters
    ----------
    result : FieldResult
        The field step on ``shape``.
    shape : TravelingShape
        Gives the ``2n``-gon and the normal angles at its vertices.
    h : float
        The paper's grid size (distance of ``Q_i`` from ``P_i``).
    b0 : float

    Returns
    -------
    phi, grad : numpy.ndarray
        Normal angle ``(phi_i + phi_{i+1})/2`` folded to ``[0, pi]``, and the gradient.
    """
    poly = shape.polygon
    # unwrapped angle along the CCW boundary: 0 .. pi on the upper half, pi .. 2 pi on the lower
    phi = np.where(np.arange(len(poly)) <= len(shape.phi) - 1, shape.polygon_phi,
                   2.0 * math.pi + shape.polygon_phi)
    phi_next = np.roll(phi, -1)
    phi_next[-1] += 2.0 * math.pi
    phi_mid = 0.5 * (phi + phi_next)
    p_mid = 0.5 * (poly + np.roll(poly, -1, axis=0))
    q = p_mid - h * np.column_stack([np.cos(phi_mid), np.sin(phi_mid)])
    msh = result.cell_mesh.mesh
    cells = compat.locate_cells(msh, compat.bb_tree(msh), q)
    if np.any(cells < 0):
        raise SolverFailure(f"paper gradient: {int((cells < 0).sum())} points Q_i = P_i - h n lie outside the "
                            f"mesh (h = {h:.3g} too large for the shape?)")
    bq = compat.eval_function(result.b, q, cells)
    return fold_angle(phi_mid), (b0 - bq) / h
