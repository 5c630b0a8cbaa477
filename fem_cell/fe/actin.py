r"""The nonlinear problem for the actin density b, solved by Newton in DOLFINx.

One residual covers both uses (``a0, a1, a2, c_t, k`` are constants, so the
form is compiled once per degree and reused on every mesh)::

    F(b; v) = c_t (a0 b + a1 b1 + a2 b2) v + f b grad b . grad v - k b_x v + gamma b v   (dx)

* time step (``c_t = 1/dt``): backward Euler ``(a0, a1, a2) = (1, -1, 0)``
  or variable-step BDF2, for ``b_t = f Laplacian(b^2/2) - gamma b``;
* steady moving frame (``c_t = 0``): ``f div(b grad b) + k b_x - gamma b = 0``,
* on a mesh whose nodes move (``ale=True``, :mod:`fem_cell.fe.ale`): the levels are the values at the
  same nodes, so the weights give ``db/dt`` along the nodes, and ``- w . grad b v`` is added with the
  node velocity ``w`` from the same weights applied to the nodes' positions,

with ``b = b0`` on the boundary and ``f = params.diffusion_factor``.
``b1, b2`` are the previous time levels, moved from the previous mesh by
:meth:`ActinSolver.set_mesh` with :func:`fem_cell.fe.transfer.transfer`
(points outside the old mesh: ``method.fe.outside``; P1 values read by ``method.fe.transfer``;
:mod:`fem_cell.fe.transfer`).

Newton: Jacobian by ``ufl.derivative``, PETSc's own sparse LU (nested dissection), the update with homogeneous
Dirichlet rows, converged when ``max|db| <= rtol max|b|`` (or the residual
is below ``atol``); the divergence is reported, not hidden. The Jacobian is refactorised only while the
relative increment exceeds :data:`CHORD_INCREMENT` or shrank less than tenfold; after that the last
factorisation is reused (a chord step, which contracts by the size of the previous increment). The BDF2
step starts from the levels extrapolated to the new time.
"""

from __future__ import annotations

import logging
import math
from typing import Any, NamedTuple

import numpy as np
import ufl
from dolfinx import fem
from petsc4py import PETSc

from . import dolfinx_compat as compat
from .flux import BoundaryFlux, boundary_flux
from .meshing import CellMesh
from .transfer import OUTSIDE_RULES, TRANSFER_RULES, TransferInfo, transfer
from ..model import ModelParams
from ..schema import SCHEMA, default

__all__ = ["NewtonInfo", "TransferInfo", "Levels", "ActinSolver", "solve_steady", "TIME_SCHEMES"]

log = logging.getLogger(__name__)

TIME_SCHEMES = SCHEMA["method.fe"]["time_scheme"].choices

#: Relative Newton increment below which the last Jacobian factorisation is reused.
CHORD_INCREMENT = 1e-4

#: Newton's absolute stop on the residual's norm (Dirichlet rows zeroed), for a start that already solves the
#: step; the relative stop on the increment is ``method.fe.newton_rtol``.
NEWTON_ATOL = 1e-12


class NewtonInfo(NamedTuple):
    """Outcome of one Newton solve.

    Attributes
    ----------
    converged : bool
    iterations : int
    increment : float
        Last ``max|db| / max|b|``.
    residual : float
        Last Euclidean norm of the residual (Dirichlet rows zeroed).
    reason : str
        ``"converged"``, ``"max_it"``, ``"non-finite"`` or ``"lu-failed"``.
    """

    converged: bool
    iterations: int
    increment: float
    residual: float
    reason: str


class Levels(NamedTuple):
    """The time levels of b that the next step starts from (copies), as a checkpoint saves them.

    Attributes
    ----------
    b1 : ndarray
        ``b^n``, the last accepted b, at the dofs.
    b2 : ndarray
        ``b^{n-1}`` (BDF2's second level).
    dofs : (n, 2) ndarray
        The dof coordinates of the current mesh.
    have_b2 : bool
        Whether ``b2`` takes part in the next BDF2 step.
    dt_prev : float or None
        The step that made ``b1`` from ``b2``.
    """

    b1: np.ndarray
    b2: np.ndarray
    dofs: np.ndarray
    have_b2: bool
    dt_prev: float | None


