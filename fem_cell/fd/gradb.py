r"""|grad b| on the grid by the paper's forward differences, and its values outside the cell.

Inside the cell (``psi < 0``) the paper writes::

    |grad b|_ij = sqrt(((b_{i+1,j} - b_ij)/h)^2 + ((b_{i,j+1} - b_ij)/h)^2)

with the ghost value (:mod:`fem_cell.fd.ftcs`) for a forward neighbour
outside the cell. V_n is evaluated at every grid node, so |grad b| is needed
outside the cell too, where the paper is silent. :data:`OUTSIDE` lists the
choices (scene key ``method.fd.gradb_outside``):

``"extend"``
    constant extension along the normals: ``grad q . grad psi = 0`` solved
    by first-order upwinding, node by node in increasing psi (a fast-marching
    sweep that reuses psi as the distance), within ``band`` cells of the
    boundary; 0 beyond.
``"b0"``
    ``b = b0`` at the outside nodes and the same forward differences there
    (non-zero only where a forward neighbour is inside).
``"zero"``
    ``|grad b| = 0`` outside.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..schema import default
from .ftcs import _ghost, ghost_code

__all__ = ["OUTSIDE", "grad_b_forward"]

#: Rules for |grad b| at nodes outside the cell, in the order of their codes.
OUTSIDE = ("extend", "b0", "zero")
_THETA_FLOOR = 1e-6


@njit(cache=True)
def _forward_kernel(b, psi, out, inv_h, b0, theta_min, mode, outside, band_psi):
    nx, ny = b.shape
    n_band = 0
    for i in range(nx):
        for j in range(ny):
            pij = psi[i, j]
            bij = b[i, j]
            if i == nx - 1 or j == ny - 1:
                out[i, j] = 0.0
                continue
            pe = psi[i + 1, j]
            pn = psi[i, j + 1]
            if pij < 0.0:
                be = b[i + 1, j] if pe < 0.0 else _ghost(bij, pij, pe, b0, theta_min, mode)
                bn = b[i, j + 1] if pn < 0.0 else _ghost(bij, pij, pn, b0, theta_min, mode)
            elif outside == 1:
                # b = b0 outside; inside forward neighbours keep their value
                bij = b0
                be = b[i + 1, j] if pe < 0.0 else b0
                bn = b[i, j + 1] if pn < 0.0 else b0
            else:
                out[i, j] = 0.0
                if outside == 0 and pij < band_psi:
                    n_band += 1
                continue
            gx = (be - bij) * inv_h
            gy = (bn - bij) * inv_h
            out[i, j] = np.sqrt(gx * gx + gy * gy)
    return n_band


@njit(cache=True)
def _extend_kernel(psi, q, band_psi, n_band):
    """Upwind constant extension of q into 0 <= psi < band_psi, in increasing psi."""
    nx, ny = psi.shape
    idx = np.empty(n_band, dtype=np.int64)
    key = np.empty(n_band)
    k = 0
    for i in range(nx):
        for j in range(ny):
            p = psi[i, j]
            if p >= 0.0 and p < band_psi and i < nx - 1 and j < ny - 1:
                idx[k] = i * ny + j
                key[k] = p
                k += 1
    order = np.argsort(key[:k])
    done = psi < 0.0
    for m in range(k):
        c = idx[order[m]]
        i = c // ny
        j = c - i * ny
        p = psi[i, j]
        num = 0.0
        den = 0.0
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            a = i + di
            bb = j + dj
            if a < 0 or bb < 0 or a >= nx or bb >= ny:
                continue
            if done[a, bb]:
                w = p - psi[a, bb]
                if w > 0.0:
                    num += w * q[a, bb]
                    den += w
        q[i, j] = num / den if den > 0.0 else 0.0
        done[i, j] = True


def grad_b_forward(
    b: NDArray[np.float64],
    psi: NDArray[np.float64],
    h: float,
    b0: float,
    ghost: str = default("method.fd.ghost"),
    theta_min: float = default("method.fd.theta_min"),
    outside: str = default("method.fd.gradb_outside"),
    band: float = default("method.fd.extension_band"),
    out: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """The paper's forward-difference |grad b| at every grid node.

    Parameters
    ----------
    b, psi : numpy.ndarray
        ``b^n`` and the level set, ``(nx, ny)``, ij-indexed, psi < 0 inside.
    h : float
        Grid spacing.
    b0 : float
        Boundary value of b.
    ghost : str
        Ghost rule of :mod:`fem_cell.fd.ftcs` for forward neighbours outside
        (``"snap"`` uses the ``"linear"`` one here, to the true boundary).
    theta_min : float
        Clamp of the ``"linear"`` rule, the same as in the FTCS step so that
        the quotient sees the boundary that b was computed for. With
        ``"snap"`` the extrapolation goes to the true boundary (clamped only
        at 1e-6, against 0/0): a difference quotient has no stability limit.
    outside : str
        Rule outside the cell, one of :data:`OUTSIDE`.
    band : float
        Width of the ``"extend"`` band, in cells.
    out : numpy.ndarray, optional
        Output array.

    Returns
    -------
    numpy.ndarray
        ``|grad b|``, ``(nx, ny)``.
    """
    if outside not in OUTSIDE:
        raise ValueError(f"outside must be one of {list(OUTSIDE)}, got {outside!r}")
    if b.shape != psi.shape:
        raise ValueError(f"b and psi must have the same shape, got {b.shape} and {psi.shape}")
    if out is None:
        out = np.empty_like(b)
    mode = ghost_code(ghost)
    if mode == 1:
        mode = 0
        # b was computed for the true boundary: extrapolate to it (a quotient has no stability limit)
        theta_min = _THETA_FLOOR
    code = OUTSIDE.index(outside)
    band_psi = band * h
    n_band = _forward_kernel(b, psi, out, 1.0 / h, b0, theta_min, mode, code, band_psi)
    if code == 0 and n_band:
        _extend_kernel(psi, out, band_psi, n_band)
    return out
