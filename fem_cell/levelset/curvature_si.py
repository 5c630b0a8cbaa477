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

``I - dt C2 L`` is factorised once (``scipy.sparse.linalg.splu``) per
(grid, dt, C2); a step is two pairs of triangular solves (about 2.7 ms at 180 x 90).
Because forward Euler is unstable with the ENO2 upwinding of ``V_rest``,
:meth:`SemiImplicitCurvature.step` wraps the split increment in Heun's
predictor-corrector by default.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.linalg import splu

from .advect import godunov_norm
from .geometry import _derivatives
from .grid import Grid

__all__ = ["SemiImplicitCurvature", "laplacian_matrix", "kappa_grad_norm"]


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


def kappa_grad_norm(psi: NDArray[np.float64], h: float) -> NDArray[np.float64]:
    """``kappa |grad psi|`` by central differences (0 where ``grad psi = 0``)."""
    px, py, pxx, pyy, pxy = _derivatives(psi, h, second=True)
    g2 = px * px + py * py
    num = pxx * py * py - 2.0 * px * py * pxy + pyy * px * px
    ok = g2 > 1e-12 * max(float(np.mean(g2)), 1e-300)
    return np.where(ok, num / np.where(ok, g2, 1.0), 0.0)


class SemiImplicitCurvature:
    """Semi-implicit stepper for ``psi_t + (V_rest - C2 kappa) |grad psi| = 0``.

    Build once per ``(grid, dt, C2)``; then :meth:`step` costs two sparse
    triangular solves plus the explicit terms.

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
    """

    def __init__(self, grid: Grid, dt: float, C2: float, stages: int = 2, scheme: str = "heun"):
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
        self.L = laplacian_matrix(grid)
        n = grid.nx * grid.ny
        # minimum-degree ordering on A^T + A: half the fill of the default COLAMD here (2 ms vs 3.3 ms per solve)
        self._lu = splu((sp.identity(n, format="csr") - (self.dt * self.C2) * self.L).tocsc(), permc_spec="MMD_AT_PLUS_A")

    def explicit_rhs(self, psi: NDArray[np.float64], V_rest=None) -> NDArray[np.float64]:
        """``C2 kappa |grad psi| - V_rest |grad psi|`` (central / Godunov ENO2), the explicit part."""
        g = self.grid
        rhs = self.C2 * kappa_grad_norm(psi, g.h)
        if V_rest is not None:
            v = np.broadcast_to(np.asarray(V_rest, dtype=float), g.shape)
            rhs = rhs - v * godunov_norm(psi, v, g.h)
        return rhs

    def _increment(self, psi, V_rest):
        """``(I - dt C2 L)^{-1} dt E(psi)``: one preconditioned explicit increment."""
        return self._lu.solve(self.dt * self.explicit_rhs(psi, V_rest).ravel()).reshape(self.grid.shape)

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
            star = psi + self._lu.solve(self.dt * e0.ravel()).reshape(g.shape)
            heun = psi + (0.5 * self.dt) * (e0 + self.explicit_rhs(star, V_rest))
            return star + self._lu.solve((heun - star).ravel()).reshape(g.shape)
        d1 = self._increment(psi, V_rest)
        d2 = self._increment(psi + d1, V_rest)
        return psi + 0.5 * (d1 + d2)