class ActinSolver:
    """Backward Euler / BDF2 / steady Newton solver for b on changing meshes.

    Build once; call :meth:`set_mesh` for every new mesh (it transfers the
    previous levels), then :meth:`step` or :meth:`solve_steady`, then
    :meth:`flux`. The forms are compiled on the first mesh only and reused on
    later meshes.

    The defaults are those of the ``[method.fe]`` keys of :data:`fem_cell.schema.SCHEMA`.

    Parameters
    ----------
    params : ModelParams
        ``b0``, ``gamma`` and the ``flux_form`` factor ``f``.
    degree : int
        Lagrange degree of b (1 or 2).
    scheme : str
        ``"bdf1"`` (backward Euler) or ``"bdf2"`` (variable step; the first
        step, and the first after :meth:`reset_history`, is backward Euler).
    rtol, atol : float
        Newton tolerances (relative increment, absolute residual).
    max_it : int
        Newton iterations before giving up.
    outside, transfer_rule : str
        How the previous levels are moved to a new mesh (:func:`fem_cell.fe.transfer.transfer`'s
        ``outside`` and ``rule``).
    ale : bool
        Meshes may also be moved (:meth:`move_mesh`); the residual then has the node-velocity term.
    """

    def __init__(self, params: ModelParams, degree: int = default("method.fe.degree"),
                 scheme: str = default("method.fe.time_scheme"), rtol: float = default("method.fe.newton_rtol"),
                 atol: float = NEWTON_ATOL, max_it: int = default("method.fe.newton_max_it"),
                 outside: str = default("method.fe.outside"), transfer_rule: str = default("method.fe.transfer"),
                 ale: bool = False):
        if degree not in (1, 2):
            raise ValueError(f"degree must be 1 or 2, got {degree}")
        if scheme not in TIME_SCHEMES:
            raise ValueError(f"scheme must be one of {TIME_SCHEMES}, got {scheme!r}")
        if outside not in OUTSIDE_RULES:
            raise ValueError(f"outside must be one of {OUTSIDE_RULES}, got {outside!r}")
        if transfer_rule not in TRANSFER_RULES:
            raise ValueError(f"transfer_rule must be one of {TRANSFER_RULES}, got {transfer_rule!r}")
        if not (rtol > 0 and atol >= 0 and max_it >= 1):
            raise ValueError(f"need rtol > 0, atol >= 0, max_it >= 1; got {rtol}, {atol}, {max_it}")
        self.params = params
        self.degree = degree
        self.scheme = scheme
        self.rtol, self.atol, self.max_it = rtol, atol, int(max_it)
        self.outside = outside
        self.transfer_rule = transfer_rule
        self.ale = bool(ale)
        # with ale: the geometry node positions b1 and b2 belong to, and the dof -> node pair map
        self._G1 = self._G2 = None
        self._dof_nodes = None
        self.cell_mesh: CellMesh | None = None
        self.dt_prev: float | None = None  # step size that produced b1 from b2
        self._last_dt: float | None = None  # the last converged step (dt_prev once accepted)
        self._have_b2 = False
        self._flux: BoundaryFlux | None = None
        self._A = self._F = self._du = None
        self._layouts: dict[str, dict] = {}  # per geometry: the compiled forms, for rebind() on later meshes
        self._ksp = PETSc.KSP().create(PETSc.COMM_SELF)
        self._ksp.setType("preonly")
        pc = self._ksp.getPC()
        pc.setType("lu")
        # PETSc's own LU: for these small serial systems (150-3000 dofs, a new sparsity every step) MUMPS's
        # analysis and setup cost more than the factorisation (docs/fe_solver.md, Performance).
        pc.setFactorSolverType("petsc")
        pc.setFactorOrdering("nd")

    # -- mesh -----------------------------------------------------------------
    def set_mesh(self, cell_mesh: CellMesh, initial: float | None = None) -> TransferInfo | None:
        """Move to a new mesh; transfer b (as the previous time level) from the old one.

        Parameters
        ----------
        cell_mesh : CellMesh
            From :func:`fem_cell.fe.meshing.mesh_polygon`.
        initial : float, optional
            Start from the constant ``initial`` instead (default ``b0`` on the
            very first mesh).

        Returns
        -------
        TransferInfo or None
            ``None`` when nothing was transferred.
        """
        msh = cell_mesh.mesh
        V = compat.function_space(msh, "Lagrange", self.degree)
        # b before the levels: UFL numbers a form's coefficients in creation order, and the forms
        # compiled on the first mesh are reused with that order on every later one
        b = fem.Function(V)
        moved = None
        if self.cell_mesh is not None and initial is None:
            if self.ale:
                moved, omass, oarea = self._transfer_moved(V)
            else:
                # b1 is the last accepted b (advance_levels), so its mass is that of b
                omass = (self._mass(self.b) if np.array_equal(self.b.x.array, self.b1.x.array)
                         else self._mass(self.b1))
                oarea = self._area
                moved = transfer([self.b1, self.b2] if self._have_b2 else [self.b1], self.cell_mesh.mesh, V,
                                 self.params.b0, outside=self.outside, rule=self.transfer_rule)
        self.cell_mesh, self.V, self.b = cell_mesh, V, b
        if moved is None:
            self.b1, self.b2 = fem.Function(V), fem.Function(V)
        else:
            self.b1 = moved.functions[0]
            self.b2 = moved.functions[1] if len(moved.functions) > 1 else fem.Function(V)
        self.b.name = "b"
        if self.ale:
            self.wx, self.wy = fem.Function(V), fem.Function(V)
        self._make_forms()
        info = None
        if moved is None:
            self.b1.x.array[:] = self.params.b0 if initial is None else initial
            self._have_b2 = False
        else:
            info = TransferInfo(omass, self._mass(self.b1), oarea, self._area, moved.outside)
        self.b.x.array[:] = self.b1.x.array
        self.b.x.array[self.bdofs] = self.params.b0
        self._flux = None
        if self.ale:
            self._G1 = self._G2 = self._geometry().copy()
            self._dof_nodes = self._dof_node_pairs()
        return info

    # -- moving meshes (ale) ----------------------------------------------------
    def _geometry(self) -> np.ndarray:
        return self.cell_mesh.mesh.geometry.x[:, :2]

    def _set_geometry(self, x: np.ndarray) -> None:
        self.cell_mesh.mesh.geometry.x[:, :2] = x

    def _dof_node_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """For each dof the two geometry nodes whose mean is its position (a vertex twice, or an edge)."""
        cd = compat.cell_dofs(self.V)
        g = np.asarray(compat.geometry_dofmap(self.cell_mesh.mesh), dtype=np.int64)
        na = np.empty(len(self.b.x.array), dtype=np.int64)
        nb = np.empty_like(na)
        for k in range(3):
            na[cd[:, k]] = nb[cd[:, k]] = g[:, k]
        if cd.shape[1] == 6:  # edge dof 3 + k lies opposite vertex k (DOLFINx's P2 order)
            for k in range(3):
                na[cd[:, 3 + k]], nb[cd[:, 3 + k]] = g[:, (k + 1) % 3], g[:, (k + 2) % 3]
        return na, nb

    def _dof_positions(self, x: np.ndarray) -> np.ndarray:
        na, nb = self._dof_nodes
        return 0.5 * (x[na] + x[nb])

    def _transfer_moved(self, V: Any):
        """Transfer from a moved mesh: each level from the mesh at the positions it belongs to."""
        self._set_geometry(self._G1)
        oarea = float(fem.assemble_scalar(self._area_form))
        omass = self._mass(self.b1)
        m1 = transfer([self.b1], self.cell_mesh.mesh, V, self.params.b0, outside=self.outside,
                      rule=self.transfer_rule)
        if not self._have_b2:
            return m1, omass, oarea
        self._set_geometry(self._G2)
        m2 = transfer([self.b2], self.cell_mesh.mesh, V, self.params.b0, outside=self.outside,
                      rule=self.transfer_rule)
        return m1._replace(functions=m1.functions + m2.functions), omass, oarea

    def level_positions(self) -> tuple[np.ndarray, np.ndarray]:
        """With ``ale``: the geometry node positions ``b1`` and ``b2`` belong to."""
        return self._G1, self._G2

    def restore_positions(self, x1: np.ndarray, x2: np.ndarray) -> None:
        """With ``ale``: the current mesh at ``b1``'s positions ``x1`` (``b2``'s: ``x2``), as saved by a checkpoint."""
        if not (self.ale and x1.shape == x2.shape == self._G1.shape):
            raise ValueError(f"restore_positions: needs ale=True and {self._G1.shape} positions, got {x1.shape}")
        self._set_geometry(x1)
        self._G1, self._G2 = np.array(x1, dtype=float), np.array(x2, dtype=float)
        self._area = float(fem.assemble_scalar(self._area_form))
        self._flux = None

    def move_mesh(self, cell_mesh: CellMesh, x: np.ndarray) -> None:
        """Move the current mesh's nodes to ``x`` (its geometry's node order); b keeps its nodal values.

        ``cell_mesh`` is the same mesh with its new boundary (:meth:`fem_cell.fe.ale.MovingMesh.place`).
        The next :meth:`step` takes the node velocity from these positions and those of the levels.
        """
        if not self.ale or cell_mesh.mesh is not self.cell_mesh.mesh:
            raise ValueError("move_mesh: needs ale=True and the current mesh")
        self._set_geometry(x)
        self.cell_mesh = cell_mesh
        self._area = float(fem.assemble_scalar(self._area_form))
        self._flux = None

    def _make_forms(self) -> None:
        V, msh, p = self.V, self.cell_mesh.mesh, self.params
        b, b1, b2 = self.b, self.b1, self.b2
        cmap = str(msh.ufl_domain().ufl_coordinate_element())  # the kernels depend on the geometry's degree
        layouts = self._layouts.get(cmap) if compat.CAN_REBIND else None
        if layouts is None:
            v, du = ufl.TestFunction(V), ufl.TrialFunction(V)
            c = lambda val: fem.Constant(msh, PETSc.ScalarType(val))  # noqa: E731
            self.c_t, self.a0, self.a1, self.a2, self.k = c(0.0), c(1.0), c(-1.0), c(0.0), c(0.0)
            f, gamma = c(p.diffusion_factor), c(p.gamma)
            F = (self.c_t * (self.a0 * b + self.a1 * b1 + self.a2 * b2) * v
                 + f * b * ufl.inner(ufl.grad(b), ufl.grad(v))
                 - self.k * b.dx(0) * v + gamma * b * v) * ufl.dx
            if self.ale:  # db/dt at a fixed point = db/dt along the nodes - w . grad b
                F = F - (self.wx * b.dx(0) + self.wy * b.dx(1)) * v * ufl.dx
            J = ufl.derivative(F, b, du)
            forms = {"F": compat.form(F), "J": compat.form(J), "M": compat.form(b * ufl.dx),
                     "A": compat.form(c(1.0) * ufl.dx(domain=msh)), "ds": compat.form(v * ufl.ds)}
            if compat.CAN_REBIND:
                # Later meshes get these kernels without building UFL again (a third of set_mesh): keep which
                # of b, b1, b2 each form takes, in its order, and the constants (their values are set per
                # solve; the C++ constants do not belong to a mesh)
                role = {id(b): "b", id(b1): "b1", id(b2): "b2"}
                if self.ale:
                    role.update({id(self.wx): "wx", id(self.wy): "wy"})
                self._layouts = {cmap: {k: (fm, [role[id(u)] for u in compat.form_coefficients(fm)],
                                            list(compat.form_constants(fm)))
                                        for k, fm in forms.items()}}
        else:
            funcs = {"b": b, "b1": b1, "b2": b2}
            if self.ale:
                funcs.update(wx=self.wx, wy=self.wy)
            rank = {"F": 1, "J": 2, "M": 0, "A": 0, "ds": 1}
            forms = {k: compat.rebind(fm, [V] * rank[k], [funcs[r] for r in roles], consts, msh)
                     for k, (fm, roles, consts) in layouts.items()}
        self.F_form, self.J_form, self._M_form, self._bmass_form = forms["F"], forms["J"], forms["M"], forms["ds"]
        self._area_form = forms["A"]
        self._area = float(fem.assemble_scalar(forms["A"]))
        self.bdofs = compat.boundary_dofs(V, self.cell_mesh.facets)
        self._bc0 = compat.dirichletbc(PETSc.ScalarType(0.0), self.bdofs, V)
        for obj in (self._A, self._F, self._du):
            if obj is not None:
                obj.destroy()
        self._A = compat.create_matrix(self.J_form)
        self._F = compat.create_vector(self.F_form)
        self._du = self._F.duplicate()
        self._ksp.reset()
        self._ksp.setOperators(self._A)

    def _mass(self, u: Any) -> float:
        if u is self.b:
            return float(fem.assemble_scalar(self._M_form))
        layouts = self._layouts.get(str(self.cell_mesh.mesh.ufl_domain().ufl_coordinate_element()))
        if layouts is not None and u.function_space is self.V:
            return float(fem.assemble_scalar(compat.rebind(layouts["M"][0], [], [u], [], self.cell_mesh.mesh)))
        return float(fem.assemble_scalar(compat.form(u * ufl.dx)))

    @property
    def area(self) -> float:
        """Area of the current mesh."""
        return self._area

    def mass(self) -> float:
        """``integral of b dx`` on the current mesh."""
        return self._mass(self.b)

    @property
    def have_b2(self) -> bool:
        """Whether ``b2`` is a level of the next BDF2 step (not after the first step or :meth:`reset_history`)."""
        return self._have_b2

    def levels(self) -> Levels:
        """The levels the next step starts from (copies), with the dof coordinates they are at."""
        return Levels(self.b1.x.array.copy(), self.b2.x.array.copy(), self.V.tabulate_dof_coordinates()[:, :2],
                      self._have_b2, self.dt_prev)

    def set_levels(self, b1: np.ndarray, b2: np.ndarray | None = None, have_b2: bool = False,
                   dt_prev: float | None = None) -> None:
        """Set the levels on the current mesh by hand (a checkpoint's :meth:`levels`, read at this mesh's dofs).

        ``b`` starts from ``b1``; without ``b2`` the second level and its flags are left as they are.
        """
        self.b1.x.array[:] = b1
        self.b.x.array[:] = b1
        if b2 is not None:
            self.b2.x.array[:] = b2
            self._have_b2 = bool(have_b2)
            self.dt_prev = dt_prev
        self._flux = None  # b set by hand: a flux kept from before is not its

    def reset_history(self) -> None:
        """Forget ``b2`` (the next BDF2 step is backward Euler)."""
        self._have_b2 = False

    # -- solves ---------------------------------------------------------------
    def _newton(self) -> NewtonInfo:
        b, A, Fv, du = self.b, self._A, self._F, self._du
        b.x.array[self.bdofs] = self.params.b0
        res, inc, inc_prev = math.inf, math.inf, math.inf
        for it in range(1, self.max_it + 1):
            compat.assemble_vector(Fv, self.F_form)
            compat.set_bc(Fv, [self._bc0])
            res = Fv.norm()
            if not math.isfinite(res):
                return NewtonInfo(False, it, inc, res, "non-finite")
            if res <= self.atol:
                return NewtonInfo(True, it - 1, inc, res, "converged")
            # The Jacobian is rebuilt (and refactorised) while the increments are large or shrink slowly; once
            # they are small the last factorisation serves: the Jacobian has changed by O(increment) since,
            # so the chord step contracts by that factor, as fast as Newton at this accuracy.
            if it == 1 or inc > CHORD_INCREMENT or inc > 0.1 * inc_prev:
                compat.assemble_matrix(A, self.J_form, [self._bc0])
            Fv.scale(-1.0)
            self._ksp.solve(Fv, du)
            if self._ksp.getConvergedReason() < 0:
                return NewtonInfo(False, it, inc, res, "lu-failed")
            dua = du.array_r
            b.x.array[: len(dua)] += dua
            bmax = np.abs(b.x.array).max()
            inc_prev, inc = inc, float(np.abs(dua).max() / max(bmax, 1e-300))
            if not math.isfinite(inc):
                return NewtonInfo(False, it, inc, res, "non-finite")
            if inc <= self.rtol:
                return NewtonInfo(True, it, inc, res, "converged")
        return NewtonInfo(False, self.max_it, inc, res, "max_it")

    def step(self, dt: float, guess: Any = None) -> NewtonInfo:
        """One implicit step of size ``dt`` from the levels on the current mesh.

        On success ``b`` holds ``b^{n+1}``; call :meth:`advance_levels`
        before the next :meth:`set_mesh` / :meth:`step` (the stepper does it
        after accepting the step). On failure ``b1, b2`` are untouched, so
        the step can be retried with a smaller ``dt``.
        """
        if self.cell_mesh is None:
            raise RuntimeError("ActinSolver.step: call set_mesh first")
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a positive number, got {dt}")
        bdf2 = self.scheme == "bdf2" and self._have_b2 and bool(self.dt_prev)
        if bdf2:
            w = dt / self.dt_prev
            a0, a1, a2 = (1 + 2 * w) / (1 + w), -(1 + w), w * w / (1 + w)
        else:
            a0, a1, a2 = 1.0, -1.0, 0.0
        self.a0.value, self.a1.value, self.a2.value = a0, a1, a2
        self.c_t.value = 1.0 / dt
        if self.ale:
            node_velocity = (a0 * self._geometry() + a1 * self._G1 + (a2 * self._G2 if a2 else 0.0)) / dt
            wd = self._dof_positions(node_velocity)
            self.wx.x.array[:], self.wy.x.array[:] = wd[:, 0], wd[:, 1]
        self.k.value = 0.0
        if guess is not None:
            self.b.x.array[:] = guess
        elif bdf2:
            # the levels extrapolated to t + dt: an O(dt^2) start where b^n alone is O(dt), which saves
            # Newton an iteration (b >= 0: the diffusion b grad b degenerates at b = 0)
            np.maximum((1.0 + w) * self.b1.x.array - w * self.b2.x.array, 0.0, out=self.b.x.array)
        else:
            self.b.x.array[:] = self.b1.x.array
        self._flux = None
        info = self._newton()
        if info.converged:
            self._last_dt = dt
        return info

    def advance_levels(self) -> None:
        """Accept the step: ``b2 <- b1``, ``b1 <- b``.

        The boundary flux of the accepted step is computed first (it needs
        the old levels in the residual) and kept for :meth:`flux`.
        """
        self.flux()
        self.b2.x.array[:] = self.b1.x.array
        self.b1.x.array[:] = self.b.x.array
        self._have_b2 = self.scheme == "bdf2"
        if self.ale:
            self._G2, self._G1 = self._G1, self._geometry().copy()
        self.dt_prev = self._last_dt

    def solve_steady(self, k: float = 0.0, b_init: Any = None) -> NewtonInfo:
        """Solve ``f div(b grad b) + k b_x - gamma b = 0``, ``b = b0`` on the boundary.

        ``b_init`` (array of dof values or a Function on this mesh) is the
        initial guess; default: the current ``b`` (``b0`` after a fresh
        :meth:`set_mesh`).
        """
        if self.cell_mesh is None:
            raise RuntimeError("ActinSolver.solve_steady: call set_mesh first")
        self.c_t.value = 0.0
        self.k.value = float(k)
        if self.ale:
            self.wx.x.array[:] = self.wy.x.array[:] = 0.0
        if b_init is not None:
            vals = b_init.x.array if hasattr(b_init, "x") else np.asarray(b_init, dtype=float)
            self.b.x.array[:] = vals
        self._flux = None
        return self._newton()

    def flux(self) -> BoundaryFlux:
        """``|grad b|`` on the boundary of the current ``b`` (residual-based, lumped).

        After :meth:`advance_levels` this is the flux of the accepted step.
        """
        # kept until b, its levels or the mesh change (step, set_mesh, move_mesh, ...): the accepted step's
        # flux is then the one its trial computed, not assembled again by advance_levels
        if self._flux is None:
            self._flux = boundary_flux(self.F_form, self._bmass_form, self.b, self.cell_mesh,
                                       self.params.b0, self.params.diffusion_factor, self._F)
        return self._flux

    def close(self) -> None:
        """Free the PETSc objects."""
        for obj in (self._A, self._F, self._du, self._ksp):
            if obj is not None:
                obj.destroy()
        self._A = self._F = self._du = self._ksp = None


