r"""Reinitialisation of psi to a signed distance, keeping its zero contour in place.

Solves the Sussman-Smereka-Osher (1994) equation (the paper's (3.4))::

    psi_tau = S(psi0) (1 - |grad psi|),     psi(tau = 0) = psi0

in pseudo-time with Godunov's Hamiltonian on ENO2 one-sided differences and
Heun (TVD-RK2) steps ``dtau = cfl h``. The sign is smoothed as
``S = psi0 / sqrt(psi0^2 + |grad psi0|^2 h^2)`` (Peng et al. 1999, the
scale-free form of Sussman's ``psi0/sqrt(psi0^2 + h^2)``).

Subcell fix (Russo & Smereka 2000): at the nodes next to the interface (a
sign change of psi0 to one of the four neighbours) the upwind stencil would
cross the interface and drag it, so there the equation is replaced by a
relaxation towards the distance estimated once from psi0,
``D = h psi0 / Delta psi0`` (``Delta psi0`` the largest of the one-sided and
central differences)::

    psi_tau = -(sgn(psi0) |psi| - D) / h

This keeps the interface fixed to O(h^2): measured, the zero contour moves
by at most about 0.01 h per call on circles and ellipses whose psi0 is far
from a distance function (see ``docs/levelset.md``; the tests assert
< 0.05 h). Only nodes with ``|psi0| <= band h`` are updated (the paper's band
of half-width alpha cells), the others keep their values.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .advect import _M, _godunov
from .grid import Grid, spacing

__all__ = ["reinitialize", "interface_displacement"]


@njit(cache=True)
def _setup(psi0, h, band):  # pragma: no cover - compiled
    """Smoothed sign S, interface-node flag and RS distance D, band mask."""
    nx, ny = psi0.shape
    S = np.zeros((nx, ny))
    D = np.zeros((nx, ny))
    iface = np.zeros((nx, ny), dtype=np.bool_)
    active = np.zeros((nx, ny), dtype=np.bool_)
    for i in range(nx):
        im = max(i - 1, 0)
        ip = min(i + 1, nx - 1)
        for j in range(ny):
            jm = max(j - 1, 0)
            jp = min(j + 1, ny - 1)
            p = psi0[i, j]
            active[i, j] = abs(p) <= band * h
            gx = 0.5 * (psi0[ip, j] - psi0[im, j]) / h
            gy = 0.5 * (psi0[i, jp] - psi0[i, jm]) / h
            S[i, j] = p / math.sqrt(p * p + (gx * gx + gy * gy) * h * h + 1e-300)
            if (p * psi0[ip, j] < 0.0 or p * psi0[im, j] < 0.0 or p * psi0[i, jp] < 0.0 or p * psi0[i, jm] < 0.0
                    or (p == 0.0)):
                iface[i, j] = True
                d = max(math.sqrt((0.5 * (psi0[ip, j] - psi0[im, j])) ** 2 + (0.5 * (psi0[i, jp] - psi0[i, jm])) ** 2),
                        abs(psi0[ip, j] - p), abs(p - psi0[im, j]), abs(psi0[i, jp] - p), abs(p - psi0[i, jm]),
                        1e-300)
                D[i, j] = h * p / d
    return S, D, iface, active


@njit(cache=True)
def _rhs(psi, psi0, S, D, iface, active, h, g, out):  # pragma: no cover - compiled
    _godunov(psi, S, h, g)
    nx, ny = psi.shape
    for i in range(nx):
        for j in range(ny):
            if not active[i, j]:
                out[i, j] = 0.0
            elif iface[i, j]:
                s = 1.0 if psi0[i, j] > 0.0 else (-1.0 if psi0[i, j] < 0.0 else 0.0)
                out[i, j] = -(s * abs(psi[i, j]) - D[i, j]) / h
            else:
                out[i, j] = S[i, j] * (1.0 - g[i, j])


@njit(cache=True)
def _iterate(psi0, h, band, iterations, cfl):  # pragma: no cover - compiled
    S, D, iface, active = _setup(psi0, h, band)
    psi = psi0.copy()
    g = np.empty_like(psi)
    l0 = np.empty_like(psi)
    l1 = np.empty_like(psi)
    dtau = cfl * h
    for _ in range(iterations):
        _rhs(psi, psi0, S, D, iface, active, h, g, l0)
        star = psi + dtau * l0
        _rhs(star, psi0, S, D, iface, active, h, g, l1)
        psi += 0.5 * dtau * (l0 + l1)
    return psi


def reinitialize(
    psi: NDArray[np.float64],
    h: float | Grid,
    band: float = 10.0,
    iterations: int | None = None,
    subcell: bool = True,
    *,
    cfl: float = 0.5,
) -> NDArray[np.float64]:
    """Bring ``psi`` back to a signed distance in a band around its zero contour.

    Parameters
    ----------
    psi : (nx, ny) array
        Level set (negative inside).
    h : float or Grid
        Grid spacing.
    band : float
        Half-width of the band, in grid cells (the paper's alpha, scene key
        ``method.fd.reinit_band``): nodes with ``|psi| > band h`` are left as they are.
    iterations : int, optional
        Pseudo-time steps; default ``ceil(band / cfl)`` + 2, enough for the
        distance to travel across the band.
    subcell : bool
        Apply the Russo-Smereka fix (default). ``False`` gives plain SSO, whose
        zero contour drifts by a fraction of h per call (kept for comparison).
    cfl : float
        ``dtau = cfl h``; at most 0.5 for Heun + ENO2.

    Returns
    -------
    numpy.ndarray
        The reinitialised psi (a new array).
    """
    h = spacing(h)
    psi = np.ascontiguousarray(psi, dtype=float)
    if psi.ndim != 2 or min(psi.shape) < 3:
        raise ValueError(f"psi must be a 2D (nx, ny) array with nx, ny >= 3, got shape {psi.shape}")
    if not band > 0.0:
        raise ValueError(f"band must be positive (grid cells), got {band!r}")
    if not 0.0 < cfl <= 0.5:
        raise ValueError(f"cfl must be in (0, 0.5], got {cfl!r}")
    if iterations is None:
        iterations = int(math.ceil(band / cfl)) + 2
    if int(iterations) < 0:
        raise ValueError(f"iterations must be >= 0, got {iterations!r}")
    if not np.all(np.isfinite(psi)):
        raise ValueError("psi has non-finite values")
    if subcell:
        return _iterate(psi, h, float(band), int(iterations), float(cfl))
    return _iterate_plain(psi, h, float(band), int(iterations), float(cfl))


@njit(cache=True)
def _iterate_plain(psi0, h, band, iterations, cfl):  # pragma: no cover - compiled
    S, D, iface, active = _setup(psi0, h, band)
    iface[:, :] = False
    psi = psi0.copy()
    g = np.empty_like(psi)
    l0 = np.empty_like(psi)
    l1 = np.empty_like(psi)
    dtau = cfl * h
    for _ in range(iterations):
        _rhs(psi, psi0, S, D, iface, active, h, g, l0)
        star = psi + dtau * l0
        _rhs(star, psi0, S, D, iface, active, h, g, l1)
        psi += 0.5 * dtau * (l0 + l1)
    return psi


def interface_displacement(psi_before: NDArray[np.float64], psi_after: NDArray[np.float64], grid: Grid) -> float:
    """Largest distance the zero contour moved between two level sets.

    The maximum over the vertices of the zero contour of ``psi_after`` of the
    exact distance to the zero-contour polygons of ``psi_before`` (both by
    marching squares, so their common interpolation error cancels). Use it to
    monitor a reinitialisation.
    """
    from .contour import zero_contours
    from .distance import polygon_signed_distance

    old = zero_contours(psi_before, grid)
    new = zero_contours(psi_after, grid)
    if not old or not new:
        raise ValueError("interface_displacement: a level set has no zero contour")
    return float(max(np.abs(polygon_signed_distance(p, old)).max() for p in new))
