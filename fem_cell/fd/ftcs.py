r"""FTCS update (3.1) of the actin density b, with ghost values at the boundary.

The paper's scheme, inside the cell :math:`\Omega^n = \{\psi^n < 0\}`::

    b_ij^{n+1} = b_ij + f dt/(2 h^2) (b_E^2 + b_W^2 + b_N^2 + b_S^2 - 4 b_ij^2) - gamma dt b_ij

(``f = 1`` for (2.3), ``f = 2`` for the ``Laplacian(b^2)`` of (4.1)). A
neighbour outside the cell is a *ghost point*: its value is found by linear
extrapolation along the grid line through ``b_ij`` and the boundary value
``b0`` at the zero of psi, which lies a fraction ``theta = psi_ij /
(psi_ij - psi_nb)`` of ``h`` away from node ``ij``::

    b_ghost = b0 + (b_ij - b0) (1 - 1/theta)

The paper is silent on small ``theta``, where this extrapolation makes the
explicit step stiff (the weight ``1/theta`` multiplies the node's own value
and the ghost value exceeds ``b0`` by a lot). :data:`GHOSTS` lists the
choices (scene key ``method.fd.ghost``):

``"linear"``
    the extrapolation above with ``theta`` clamped below at ``theta_min``
    (the boundary is moved to ``theta_min h`` there; first order locally).
``"snap"``
    the extrapolation above where every arm has ``theta >= theta_min``; a node
    with a shorter arm is treated as lying on the boundary: its value is the
    linear interpolation between ``b0`` at the boundary and the node opposite
    that arm, ``b0 + (b_opp - b0) theta/(1 + theta)`` (second order, no
    stiffness).
``"node"``
    ``b_ghost = b0`` at the outside node itself (the boundary snapped to the
    grid; first order).

Outside the cell ``b`` is kept at ``b0``, so a node that the boundary sweeps
over starts at the boundary value.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..schema import default
__all__ = ["GHOSTS", "ghost_code", "ftcs_step", "stable_dt_limit"]

#: Ghost-value rules, in the order of their integer codes in the kernels.
GHOSTS = ("linear", "snap", "node")


def ghost_code(ghost: str) -> int:
    """Integer code of a ghost rule (for the compiled kernels)."""
    if ghost not in GHOSTS:
        raise ValueError(f"ghost must be one of {list(GHOSTS)}, got {ghost!r}")
    return GHOSTS.index(ghost)


def stable_dt_limit(h: float, b0: float, diffusion_factor: float = 1.0) -> float:
    """The FTCS stability limit ``dt <= h^2 / (4 f b0)`` (``b <= b0`` is the diffusivity's maximum)."""
    return h * h / (4.0 * diffusion_factor * b0)


@njit(cache=True)
def _ghost(bij: float, pij: float, pnb: float, b0: float, theta_min: float, mode: int) -> float:
    """Value at an outside neighbour (``pnb >= 0``) of the inside node ``ij`` (``pij < 0``)."""
    if mode == 2:
        return b0
    theta = pij / (pij - pnb)
    if theta < theta_min:
        theta = theta_min
    return b0 + (bij - b0) * (1.0 - 1.0 / theta)


@njit(cache=True)
def _ftcs_kernel(b, psi, out, coef, gdt, b0, theta_min, mode):
    nx, ny = b.shape
    bmax = -np.inf
    bad = 0
    for i in range(nx):
        for j in range(ny):
            pij = psi[i, j]
            if not (pij < 0.0):
                out[i, j] = b0
                continue
            bij = b[i, j]
            if i == 0 or j == 0 or i == nx - 1 or j == ny - 1:
                # the cell touches the grid edge: no stencil; the stepper reports it
                out[i, j] = b0
                continue
            pe = psi[i + 1, j]
            pw = psi[i - 1, j]
            pn = psi[i, j + 1]
            ps = psi[i, j - 1]
            if mode == 1:
                # snap: the shortest arm below theta_min makes this a boundary node
                tmin = 2.0
                opp = 0.0
                has_opp = False
                if pe >= 0.0:
                    t = pij / (pij - pe)
                    if t < tmin:
                        tmin = t
                        has_opp = pw < 0.0
                        opp = b[i - 1, j]
                if pw >= 0.0:
                    t = pij / (pij - pw)
                    if t < tmin:
                        tmin = t
                        has_opp = pe < 0.0
                        opp = b[i + 1, j]
                if pn >= 0.0:
                    t = pij / (pij - pn)
                    if t < tmin:
                        tmin = t
                        has_opp = ps < 0.0
                        opp = b[i, j - 1]
                if ps >= 0.0:
                    t = pij / (pij - ps)
                    if t < tmin:
                        tmin = t
                        has_opp = pn < 0.0
                        opp = b[i, j + 1]
                if tmin < theta_min:
                    if has_opp:
                        v = b0 + (opp - b0) * tmin / (1.0 + tmin)
                    else:
                        v = b0
                    out[i, j] = v
                    if v > bmax:
                        bmax = v
                    if not np.isfinite(v):
                        bad += 1
                    continue
            be = b[i + 1, j] if pe < 0.0 else _ghost(bij, pij, pe, b0, theta_min, mode)
            bw = b[i - 1, j] if pw < 0.0 else _ghost(bij, pij, pw, b0, theta_min, mode)
            bn = b[i, j + 1] if pn < 0.0 else _ghost(bij, pij, pn, b0, theta_min, mode)
            bs = b[i, j - 1] if ps < 0.0 else _ghost(bij, pij, ps, b0, theta_min, mode)
            v = bij + coef * (be * be + bw * bw + bn * bn + bs * bs - 4.0 * bij * bij) - gdt * bij
            out[i, j] = v
            if v > bmax:
                bmax = v
            if not np.isfinite(v):
                bad += 1
    return bmax, bad


def ftcs_step(
    b: NDArray[np.float64],
    psi: NDArray[np.float64],
    h: float,
    dt: float,
    b0: float,
    gamma: float,
    diffusion_factor: float = 1.0,
    ghost: str = default("method.fd.ghost"),
    theta_min: float = default("method.fd.theta_min"),
    out: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], float, int]:
    """One FTCS step (3.1) of ``b_t = f Laplacian(b^2/2) - gamma b`` inside ``psi < 0``.

    Parameters
    ----------
    b : numpy.ndarray
        ``b^n`` on the grid nodes, ``(nx, ny)``, ij-indexed.
    psi : numpy.ndarray
        Level set ``psi^n`` (negative inside), same shape.
    h, dt : float
        Grid spacing and time step.
    b0, gamma : float
        Boundary value and depolymerisation rate.
    diffusion_factor : float
        ``f`` (1 for (2.3), 2 for (4.1)).
    ghost : str
        Ghost rule, one of :data:`GHOSTS`.
    theta_min : float
        Smallest boundary fraction used by the ``"linear"`` and ``"snap"`` rules.
    out : numpy.ndarray, optional
        Output array (must not be ``b``).

    Returns
    -------
    b_new : numpy.ndarray
        ``b^{n+1}``: updated inside, ``b0`` outside (and at the grid's edge nodes).
    bmax : float
        Largest value of ``b^{n+1}`` inside (``-inf`` for an empty cell), for
        the maximum-principle check.
    n_bad : int
        Number of non-finite values produced.
    """
    if b.shape != psi.shape:
        raise ValueError(f"b and psi must have the same shape, got {b.shape} and {psi.shape}")
    if not 0.0 < theta_min <= 1.0:
        raise ValueError(f"theta_min must be in (0, 1], got {theta_min}")
    if out is None:
        out = np.empty_like(b)
    elif out is b:
        raise ValueError("out must not be the input array b")
    coef = diffusion_factor * dt / (2.0 * h * h)
    bmax, bad = _ftcs_kernel(b, psi, out, coef, gamma * dt, b0, theta_min, ghost_code(ghost))
    return out, float(bmax), int(bad)
