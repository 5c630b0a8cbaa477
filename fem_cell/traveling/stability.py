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

import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse
import ufl
from dolfinx import fem
from numpy.typing import NDArray
from petsc4py import PETSc
from scipy.spatial import cKDTree

from ..fe import dolfinx_compat as compat
from ..fe.actin import ActinSolver
from ..errors import SolverFailure
from ..model import ModelParams, normal_speed
from .fieldstep import DiskMap, arclength_boundary
from .shooting import TravelingShape

__all__ = ["MovingFrameProblem", "Mode", "Spectrum", "spectrum", "classify", "traveling_spectrum",
           "branch_stability_hook", "MODES_N"]

log = logging.getLogger(__name__)

#: Fourier modes of the normal displacement that are reported (even and odd).
MODES_N = tuple(range(9))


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


@dataclass
class Mode:
    """One eigenvalue with the Fourier label of its boundary displacement.

    Attributes
    ----------
    eigenvalue : complex
    n : int or None
        Dominant Fourier mode of the normal displacement (``None``: a mode of b alone).
    parity : str or None
        ``"even"`` (cos, symmetric about the x-axis) or ``"odd"`` (sin).
    purity : float
        Share of mode ``n`` in the displacement's power (for ``n != 1`` without the mode-1 part).
    shape_weight : float
        ``|zeta|/R`` against ``|b - b*|/b0``.
    even_fraction : float
        Cos share of mode ``n``.
    pairing : str
        How the mode got its parity (see :func:`classify`): ``""`` by itself; one of a cos/sin pair:
        ``"double"`` (a double eigenvalue, labelled from its eigenspace, ``eigenvalue`` the mean of the two),
        ``"conjugate"`` (a complex-conjugate pair, labelled from its real plane) or ``"split"`` (two real
        eigenvalues, the more even one is even).
    """

    eigenvalue: complex
    n: int | None
    parity: str | None
    purity: float
    shape_weight: float
    even_fraction: float = math.nan
    pairing: str = ""

    @property
    def label(self) -> str:
        return "b" if self.n is None else f"{self.n}{'e' if self.parity == 'even' else 'o'}"


@dataclass
class Spectrum:
    """Eigenvalues of the linearised moving-frame problem, labelled.

    Attributes
    ----------
    modes : list of Mode
        All computed eigenvalues, by decreasing real part.
    leading : dict
        ``{(n, parity): Mode}``: the rightmost eigenvalue whose displacement is mainly mode ``n`` of that
        parity, ``n`` in :data:`MODES_N`.
    translations : list of Mode
        The two neutral modes (mode 1 even: x; mode 1 odd: y).
    stable : bool
        All eigenvalues except the translations have negative real part.
    """

    modes: list[Mode]
    leading: dict[tuple[int, str], Mode]
    translations: list[Mode]
    stable: bool
    size: int
    M: int
    cells: int
    equilibrium_residual: tuple[float, float] = (math.nan, math.nan)
    info: dict[str, Any] = field(default_factory=dict)

    def others(self) -> list[Mode]:
        """The modes except the translations, by decreasing real part."""
        ids = {id(m) for m in self.translations}
        return [m for m in self.modes if id(m) not in ids]

    def table(self) -> str:
        """Markdown table of the leading eigenvalue per mode number and parity."""
        lines = ["| mode n | even (cos) | odd (sin) |", "|---|---|---|"]
        for n in MODES_N:
            cells = []
            for par in ("even", "odd"):
                m = self.leading.get((n, par))
                cells.append("" if m is None else _fmt_ev(m.eigenvalue))
            lines.append(f"| {n} | " + " | ".join(cells) + " |")
        return "\n".join(lines)


def _fmt_ev(z: complex) -> str:
    if abs(z.imag) < 1e-9 * max(1.0, abs(z.real)):
        return f"{z.real:.6g}"
    return f"{z.real:.6g} {'+' if z.imag >= 0 else '-'} {abs(z.imag):.4g}i"


def _rate_scale(problem: MovingFrameProblem) -> float:
    """``C2/R^2``: the circle's shape modes decay at ``C2 (n^2 - 1)/R^2``, so this is the rate that separates
    "near zero" from "of the shape modes' size" (a traveling domain has ``C2 > 0``)."""
    R = problem.L / (2.0 * math.pi)
    return problem.params.C2 / R**2


