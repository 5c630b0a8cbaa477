r"""Linear stability of the traveling domain: the time-dependent problem linearised in the moving frame.

The problem in the frame moving with the traveling speed ``k`` (fixed)::

    b_t = f div(b grad b) + k b_x - gamma b   in Omega(t),   b = b0 on dOmega(t),
    (normal velocity of dOmega) = V_n - k n_x,   V_n = A(P) + B(P) cos(phi) - C2 kappa - |grad b|.

Semi-discretisation (method of lines), the one the eigenvalues are of:

* **Boundary.** ``dOmega(t) = {X(sigma) + zeta(sigma, t) N(sigma)}``: the traveling
  boundary ``X`` (by arc length ``sigma``, outward normal ``N``) displaced along ``N``
  by ``zeta``, given by its values ``zeta_i`` at the ``M`` boundary vertices of the
  mesh (equally spaced in ``sigma``) and trigonometric interpolation between them.
  The normal, the curvature and the perimeter of the displaced curve come from
  FFT derivatives of ``Y_i = X_i + zeta_i N_i`` (spectral), and the boundary law is
  ``zeta_t (N . n) = V_n - k n_x`` at the vertices (the normal speed of a point that
  moves along ``N``).
* **Interior.** The mapped unit-disk mesh of :class:`~fem_cell.traveling.fieldstep.DiskMap`
  follows the boundary: a node at polar position ``(rho, theta)`` of the disk sits at
  ``X(sigma) + rho zeta(sigma) N(sigma)`` plus its traveling position, ``sigma = theta L/2 pi``.
  b (P1) is solved in ALE form on that moving mesh: with the mesh velocity ``w`` and the
  time derivative ``bdot`` at the moving nodes,
  ``int (bdot - w . grad b) v + f b grad b . grad v - k b_x v + gamma b v dx = 0`` for the
  interior test functions.
* **Flux.** ``|grad b|`` at the boundary vertices is the consistent residual flux of
  :mod:`fem_cell.fe.flux` of the same residual (so it includes the ``bdot`` and ``w`` terms,
  as the time-dependent FE solver's flux includes its time-difference term).

The state is ``u = (zeta_1..M, b at the interior dofs)`` and the system is the DAE
``E(u, u_t) = 0``; linearised about the traveling domain ``u*`` (``zeta = 0``, the
steady b on the traveling mesh) the modes ``exp(lambda t) v`` solve the generalised
eigenproblem ``E_u v = -lambda E_{u_t} v``. ``E_u`` is exact in the b columns (the
assembled Jacobian, rows without Dirichlet conditions: the interior rows and the flux
rows) and central differences (error ``O(delta^2)``) in the ``zeta`` columns (the mesh
and the geometry move); ``E_{u_t}`` is the mass matrix in the ``bdot`` columns and, as E
is linear in ``zeta_t``, one evaluation per ``zeta_t`` column. The b field responds
(its perturbation is part of the state), nothing is frozen.

Why this is the right spectrum: it is the Jacobian of the semi-discrete system whose
solutions converge to the moving-boundary problem (FE for b, spectral boundary), at
its steady state in the moving frame; the eigenvalues converge with the mesh
(measured in ``docs/branch.md``). Checks: without the flux term it reproduces the exact
circle spectrum ``lambda_n = -C2 (n^2 - 1)/R^2`` (n >= 2), ``lambda_1 = 0``,
``lambda_0 = C2/R^2 - 16 pi beta/P^3``; the two translations (``zeta = N . e_x`` and
``N . e_y``) are neutral up to the discretisation error; the decay of mode-n
perturbations in the time-dependent FE solver agrees (``docs/branch.md``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.sparse
import ufl
from dolfinx import fem
from numpy.typing import NDArray
from petsc4py import PETSc
from scipy.spatial import cKDTree

from ..errors import SolverFailure
from ..fe import dolfinx_compat as compat
from ..fe.actin import ActinSolver
from ..model import ModelParams, normal_speed
from .fieldstep import DiskMap, arclength_boundary
from .shooting import TravelingShape

__all__ = ["MovingFrameProblem"]


def _trig_matrix(theta_eval: NDArray[np.float64], theta0: float, m: int) -> NDArray[np.float64]:
    """Matrix of the real trigonometric interpolation from ``m`` equally spaced samples at
    ``theta0 + 2 pi i/m`` to the angles ``theta_eval`` (the Nyquist term as a cosine)."""
    k = np.fft.fftfreq(m, 1.0 / m)
    x = np.subtract.outer(np.asarray(theta_eval, dtype=float), theta0)
    D = np.exp(1j * np.multiply.outer(x, k))
    if m % 2 == 0:
        D[:, m // 2] = np.cos(0.5 * m * x)
    F = np.exp(-2j * math.pi * np.outer(k, np.arange(m)) / m)
    return np.real(D @ F) / m


class MovingFrameProblem:
    """The semi-discrete moving-frame problem around a traveling domain; see the module docstring.

    Parameters
    ----------
    params : ModelParams
    shape : TravelingShape
        The traveling domain (its ``k`` is the frame speed).
    mesh_size : float
        Target triangle size (boundary vertices ``M = round(2 s0/mesh_size)``).
    """

    def __init__(self, params: ModelParams, shape: TravelingShape, mesh_size: float):
        self.params, self.shape, self.k = params, shape, float(shape.k)
        L = 2.0 * shape.s0
        self.L = L
        M = max(12, int(round(L / mesh_size)))
        self.M = M
        self.disk = DiskMap(M, order=1)
        msh = self.disk.mesh
        xr = msh.geometry.x[:, :2].copy()
        rho = np.hypot(xr[:, 0], xr[:, 1])
        rho[np.abs(rho - 1.0) < 1e-6] = 1.0
        theta = np.remainder(np.arctan2(xr[:, 1], xr[:, 0]), 2.0 * math.pi)
        rb = arclength_boundary(shape, 0.0, segments=M)
        self.cell_mesh = self.disk.map_to(rb)
        self.X0 = msh.geometry.x[:, :2].copy()
        sig = theta * L / (2.0 * math.pi)
        t = rb.spline(sig, 1)
        self.N_nodes = np.column_stack([t[:, 1], -t[:, 0]]) / np.linalg.norm(t, axis=1)[:, None]
        self.rho = rho
        # boundary vertices in order of sigma, equally spaced
        tb = np.remainder(np.arctan2(self.disk.cell_mesh.boundary[:, 1], self.disk.cell_mesh.boundary[:, 0]),
                          2.0 * math.pi)
        order = np.argsort(tb)
        tb = tb[order]
        spacing = np.diff(np.concatenate([tb, [tb[0] + 2 * math.pi]]))
        if np.max(np.abs(spacing - 2 * math.pi / M)) > 1e-8:
            raise RuntimeError("the disk's boundary vertices are not equally spaced in angle")
        self.theta_b = tb
        self.theta0 = float(tb[0])
        self.sigma_b = tb * L / (2.0 * math.pi)
        xb_all = self.cell_mesh.boundary[order]
        self.Xb = xb_all.copy()
        tb1 = rb.spline(self.sigma_b, 1)
        self.Nb = np.column_stack([tb1[:, 1], -tb1[:, 0]]) / np.linalg.norm(tb1, axis=1)[:, None]
        # node displacement = rho * (Z zeta) * N: trigonometric interpolation of zeta to every node
        self.Z = _trig_matrix(theta, self.theta0, M)
        kk = np.fft.fftfreq(M, 1.0 / M) * (2.0 * math.pi / L)
        self._ik = 1j * kk
        if M % 2 == 0:
            self._ik[M // 2] = 0.0
        self._k2 = -kk**2
        self.solves_b = params.solves_b
        if self.solves_b:
            self._setup_fe(msh)
        self.n_int = len(self.int_dofs) if self.solves_b else 0
        self.size = M + self.n_int

    # -- FE part ----------------------------------------------------------------------------------------------
    def _setup_fe(self, msh: Any) -> None:
        p = self.params
        solver = ActinSolver(p, degree=1, rtol=1e-12)
        solver.set_mesh(self.cell_mesh, initial=p.b0)
        info = solver.solve_steady(k=self.k)
        if not info.converged:
            raise SolverFailure(f"stability: Newton for the steady b did not converge ({info.reason})")
        V = solver.V
        self.V = V
        self.b = fem.Function(V)
        self.b.x.array[:] = solver.b.x.array
        self.b_star = solver.b.x.array.copy()
        solver.close()
        self.bdot, self.s = fem.Function(V), fem.Function(V)
        self.Nx, self.Ny = fem.Function(V), fem.Function(V)
        xd = V.tabulate_dof_coordinates()[:, :2]
        dist, node = cKDTree(self.X0).query(xd)
        if dist.max() > 1e-10:
            raise RuntimeError("P1 dofs do not sit on the mesh nodes")
        self.dof_node = node
        self.Nx.x.array[:] = self.N_nodes[node, 0]
        self.Ny.x.array[:] = self.N_nodes[node, 1]
        self.Z_dof = self.Z[node]
        self.rho_dof = self.rho[node]
        bd = compat.boundary_dofs(V, self.cell_mesh.facets)
        dist, idx = cKDTree(xd[bd]).query(self.Xb)
        if dist.max() > 1e-10:
            raise RuntimeError("boundary dofs do not match the boundary vertices")
        self.bdofs = bd[idx]  # dof of boundary vertex i (sigma order)
        mask = np.ones(len(xd), dtype=bool)
        mask[bd] = False
        self.int_dofs = np.flatnonzero(mask)
        b, bdot, s = self.b, self.bdot, self.s
        v, du = ufl.TestFunction(V), ufl.TrialFunction(V)
        c = lambda val: fem.Constant(msh, PETSc.ScalarType(val))  # noqa: E731
        f, gamma, k = c(p.diffusion_factor), c(p.gamma), c(self.k)
        wgrad = s * (self.Nx * b.dx(0) + self.Ny * b.dx(1))
        G = ((bdot - wgrad) * v + f * b * ufl.inner(ufl.grad(b), ufl.grad(v)) - k * b.dx(0) * v
             + gamma * b * v) * ufl.dx
        self.G = compat.form(G)
        self.Jb = compat.form(ufl.derivative(G, b, du))
        self.Mf = compat.form(du * v * ufl.dx)
        self.bm = compat.form(v * ufl.ds)
        self._vec = compat.create_vector(self.G)

    def _move(self, zeta: NDArray[np.float64]) -> None:
        disp = self.rho * (self.Z @ zeta)
        x = self.cell_mesh.mesh.geometry.x
        x[:, 0] = self.X0[:, 0] + disp * self.N_nodes[:, 0]
        x[:, 1] = self.X0[:, 1] + disp * self.N_nodes[:, 1]

    def _assemble(self, form: Any) -> NDArray[np.float64]:
        compat.assemble_vector(self._vec, form)
        return self._vec.array_r.copy()

    def _matrix(self, form: Any) -> scipy.sparse.csr_matrix:
        A = compat.create_matrix(form)
        compat.assemble_matrix(A, form, [])
        ai, aj, av = A.getValuesCSR()
        out = scipy.sparse.csr_matrix((av, aj, ai), shape=A.getSize())
        A.destroy()
        return out

    # -- geometry -------------------------------------------------------------------------------------------
    def geometry(self, zeta: NDArray[np.float64]) -> tuple[NDArray, NDArray, float]:
        """Outward normal ``n``, curvature ``kappa`` at the boundary vertices and the perimeter, spectrally."""
        Y = self.Xb + zeta[:, None] * self.Nb
        Yh = np.fft.fft(Y, axis=0)
        d1 = np.real(np.fft.ifft(self._ik[:, None] * Yh, axis=0))
        d2 = np.real(np.fft.ifft(self._k2[:, None] * Yh, axis=0))
        speed = np.hypot(d1[:, 0], d1[:, 1])
        n = np.column_stack([d1[:, 1], -d1[:, 0]]) / speed[:, None]
        kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed**3
        return n, kappa, float(speed.sum() * self.L / self.M)

    # -- the DAE residual -----------------------------------------------------------------------------------
    def residual(self, zeta: NDArray[np.float64], bint: NDArray[np.float64] | None,
                 zeta_t: NDArray[np.float64], bdot_int: NDArray[np.float64] | None) -> NDArray[np.float64]:
        """``E(u, u_t)``: the boundary law at the ``M`` vertices, then the interior b rows."""
        p = self.params
        n, kappa, P = self.geometry(zeta)
        flux = None
        rows_b = np.zeros(0)
        if self.solves_b:
            self._move(zeta)
            self.b.x.array[:] = p.b0
            self.b.x.array[self.int_dofs] = bint
            self.bdot.x.array[:] = 0.0
            self.bdot.x.array[self.int_dofs] = bdot_int
            self.s.x.array[:] = self.rho_dof * (self.Z_dof @ zeta_t)
            r = self._assemble(self.G)
            m = self._assemble(self.bm)
            flux = r[self.bdofs] / (p.diffusion_factor * p.b0 * m[self.bdofs])
            rows_b = r[self.int_dofs]
        phi = np.arctan2(n[:, 1], n[:, 0])
        vn = normal_speed(p, phi, kappa, P, flux)
        rows_z = zeta_t * np.einsum("ij,ij->i", self.Nb, n) - (vn - self.k * n[:, 0])
        return np.concatenate([rows_z, rows_b])

    def base(self) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        """``(zeta, b_int)`` of the traveling domain."""
        return np.zeros(self.M), (self.b_star[self.int_dofs].copy() if self.solves_b else None)

    def equilibrium_residual(self) -> tuple[float, float]:
        """``max |E_zeta|`` (a speed) and ``max |E_b|`` at the traveling domain: how steady the base is for this
        discretisation (the fixed point of T uses a smoothed flux and the ODE's curvature)."""
        z, b = self.base()
        E = self.residual(z, b, np.zeros(self.M), None if b is None else np.zeros_like(b))
        return float(np.abs(E[: self.M]).max()), float(np.abs(E[self.M:]).max()) if self.solves_b else 0.0

    def matrices(self, delta: float | None = None, sparse: bool = False):
        """``(E_u, E_{u_t})`` at the traveling domain, ``size x size`` (dense arrays, or CSC matrices).

        Parameters
        ----------
        delta : float, optional
            Central-difference step of the ``zeta`` columns (default ``1e-6 s0``).
        sparse : bool
            Return ``scipy.sparse`` matrices (the ``zeta`` columns are dense, the b block is the FE sparsity).
        """
        M, ni, p = self.M, self.n_int, self.params
        n = self.size
        delta = delta or 1e-6 * self.shape.s0
        z0, b0v = self.base()
        zt0 = np.zeros(M)
        bd0 = None if b0v is None else np.zeros(ni)
        Az = np.zeros((n, M))
        Bz = np.zeros((n, M))
        E0 = self.residual(z0, b0v, zt0, bd0)
        for j in range(M):
            e = np.zeros(M)
            e[j] = delta
            Az[:, j] = (self.residual(z0 + e, b0v, zt0, bd0) - self.residual(z0 - e, b0v, zt0, bd0)) / (2 * delta)
            e[j] = 1.0
            Bz[:, j] = self.residual(z0, b0v, e, bd0) - E0  # E is linear in zeta_t
        if self.solves_b:
            self._move(z0)
            self.b.x.array[:] = self.b_star
            self.bdot.x.array[:] = 0.0
            self.s.x.array[:] = 0.0
            m = self._assemble(self.bm)[self.bdofs]
            scale = scipy.sparse.diags(1.0 / (p.diffusion_factor * p.b0 * m))
            J = self._matrix(self.Jb)
            Mm = self._matrix(self.Mf)
            ii, bb = self.int_dofs, self.bdofs
            Ab = scipy.sparse.vstack([scale @ J[bb][:, ii], J[ii][:, ii]])
            Bb = scipy.sparse.vstack([scale @ Mm[bb][:, ii], Mm[ii][:, ii]])
            A = scipy.sparse.hstack([scipy.sparse.csc_matrix(Az), Ab]).tocsc()
            B = scipy.sparse.hstack([scipy.sparse.csc_matrix(Bz), Bb]).tocsc()
        else:
            A, B = scipy.sparse.csc_matrix(Az), scipy.sparse.csc_matrix(Bz)
        if sparse:
            return A, B
        return A.toarray(), B.toarray()

    def fourier(self, zeta: NDArray) -> tuple[NDArray, NDArray]:
        """``(a_n, b_n)``, ``n = 0 .. M/2``: ``zeta = sum a_n cos(n theta) + b_n sin(n theta)``, ``theta = 2 pi
        sigma / L`` (``theta = 0`` the front point on the x-axis: cos even, sin odd about the x-axis)."""
        th = self.theta_b
        nmax = self.M // 2
        nn = np.arange(nmax + 1)
        C = np.cos(np.outer(th, nn))
        S = np.sin(np.outer(th, nn))
        a = (2.0 / self.M) * (C.T @ zeta)
        b = (2.0 / self.M) * (S.T @ zeta)
        a[0] *= 0.5
        return a, b

    def mode_shape(self, n: int, parity: str) -> NDArray[np.float64]:
        """The normal displacement ``cos(n theta)`` (even) or ``sin(n theta)`` (odd) at the vertices."""
        return np.cos(n * self.theta_b) if parity == "even" else np.sin(n * self.theta_b)
