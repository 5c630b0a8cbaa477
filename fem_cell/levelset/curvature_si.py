r"""Semi-implicit curvature motion (the linear splitting of Smereka 2003).

Motion with ``V = V_rest - C2 kappa``, i.e. ``psi_t = C2 kappa |grad psi| - V_rest |grad psi|``,
is advanced by::

    (I - dt C2 L) psi^{n+1} = psi^n - dt C2 L psi^n + dt C2 (kappa |grad psi|)^n - dt V_rest |grad psi^n|

with ``L`` the 5-point Laplacian. For a signed distance
``kappa |grad psi| = L psi - psi_nn``, so the explicit remainder only holds
the normal second derivative, and a Fourier analysis of the frozen-coefficient
problem gives the amplification ``(1 + a|k|^2 - a k_t^2) / (1 + a|k|^2)`` in
``(0, 1]`` (``a = dt C2``, ``k_t`` the tangential wave number): no step limit
from the curvature term. The time step is then bounded only by the advective
CFL of ``V_rest`` (:func:`fem_cell.levelset.advect.cfl_dt`), instead of the
explicit limit (``dt <= h^2 / (4 C2)`` as usually quoted; measured for
``advect_normal`` with ``V = -C2 kappa``: stable at 0.8 h^2/C2, unstable at
1.0). The price is first order in time: the splitting error is
``dt^2 C2 L psi_t`` per step, about ``dt C2 int kappa^3`` in the radius of a
shrinking circle (``docs/levelset.md``: 1.8e-3 at dt = 0.001, 1e-2 at
dt = 0.016 for R from 0.5 to 0.3). The implicit solve spreads the grid edge's
ghost error over ``sqrt(dt C2)``: keep the interface ~10 ``sqrt(dt C2)`` from
the edge.

``kappa |grad psi|`` uses central differences,
``(psi_xx psi_y^2 - 2 psi_x psi_y psi_xy + psi_yy psi_x^2) / |grad psi|^2``;
``V_rest |grad psi|`` Godunov's ENO2 upwinding. At the grid
edge both ``L`` and the curvature term use linearly extrapolated ghost nodes,
so that the explicit and implicit Laplacians cancel exactly for a planar psi.

``I - dt C2 L`` is solved exactly by its eigenvectors (:class:`HelmholtzSolver`): ``L`` is the sum of
the two 1D second-difference operators, and with the linear-extrapolation ghosts (zero first and last
rows) their eigenvectors are the two linear functions (eigenvalue 0) and the sines
``sin(k pi i / (n - 1))`` (eigenvalue ``-4 sin^2(k pi / (2 (n - 1))) / h^2``). A solve is a type-I discrete
sine transform along each axis, a division by ``1 - dt C2 (lambda_x + lambda_y)``, and the inverse
transforms: ``O(N log N)``, nothing to factorise when ``dt`` or the grid changes, and the same values as a
sparse LU of the matrix to round-off (``laplacian_matrix`` keeps the matrix for that comparison;
``tests/test_levelset_curvature_si.py``). The explicit term is one compiled pass.
Because forward Euler is unstable with the ENO2 upwinding of ``V_rest``,
:meth:`SemiImplicitCurvature.step` wraps the split increment in Heun's
predictor-corrector by default.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from numba import njit
from numpy.typing import NDArray
from scipy.fft import dst, idst

from ..schema import default
from .advect import SCHEMES, godunov_norm
from .geometry import _pad_linear_compiled
from .grid import Grid

__all__ = ["SemiImplicitCurvature", "HelmholtzSolver", "laplacian_matrix", "kappa_grad_norm", "KAPPA_ORDERS"]


def _second_difference_1d(n: int, h: float) -> sp.csr_matrix:
    """(u_{k+1} - 2 u_k + u_{k-1}) / h^2 with linear-extrapolation ghosts: zero rows at both ends."""
    main = np.full(n, -2.0)
    off = np.ones(n - 1)
    D = sp.diags([off, main, off], [-1, 0, 1], format="lil")
    D[0, :] = 0.0
    D[n - 1, :] = 0.0
    return (D.tocsr() / h**2).tocsr()


def laplacian_matrix(grid: Grid) -> sp.csr_matrix:
    """5-point Laplacian on the nodes (C order ``i*ny + j``), linear-extrapolation ghosts at the edge."""
    Dx = _second_difference_1d(grid.nx, grid.h)
    Dy = _second_difference_1d(grid.ny, grid.h)
    return (sp.kron(Dx, sp.identity(grid.ny)) + sp.kron(sp.identity(grid.nx), Dy)).tocsr()


@njit(cache=True)
def _store_numerator(out, g2, i, j, px, py, pxx, pyy, pxy):  # pragma: no cover - compiled
    """``kappa |grad psi|^3`` into ``out[i, j]`` and ``|grad psi|^2`` into ``g2[i, j]`` (returned) from
    psi's derivatives at the node."""
    q = px * px + py * py
    g2[i, j] = q
    out[i, j] = pxx * py * py - 2.0 * px * py * pxy + pyy * px * px
    return q