#: Two eigenvalues of a shape mode are one double eigenvalue when they differ by less than this times
#: ``max(|lambda|, C2/R^2)``. A double eigenvalue of the discrete problem (the circle's cos/sin pairs and its
#: two translations) is split only by round-off: the ``zeta`` columns of ``E_u`` are central differences with
#: step ``1e-6 s0`` of residuals accurate to ~1e-16, so ``E_u`` carries ~1e-10 relative noise (measured
#: splittings of the circle's pairs 2e-12 .. 3e-10 of ``max(|lambda|, C2/R^2)``, M = 26 .. 101). Round-off of
#: that size turns the eigenvectors of a pair split by ``d`` within their plane by about ``noise/d``: at
#: ``d > 1e-7`` by less than ~3e-3, so each eigenvector is the problem's and is labelled by itself; a closer
#: pair is labelled from its plane. (The traveling domain's cos/sin pairs are split by more, by a split that
#: shrinks with the mesh: measured down to 1.4e-5 at h = 0.08, 7e-7 at h = 0.04 and 2.2e-7 at h = 0.02,
#: n = 1 .. 8; a pair that falls below 1e-7 on a finer mesh is labelled from its plane, and its mean is then
#: within 5e-8 of both eigenvalues.)
DEGENERATE_RTOL = 1e-7

#: Two eigenvalues of one mode number that differ by less than this times ``max(|lambda|, C2/R^2)`` are the
#: cos/sin pair of that mode (see :func:`classify`); the traveling domain's pairs are split by 2e-7 .. 1.3e-4
#: (h = 0.08 .. 0.02); the next eigenvalue of the same mode number is farther by orders of magnitude (h = 0.08).
PAIR_RTOL = 1e-2


def _label(problem: MovingFrameProblem, lam: complex, v: NDArray[np.complex128]) -> Mode:
    """The :class:`Mode` of one eigenvector (or of any vector of an invariant subspace): the dominant
    Fourier mode of its boundary displacement ``v[:M]``; invariant under ``v -> c v`` for complex ``c``."""
    M = problem.M
    R = problem.L / (2.0 * math.pi)
    z = v[:M]
    a, b = problem.fourier(z)
    pw_e, pw_o = np.abs(a) ** 2, np.abs(b) ** 2
    total = pw_e.sum() + pw_o.sum()
    zn = np.sqrt(np.mean(np.abs(z) ** 2)) / R
    bn = np.sqrt(np.mean(np.abs(v[M:]) ** 2)) / problem.params.b0 if problem.n_int else 0.0
    weight = zn / max(zn + bn, 1e-300)
    if total <= 0 or weight < 1e-3:
        return Mode(complex(lam), None, None, 0.0, float(weight))
    p1 = pw_e[1] + pw_o[1]
    if p1 >= 0.95 * total:
        # mode 1 is the translations: a displacement that is nearly all mode 1
        ef = pw_e[1] / p1
        return Mode(complex(lam), 1, "even" if ef >= 0.5 else "odd", float(p1 / total), float(weight), float(ef))
    # any other mode may carry a mode-1 part of any size: a change of size or shape changes the speed, so it
    # drifts against the frame (the neutral translation is excited); label it by the rest
    pn = pw_e + pw_o
    pn[1] = 0.0
    nn = int(np.argmax(pn))
    ef = pw_e[nn] / pn[nn]
    return Mode(complex(lam), nn, "even" if ef >= 0.5 else "odd", float(pn[nn] / (total - p1)), float(weight),
                float(ef))


def _pairs(modes: list[Mode], scale: float) -> list[tuple[int, int, str]]:
    """The cos/sin pairs: ``(i, j, kind)``, ``i < j``, for consecutive shape modes of one mode number ``n`` (by
    eigenvalue) that differ by at most ``PAIR_RTOL max(|lambda|, scale)``; ``kind`` is ``"double"`` within
    :data:`DEGENERATE_RTOL` (a complex-conjugate pair with a round-off imaginary part included), ``"conjugate"``
    for a complex-conjugate pair beyond that, ``"split"`` otherwise (two distinct real eigenvalues)."""
    by_n: dict[int, list[int]] = {}
    for i, m in enumerate(modes):
        if m.n is not None and m.n >= 1 and m.purity > 0.5:
            by_n.setdefault(m.n, []).append(i)
    pairs = []
    for idx in by_n.values():
        idx.sort(key=lambda i: (modes[i].eigenvalue.real, modes[i].eigenvalue.imag))
        k = 0
        while k + 1 < len(idx):
            a, b = modes[idx[k]].eigenvalue, modes[idx[k + 1]].eigenvalue
            s = max(abs(a), abs(b), scale)
            if abs(a - b) <= PAIR_RTOL * s:
                if abs(a - b) <= DEGENERATE_RTOL * s:
                    kind = "double"
                elif a.imag * b.imag < 0 and abs(a - b.conjugate()) <= DEGENERATE_RTOL * s:
                    kind = "conjugate"
                else:
                    kind = "split"
                pairs.append((min(idx[k], idx[k + 1]), max(idx[k], idx[k + 1]), kind))
                k += 2
            else:
                k += 1
    return sorted(pairs)


