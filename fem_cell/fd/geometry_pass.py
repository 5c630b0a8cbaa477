r"""The per-step geometry of the paper's step in one compiled pass.

The FD step needs, from psi at every node: the normal ``n`` (central
differences), its angle ``phi``, the curvature ``kappa`` and the paper's
perimeter ``P = int (1 - H_eps(psi)) div n dA``. These are the formulas of
:mod:`fem_cell.levelset.geometry` (``normals``, ``curvature(method="formula",
clip=...)``, ``perimeter_div_n``), which evaluate them with numpy one
array expression at a time; at the paper's 180 x 90 grid that cost more than
the rest of the step together. :func:`paper_geometry` evaluates the *same*
formulas (same linearly extrapolated edge ring, same smoothed Heaviside and
thresholds) in one numba pass; ``tests/test_fd_geometry_pass.py`` checks that
it agrees with the level-set functions to rounding, so there is one geometry,
evaluated twice as fast.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..levelset.geometry import DELTA_WIDTH
from ..levelset.geometry import _pad_linear_compiled as _pad_linear

__all__ = ["paper_geometry"]

_TINY = 1e-300


@njit(cache=True)
def _kernel(psi, h, clip, eps, nxo, nyo, kap):
    nx, ny = psi.shape
    p = _pad_linear(psi)
    inv2h = 0.5 / h
    invh2 = 1.0 / (h * h)
    g2sum = 0.0
    for i in range(nx):
        for j in range(ny):
            px = (p[i + 2, j + 1] - p[i, j + 1]) * inv2h
            py = (p[i + 1, j + 2] - p[i + 1, j]) * inv2h
            g2 = px * px + py * py
            g2sum += g2
            g = math.sqrt(g2)
            if g > 0.0:
                inv = 1.0 / max(g, _TINY)
                nxo[i, j] = px * inv
                nyo[i, j] = py * inv
            else:
                nxo[i, j] = 0.0
                nyo[i, j] = 0.0
    thr = 1e-12 * max(g2sum / (nx * ny), _TINY)
    kmax = 1.0 / h
    for i in range(nx):
        for j in range(ny):
            c = p[i + 1, j + 1]
            px = (p[i + 2, j + 1] - p[i, j + 1]) * inv2h
            py = (p[i + 1, j + 2] - p[i + 1, j]) * inv2h
            pxx = (p[i + 2, j + 1] - 2.0 * c + p[i, j + 1]) * invh2
            pyy = (p[i + 1, j + 2] - 2.0 * c + p[i + 1, j]) * invh2
            pxy = (p[i + 2, j + 2] - p[i + 2, j] - p[i, j + 2] + p[i, j]) * (0.25 * invh2)
            g2 = px * px + py * py
            if g2 > thr:
                k = (pxx * py * py - 2.0 * px * py * pxy + pyy * px * px) / (g2 * math.sqrt(g2))
            else:
                k = 0.0
            if clip:
                k = min(max(k, -kmax), kmax)
            kap[i, j] = k
    # the paper's perimeter: div n by central differences of n (linear ring again), weighted by 1 - H_eps
    qx = _pad_linear(nxo)
    qy = _pad_linear(nyo)
    P = 0.0
    for i in range(nx):
        for j in range(ny):
            s = psi[i, j]
            if s >= eps:
                continue
            if s <= -eps:
                w = 1.0
            else:
                x = s / eps
                w = 1.0 - (0.5 + 0.5 * x + math.sin(math.pi * x) / (2.0 * math.pi))
            dv = (qx[i + 2, j + 1] - qx[i, j + 1]) * inv2h + (qy[i + 1, j + 2] - qy[i + 1, j]) * inv2h
            P += dv * w
    return P * h * h


def paper_geometry(
    psi: NDArray[np.float64], h: float, *, clip: bool = True, eps: float = DELTA_WIDTH, out: tuple | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float]:
    """``(n_x, n_y, phi, kappa, P)`` of psi, as the level-set geometry functions compute them.

    Parameters
    ----------
    psi : numpy.ndarray
        Level set, ``(nx, ny)``, ij-indexed, negative inside.
    h : float
        Grid spacing.
    clip : bool
        Limit ``|kappa|`` to ``1/h`` (``curvature(..., clip=True)``).
    eps : float
        Half-width of the smoothed Heaviside of the perimeter, in cells.
    out : tuple of four arrays, optional
        Preallocated ``(n_x, n_y, phi, kappa)``.

    Returns
    -------
    n_x, n_y, phi, kappa : numpy.ndarray
        Unit normal (``(0, 0)`` where ``grad psi = 0``), its angle in
        ``[-pi, pi]`` and ``div n`` by the compact formula.
    P : float
        ``perimeter_div_n(psi, h, eps=eps)``.
    """
    psi = np.ascontiguousarray(psi, dtype=float)
    if psi.ndim != 2 or min(psi.shape) < 3:
        raise ValueError(f"psi must be a 2D array with both sizes >= 3, got shape {psi.shape}")
    if out is None:
        out = tuple(np.empty_like(psi) for _ in range(4))
    nxo, nyo, phio, kap = out
    P = _kernel(psi, float(h), bool(clip), float(eps) * h, nxo, nyo, kap)
    np.arctan2(nyo, nxo, out=phio)  # numpy's vectorised arctan2 is ~10x numba's scalar atan2
    return nxo, nyo, phio, kap, float(P)