@njit(cache=True)
def _divide_by_grad2(out, g2, total):  # pragma: no cover - compiled
    """``out / |grad psi|^2`` in place, 0 where ``|grad psi|^2`` is below 1e-12 of its mean over the array
    (``total`` its sum): ``|grad psi| ~ 0`` only where psi is flat (clamped) or at isolated medial-axis nodes."""
    nx, ny = out.shape
    tol = 1e-12 * max(total / (nx * ny), 1e-300)
    for i in range(nx):
        for j in range(ny):
            out[i, j] = out[i, j] / g2[i, j] if g2[i, j] > tol else 0.0


@njit(cache=True)
def _kappa_grad_norm_padded(p, h, out):  # pragma: no cover - compiled
    """``kappa |grad psi|`` from psi with one ring of ghosts, the operations of ``geometry._derivatives``."""
    nx, ny = out.shape
    g2 = np.empty((nx, ny))
    total = 0.0
    for i in range(nx):
        for j in range(ny):
            c = p[i + 1, j + 1]
            px = (p[i + 2, j + 1] - p[i, j + 1]) / (2.0 * h)
            py = (p[i + 1, j + 2] - p[i + 1, j]) / (2.0 * h)
            pxx = (p[i + 2, j + 1] - 2.0 * c + p[i, j + 1]) / h**2
            pyy = (p[i + 1, j + 2] - 2.0 * c + p[i + 1, j]) / h**2
            pxy = (p[i + 2, j + 2] - p[i + 2, j] - p[i, j + 2] + p[i, j]) / (4.0 * h**2)
            total += _store_numerator(out, g2, i, j, px, py, pxx, pyy, pxy)
    _divide_by_grad2(out, g2, total)


@njit(cache=True)
def _kappa_grad_norm_padded4(p, h, out):  # pragma: no cover - compiled
    """``kappa |grad psi|`` from psi with two rings of ghosts, by fourth-order central differences
    (five points along each axis; ``psi_xy`` the product of the two five-point first differences)."""
    nx, ny = out.shape
    w = np.array([1.0, -8.0, 0.0, 8.0, -1.0])
    g2 = np.empty((nx, ny))
    total = 0.0
    for i in range(nx):
        for j in range(ny):
            a, b = i + 2, j + 2
            c = p[a, b]
            px = (8.0 * (p[a + 1, b] - p[a - 1, b]) - (p[a + 2, b] - p[a - 2, b])) / (12.0 * h)
            py = (8.0 * (p[a, b + 1] - p[a, b - 1]) - (p[a, b + 2] - p[a, b - 2])) / (12.0 * h)
            pxx = (16.0 * (p[a + 1, b] + p[a - 1, b]) - (p[a + 2, b] + p[a - 2, b]) - 30.0 * c) / (12.0 * h**2)
            pyy = (16.0 * (p[a, b + 1] + p[a, b - 1]) - (p[a, b + 2] + p[a, b - 2]) - 30.0 * c) / (12.0 * h**2)
            pxy = 0.0
            for k in (0, 1, 3, 4):
                for m in (0, 1, 3, 4):
                    pxy += w[k] * w[m] * p[a + k - 2, b + m - 2]
            pxy /= 144.0 * h**2
            total += _store_numerator(out, g2, i, j, px, py, pxx, pyy, pxy)
    _divide_by_grad2(out, g2, total)


@njit(cache=True)
def _kappa_grad_norm(psi, h, out):  # pragma: no cover - compiled
    """:func:`_kappa_grad_norm_padded` of psi with its linear ghosts (``geometry._pad_linear``, compiled)."""
    _kappa_grad_norm_padded(_pad_linear_compiled(psi), h, out)


#: The orders of :func:`kappa_grad_norm`'s central differences.
KAPPA_ORDERS = (2, 4)