def _label_pair(problem: MovingFrameProblem, n: int, lam_even: complex, lam_odd: complex,
                v1: NDArray[np.complex128], v2: NDArray[np.complex128]) -> tuple[Mode, Mode] | None:
    """``(even, odd)`` modes of the invariant subspace ``span(v1, v2)`` of a pair of mode ``n``: its vectors
    without a ``sin(n theta)`` part and without a ``cos(n theta)`` part.

    Both are defined by the subspace alone, not by the basis ``v1, v2`` the eigensolver returned. When the
    subspace is real (two real eigenvalues, or a complex-conjugate pair ``v, conj v``: ``span(Re v, Im v)``)
    they are real up to a complex factor. ``None`` when the subspace has no independent cos and sin parts of
    mode ``n``, or when one of the two is not mainly mode ``n``.
    """
    W = np.column_stack([v1 / np.linalg.norm(v1), v2 / np.linalg.norm(v2)])
    a, b = problem.fourier(W[: problem.M])
    row_cos, row_sin = a[n], b[n]  # the cos-n and sin-n coefficients of the two basis vectors
    det = row_cos[0] * row_sin[1] - row_cos[1] * row_sin[0]
    if abs(det) <= 1e-8 * np.linalg.norm(row_cos) * np.linalg.norm(row_sin):
        return None
    even = _label(problem, lam_even, W @ np.array([row_sin[1], -row_sin[0]]))  # row_sin . c = 0
    odd = _label(problem, lam_odd, W @ np.array([row_cos[1], -row_cos[0]]))
    if (even.n, even.parity, odd.n, odd.parity) != (n, "even", n, "odd"):
        return None
    return even, odd


def classify(problem: MovingFrameProblem, values: NDArray[np.complex128], vectors: NDArray[np.complex128]
             ) -> list[Mode]:
    """Label each eigenpair by the dominant Fourier mode of its boundary displacement.

    ``shape_weight`` is ``|zeta|/R`` against ``|b - b*|/b0`` (rms): small for modes of b alone, which get
    ``n = None``. On the nearly circular traveling domain the cos and sin modes of each ``n >= 1`` come in
    pairs of nearly equal eigenvalues (:func:`_pairs`), and the mesh is not exactly symmetric about the x-axis,
    so their eigenvectors mix the two parities. Each pair gets one even and one odd label, in a way that does
    not depend on which basis of an invariant subspace the eigensolver returns:

    * ``"double"``: a double eigenvalue (the circle's pairs and its two translations; round-off may return it
      as two close real eigenvalues in any basis of the eigenspace or as a complex-conjugate pair): labelled
      from its eigenspace (:func:`_label_pair`): the eigenvector without a ``sin(n theta)`` part is the even
      mode, the one without a ``cos(n theta)`` part the odd one; both get the mean of the two eigenvalues (real
      unless both have an imaginary part of one sign), the even one at the lower index;
    * ``"conjugate"``: a complex-conjugate pair: its two eigenvectors have the same even fraction, so the pair
      is labelled from its real plane as a double one, and keeps its eigenvalues (the even mode the one with
      positive imaginary part);
    * ``"split"``: distinct real eigenvalues have their own eigenvectors: the more even one is the even mode.

    Parameters
    ----------
    problem : MovingFrameProblem
    values : ndarray
        Eigenvalues.
    vectors : ndarray
        The eigenvectors, column ``i`` for ``values[i]``.

    Returns
    -------
    list of Mode
        In the order of ``values`` (a ``"double"`` or ``"conjugate"`` pair: even first).
    """
    out = [_label(problem, lam, v) for lam, v in zip(values, vectors.T)]
    for i, j, kind in _pairs(out, _rate_scale(problem)):
        a, b = out[i], out[j]
        if kind in ("double", "conjugate"):
            if kind == "double":
                lam = 0.5 * (a.eigenvalue + b.eigenvalue)
                if a.eigenvalue.imag * b.eigenvalue.imag <= 0.0:
                    # two real eigenvalues or a conjugate pair: a real double eigenvalue split by round-off
                    lam = complex(lam.real, 0.0)
                lams = (lam, lam)
            else:
                lams = (a.eigenvalue, b.eigenvalue) if a.eigenvalue.imag > 0 else (b.eigenvalue, a.eigenvalue)
            pair = _label_pair(problem, a.n, *lams, vectors[:, i], vectors[:, j])
            if pair is not None:
                out[i], out[j] = pair
                out[i].pairing = out[j].pairing = kind
                continue
            log.info("stability: the pair %s, %s of mode %d has no cos/sin split in its plane; labelled by its "
                     "eigenvectors", a.eigenvalue, b.eigenvalue, a.n)
        a.pairing = b.pairing = "split"
        if a.parity == b.parity:
            even, odd = (a, b) if a.even_fraction >= b.even_fraction else (b, a)
            even.parity, odd.parity = "even", "odd"
    return out