def solve_steady(mesh: CellMesh, params: ModelParams, k: float = 0.0, degree: int = default("method.fe.degree"),
                 b_init: Any = None, rtol: float = default("method.fe.newton_rtol"),
                 max_it: int = default("method.fe.newton_max_it")) -> tuple[Any, NewtonInfo]:
    """Solve the steady moving-frame problem for b on a cell mesh.

    ``params.diffusion_factor * div(b grad b) + k b_x - gamma b = 0`` in the
    cell, ``b = b0`` on its boundary; Newton from ``b_init`` (default: the
    constant ``b0``, which is close for the paper's parameters).

    Parameters
    ----------
    mesh : CellMesh
        From :func:`fem_cell.fe.meshing.mesh_polygon` (``order=2`` for curved P2).
    params : ModelParams
    k : float
        Frame speed in +x.
    degree : int
        Lagrange degree (1 or 2).
    b_init : dolfinx.fem.Function or array, optional
        Initial guess on this mesh's degree-``degree`` space.

    Returns
    -------
    b : dolfinx.fem.Function
        The solution; ``b.solver`` is the :class:`ActinSolver` (for
        ``b.solver.flux()``).
    info : NewtonInfo
    """
    solver = ActinSolver(params, degree=degree, rtol=rtol, max_it=max_it)
    solver.set_mesh(mesh)
    info = solver.solve_steady(k=k, b_init=b_init)
    b = solver.b
    b.solver = solver
    return b, info