def kappa_grad_norm(psi: NDArray[np.float64], h: float, order: int = default("method.fe.curvature_order")
                    ) -> NDArray[np.float64]:
    """``kappa |grad psi|`` by central differences (0 where ``grad psi = 0``), linear ghosts at the edge.

    ``order`` 2: three-point differences (one ring of linearly extrapolated ghosts); 4: five-point
    differences (two rings, psi reflected oddly about the edge node, which continues a linear psi). On a
    signed distance to a circle of curvature ``kappa`` the second-order term is ``kappa`` times
    ``1 - c (kappa h)^2`` at the nodes next to it, ``c`` about 0.16 averaged over the circle's position; the
    fourth-order one removes that (``tests/test_levelset_curvature_si.py``).
    """
    if order not in KAPPA_ORDERS:
        raise ValueError(f"order must be one of {KAPPA_ORDERS}, got {order!r}")
    psi = np.asarray(psi, dtype=float)
    out = np.empty(psi.shape)
    if order == 4:
        _kappa_grad_norm_padded4(np.pad(psi, 2, mode="reflect", reflect_type="odd"), float(h), out)
        return out
    _kappa_grad_norm(psi, float(h), out)
    return out


def _axis_modes(n: int, h: float) -> NDArray[np.float64]:
    """Eigenvalues of the 1D second difference with zero end rows: 0, 0 (linear functions), then the sines."""
    k = np.arange(1, n - 1)
    return np.concatenate([[0.0, 0.0], -4.0 / h**2 * np.sin(k * math.pi / (2.0 * (n - 1))) ** 2])


@njit(cache=True)
def _split_linear(f, interior):  # pragma: no cover - compiled
    """Along the last axis: ``c0 = f[:, 0]``, ``c1 = (f[:, -1] - c0) / (n - 1)``, and into ``interior`` the rest
    ``f[:, j] - (c0 + j c1)`` at ``j = 1 .. n - 2``; returns ``c0, c1``."""
    m, n = f.shape
    c0 = np.empty(m)
    c1 = np.empty(m)
    for i in range(m):
        a = f[i, 0]
        b = (f[i, n - 1] - a) / (n - 1)
        c0[i], c1[i] = a, b
        for j in range(1, n - 1):
            interior[i, j - 1] = f[i, j] - (a + j * b)
    return c0, c1


@njit(cache=True)
def _join_linear(c0, c1, interior, out):  # pragma: no cover - compiled
    """Inverse of :func:`_split_linear`: ``out[:, j] = c0 + j c1`` (+ ``interior[:, j - 1]`` inside)."""
    m, n = out.shape
    for i in range(m):
        out[i, 0] = c0[i]
        for j in range(1, n - 1):
            out[i, j] = (c0[i] + j * c1[i]) + interior[i, j - 1]
        out[i, n - 1] = c0[i] + (n - 1) * c1[i]


def _to_modes(f: NDArray[np.float64]) -> NDArray[np.float64]:
    """Coefficients along the last axis: [value at 0, slope per node, DST-I of the rest on the interior]."""
    f = np.ascontiguousarray(f)
    out = np.empty_like(f)
    interior = np.empty((f.shape[0], f.shape[1] - 2))
    out[:, 0], out[:, 1] = _split_linear(f, interior)
    out[:, 2:] = dst(interior, type=1, axis=-1, overwrite_x=True)
    return out


def _from_modes(c: NDArray[np.float64]) -> NDArray[np.float64]:
    """Inverse of :func:`_to_modes`."""
    out = np.empty_like(c)
    _join_linear(np.ascontiguousarray(c[:, 0]), np.ascontiguousarray(c[:, 1]),
                 np.ascontiguousarray(idst(c[:, 2:], type=1, axis=-1)), out)
    return out


@njit(cache=True)
def _thomas_factors(nx, r, shift):  # pragma: no cover - compiled
    """The elimination factors of :func:`_tridiagonal_x` for each column: the divisors ``den`` and the
    multipliers ``cp`` (they depend on the system only, not on the right-hand side)."""
    ny = shift.shape[0]
    cp = np.zeros((nx, ny))
    den = np.zeros((nx, ny))
    for l in range(ny):
        d0 = 1.0 + shift[l]
        b = d0 + 2.0 * r
        den[0, l] = d0
        den[nx - 1, l] = d0
        cp[1, l] = -r / b
        den[1, l] = b
        for i in range(2, nx - 1):
            den[i, l] = b + r * cp[i - 1, l]
            cp[i, l] = -r / den[i, l]
    return cp, den