#: Above this size :func:`spectrum` uses shift-invert Arnoldi instead of the dense QZ.
DENSE_MAX = 2500


def _eigs_shift_invert(A, B, count: int, sigma: float) -> tuple[NDArray, NDArray]:
    """The ``count`` eigenvalues of ``A v = lambda (-B) v`` nearest ``sigma``: ARPACK on the operator
    ``(A + sigma B)^-1 (-B)`` (a standard problem; its eigenvalues are ``1/(lambda - sigma)``), one sparse LU."""
    import scipy.sparse.linalg as spla

    lu = spla.splu((A + sigma * B).tocsc())
    n = A.shape[0]
    op = spla.LinearOperator((n, n), matvec=lambda x: lu.solve(-(B @ x)), dtype=float)
    nu, vecs = spla.eigs(op, k=min(count, n - 2), which="LM", tol=1e-12, maxiter=20 * n)
    return sigma + 1.0 / nu, vecs


def spectrum(problem: MovingFrameProblem, delta: float | None = None, count: int | None = None,
             sigma: float = 1.0) -> Spectrum:
    """Eigenvalues of ``E_u v = -lambda E_{u_t} v``, labelled; translations identified.

    All of them by dense QZ (``scipy.linalg.eig``) up to :data:`DENSE_MAX` unknowns, else (or when ``count`` is
    given) the ``count`` (default 60) nearest ``sigma`` by shift-invert Arnoldi.
    """
    if count is None and problem.size <= DENSE_MAX:
        A, B = problem.matrices(delta)
        vals, vecs = scipy.linalg.eig(A, -B)
        method = "qz"
    else:
        A, B = problem.matrices(delta, sparse=True)
        vals, vecs = _eigs_shift_invert(A, B, count or 60, sigma)
        method = "shift-invert arnoldi"
    ok = np.isfinite(vals)
    vals, vecs = vals[ok], vecs[:, ok]
    order = np.argsort(-vals.real)
    modes = classify(problem, vals[order], vecs[:, order])
    leading: dict[tuple[int, str], Mode] = {}
    for m in modes:
        if m.n is not None and m.n in MODES_N and m.purity > 0.5 and (m.n, m.parity) not in leading:
            leading[(m.n, m.parity)] = m
    translations = []
    for par in ("even", "odd"):
        cands = [m for m in modes if m.n == 1 and m.parity == par]
        if cands:
            translations.append(min(cands, key=lambda m: abs(m.eigenvalue)))
    ids = {id(m) for m in translations}
    rest = [m for m in modes if id(m) not in ids]
    stable = bool(rest) and max(m.eigenvalue.real for m in rest) < 0
    cells = problem.cell_mesh.num_cells if problem.solves_b else 0
    return Spectrum(modes, leading, translations, stable, problem.size, problem.M, cells,
                    problem.equilibrium_residual(), {"method": method})


def traveling_spectrum(params: ModelParams, shape: TravelingShape, mesh_size: float,
                       delta: float | None = None) -> Spectrum:
    """:func:`spectrum` of the :class:`MovingFrameProblem` around ``shape`` at ``mesh_size``."""
    return spectrum(MovingFrameProblem(params, shape, mesh_size), delta)


def check_edges(edges: int) -> None:
    """Raise :class:`~fem_cell.errors.SceneError` unless ``12 <= edges <= 400``."""
    from ..errors import SceneError

    if not (isinstance(edges, (int, np.integer)) and 12 <= edges <= 400):
        raise SceneError(f"--stability-edges {edges}: must be an integer in 12 .. 400 (boundary vertices of the "
                         "linearised problem; 100 gives ~1000 unknowns)")