@njit(cache=True)
def _tridiagonal_x(c, r, cp, den):  # pragma: no cover - compiled
    """In place, for each column l: ``(1 + shift_l) u_i - r (u_{i-1} - 2 u_i + u_{i+1}) = c_i`` on the
    interior rows, ``(1 + shift_l) u_i = c_i`` on the first and last (the zero rows of the 1D operator).
    Thomas' algorithm with the factors of :func:`_thomas_factors`, row by row (all columns at once); the
    rows are diagonally dominant (``shift >= 0``)."""
    nx, ny = c.shape
    for l in range(ny):
        c[0, l] /= den[0, l]
        c[nx - 1, l] /= den[nx - 1, l]
        c[1, l] += r * c[0, l]
        c[nx - 2, l] += r * c[nx - 1, l]
        c[1, l] /= den[1, l]
    for i in range(2, nx - 1):
        for l in range(ny):
            c[i, l] = (c[i, l] + r * c[i - 1, l]) / den[i, l]
    for i in range(nx - 3, 0, -1):
        for l in range(ny):
            c[i, l] -= cp[i, l] * c[i + 1, l]


class HelmholtzSolver:
    """Exact solver of ``(I - a L) u = f`` on an ``(nx, ny)`` node grid, ``L`` :func:`laplacian_matrix`.

    Along y, ``f`` is expanded in the eigenvectors of the 1D operator (module docstring): the linear
    interpolant of the two end values, then a type-I sine transform of the rest. Each y-mode ``l`` then
    satisfies a tridiagonal system along x, ``(1 - a lambda_l) u - a D_xx u = f_l``, solved by Thomas'
    algorithm (diagonally dominant: ``-lambda_l >= 0``), and the inverse transform gives ``u``. The same
    values as a sparse LU of ``I - a L`` to round-off, with nothing to factorise.
    """

    def __init__(self, shape: tuple[int, int], h: float, a: float):
        nx, ny = shape
        if nx < 3 or ny < 3:
            raise ValueError(f"HelmholtzSolver needs at least 3 nodes per axis, got {shape}")
        self.shape = (int(nx), int(ny))
        self._r = float(a) / h**2
        self._shift = np.ascontiguousarray(-float(a) * _axis_modes(ny, h))
        self._cp, self._den = _thomas_factors(self.shape[0], self._r, self._shift)

    def solve(self, f: NDArray[np.float64]) -> NDArray[np.float64]:
        """``u`` with ``(I - a L) u = f``."""
        c = _to_modes(np.asarray(f, dtype=float))
        _tridiagonal_x(c, self._r, self._cp, self._den)
        return _from_modes(c)