def branch_stability_hook(edges: int = 100, count: int = 4):
    """An ``on_point`` for :func:`~fem_cell.traveling.continuation.continue_branch` that adds ``stable``, the
    translation eigenvalues and the ``count`` leading other eigenvalues (with their mode labels) to each point;
    the linearised problem's mesh has ``edges`` boundary vertices (its size follows the cell along the branch)."""

    def hook(point, newton, tmap) -> None:
        h = point.perimeter / edges
        sp = traveling_spectrum(tmap.params, newton.shape, h)
        point.extra["stable"] = sp.stable
        for m in sp.translations:
            point.extra[f"lambda_translation_{'x' if m.parity == 'even' else 'y'}"] = m.eigenvalue.real
        for i, m in enumerate(sp.others()[:count], start=1):
            point.extra[f"lambda_{i}"] = m.eigenvalue.real
            point.extra[f"lambda_{i}_imag"] = m.eigenvalue.imag
            point.extra[f"lambda_{i}_mode"] = m.label
        for key in ((0, "even"), (2, "even"), (3, "even")):
            if key in sp.leading:
                point.extra[f"lambda_mode_{key[0]}{key[1][0]}"] = sp.leading[key].eigenvalue.real
        point.extra["stability_edges"] = sp.M

    return hook


def write_spectrum(out_dir, sp: Spectrum, extra: dict | None = None) -> dict[str, str]:
    """``stability.csv`` (every eigenvalue with its label), ``stability.json`` (the leading table, the
    translations, settings) and ``spectrum.png``."""
    import csv
    from pathlib import Path

    from ..io import write_summary

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with (out / "stability.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["re", "im", "mode", "n", "parity", "purity", "shape_weight", "pairing"])
        for m in sp.modes:
            w.writerow([repr(float(m.eigenvalue.real)), repr(float(m.eigenvalue.imag)), m.label, "" if m.n is None else m.n,
                        m.parity or "", f"{m.purity:.4f}", f"{m.shape_weight:.4g}", m.pairing])
    summary = {
        "stable": sp.stable,
        "translations": [{"mode": m.label, "re": m.eigenvalue.real, "im": m.eigenvalue.imag} for m in sp.translations],
        "leading": {f"{n}{par[0]}": {"re": m.eigenvalue.real, "im": m.eigenvalue.imag, "purity": m.purity}
                    for (n, par), m in sorted(sp.leading.items())},
        "size": sp.size, "boundary_vertices": sp.M, "cells": sp.cells,
        "equilibrium_residual": {"boundary_law": sp.equilibrium_residual[0], "b_rows": sp.equilibrium_residual[1]},
        **(extra or {}),
    }
    files = {"csv": str(out / "stability.csv"), "summary": str(write_summary(out / "stability.json", summary))}
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ev = np.array([m.eigenvalue for m in sp.modes])
    shape_modes = np.array([m.n is not None for m in sp.modes])
    ax.plot(ev.real[~shape_modes], ev.imag[~shape_modes], ".", color="0.6", ms=3, label="b modes")
    ax.plot(ev.real[shape_modes], ev.imag[shape_modes], "o", ms=3, color="C0", label="shape modes")
    for (n, par), m in sp.leading.items():
        ax.annotate(f"{n}{par[0]}", (m.eigenvalue.real, m.eigenvalue.imag), fontsize=6, xytext=(2, 4 if par ==
                    "even" else -8), textcoords="offset points")
    lo = min(m.eigenvalue.real for m in sp.leading.values()) if sp.leading else -10.0
    ax.set_xlim(1.2 * lo, max(5.0, 0.05 * abs(lo)))
    ax.axvline(0.0, color="k", lw=0.5)
    ax.set_xlabel("Re lambda")
    ax.set_ylabel("Im lambda")
    ax.legend(fontsize=7)
    ax.set_title(f"spectrum in the moving frame ({'stable' if sp.stable else 'unstable'}; translations "
                 f"{', '.join(f'{m.eigenvalue.real:.2g}' for m in sp.translations)})", fontsize=8)
    fig.savefig(out / "spectrum.png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    files["png"] = str(out / "spectrum.png")
    return files


def run_stability(result, edges: int = 100, out_dir=None) -> Spectrum:
    """``fem-cell traveling --stability``: the spectrum around a computed traveling domain
    (:class:`~fem_cell.traveling.TravelingResult`) on a mesh with ``edges`` boundary vertices, written to
    ``out_dir`` if given.

    Raises
    ------
    SceneError
        For ``edges`` outside 12 .. 400.
    """
    check_edges(edges)
    h = result.perimeter / edges
    sp = traveling_spectrum(result.params, result.shape, h)
    if out_dir is not None:
        write_spectrum(out_dir, sp, extra={"edges": edges, "mesh_size": h, "s0": result.s0, "k": result.k,
                                           "area": result.area})
    return sp