class SemiImplicitCurvature:
    """Semi-implicit stepper for ``psi_t + (V_rest - C2 kappa) |grad psi| = 0``.

    Cheap to build (no factorisation); :meth:`step` costs two sine-transform
    solves plus the explicit terms.

    Parameters
    ----------
    grid : Grid
    dt : float
        Time step (bounded by the advective CFL of ``V_rest`` only).
    C2 : float
        Curvature coefficient, ``>= 0``.
    stages : {2, 1}
        Heun predictor-corrector on the preconditioned increment (default) or
        Smereka's single step (see :meth:`step`).
    scheme : {"heun", "corrected"}
        With ``stages=2``: ``"heun"`` (default) averages two preconditioned
        increments; ``"corrected"`` preconditions only the correction to the
        predictor, which makes the stabilisation term O(dt^3) per step
        (second order in time without reinitialisation, 3-10x smaller errors
        with it; see :meth:`step` and ``docs/levelset.md``).
    solver : HelmholtzSolver, optional
        The solver of ``(I - dt C2 L) u = f`` on this grid, when the caller keeps one from step to step
        (:meth:`fem_cell.levelset.band.NarrowBand.solver`); built here otherwise.
    order : {4, 2}
        The central differences of the explicit ``kappa |grad psi|`` (:func:`kappa_grad_norm`); the
        preconditioner keeps the five-point ``L``.
    transport : {"weno5", "eno2"}
        The one-sided differences of the Godunov term of ``V_rest`` (:data:`~fem_cell.levelset.advect.SCHEMES`).
    """

    def __init__(self, grid: Grid, dt: float, C2: float, stages: int = 2, scheme: str = "heun",
                 solver: HelmholtzSolver | None = None, order: int = default("method.fe.curvature_order"),
                 transport: str = default("method.fe.transport")):
        if order not in KAPPA_ORDERS:
            raise ValueError(f"order must be one of {KAPPA_ORDERS}, got {order!r}")
        self.order = int(order)
        if transport not in SCHEMES:
            raise ValueError(f"transport must be one of {SCHEMES}, got {transport!r}")
        self.transport = transport
        if not dt > 0.0:
            raise ValueError(f"dt must be positive, got {dt!r}")
        if not C2 >= 0.0:
            raise ValueError(f"C2 must be >= 0, got {C2!r}")
        self.grid = grid
        self.dt = float(dt)
        self.C2 = float(C2)
        if stages not in (1, 2):
            raise ValueError(f"stages must be 1 (Smereka) or 2 (Heun), got {stages!r}")
        self.stages = stages
        if scheme not in ("heun", "corrected"):
            raise ValueError(f"scheme must be 'heun' or 'corrected', got {scheme!r}")
        self.scheme = scheme
        if solver is not None and solver.shape != tuple(grid.shape):
            raise ValueError(f"solver is for a {solver.shape} grid, not {tuple(grid.shape)}")
        self._solver = solver if solver is not None else HelmholtzSolver(grid.shape, grid.h, self.dt * self.C2)

    def explicit_rhs(self, psi: NDArray[np.float64], V_rest=None, transport: str | None = None
                     ) -> NDArray[np.float64]:
        """``C2 kappa |grad psi| - V_rest |grad psi|`` (central differences / Godunov), the explicit part.

        ``transport``: the one-sided differences of the Godunov term (:data:`~fem_cell.levelset.advect.SCHEMES`);
        default the stepper's.
        """
        transport = self.transport if transport is None else transport
        g = self.grid
        rhs = self.C2 * kappa_grad_norm(psi, g.h, self.order)
        if V_rest is not None:
            v = np.broadcast_to(np.asarray(V_rest, dtype=float), g.shape)
            rhs = rhs - v * godunov_norm(psi, v, g.h, transport, moving=True)
        return rhs

    def solve(self, r: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(I - dt C2 L)^{-1} r`` for a grid field ``r`` (the preconditioner of :meth:`step`)."""
        return self._solver.solve(np.asarray(r, dtype=float))

    def _increment(self, psi, V_rest):
        """``(I - dt C2 L)^{-1} dt E(psi)``: one preconditioned explicit increment."""
        return self._solver.solve(self.dt * self.explicit_rhs(psi, V_rest))

    def step(self, psi: NDArray[np.float64], V_rest=None) -> NDArray[np.float64]:
        """``psi^{n+1}`` from ``psi^n`` and the rest of the normal speed ``V_rest`` (nodes or scalar; ``None`` = 0).

        With ``stages=1`` this is Smereka's scheme, ``(I - dt C2 L)(psi^{n+1} - psi^n) = dt E(psi^n)``
        (the form above, rearranged). With ``stages=2`` (default) the same preconditioned
        increment is used in Heun's predictor-corrector,
        ``psi^{n+1} = psi^n + (d(psi^n) + d(psi^n + d(psi^n))) / 2``: forward Euler is unstable
        with the ENO2 upwind differences of ``V_rest``, Heun is not (amplification of the curvature
        modes ``1 - r + r^2/2``, ``r`` in ``[0, 1)``). Still first order in time.

        With ``scheme="corrected"`` the predictor ``psi* = psi^n + d(psi^n)`` is kept and only the
        correction towards the explicit Heun value ``Y = psi^n + dt (E(psi^n) + E(psi*))/2`` is
        preconditioned: ``psi^{n+1} = psi* + (I - dt C2 L)^{-1} (Y - psi*)``. The stabilisation then
        acts on an O(dt^2) quantity, so the scheme is second order in time; the frozen-coefficient
        amplification of the curvature modes stays in ``[-1/2, 1]``.
        """
        g = self.grid
        g.check(psi, "psi")
        psi = np.asarray(psi, dtype=float)
        if self.stages == 1:
            return psi + self._increment(psi, V_rest)
        if self.scheme == "corrected":
            e0 = self.explicit_rhs(psi, V_rest)
            star = psi + self._solver.solve(self.dt * e0)
            heun = psi + (0.5 * self.dt) * (e0 + self.explicit_rhs(star, V_rest))
            return star + self._solver.solve(heun - star)
        d1 = self._increment(psi, V_rest)
        d2 = self._increment(psi + d1, V_rest)
        return psi + 0.5 * (d1 + d2)
