r"""Reinitialisation of psi to a signed distance, keeping its zero contour in place.

Solves the Sussman-Smereka-Osher (1994) equation (the paper's (3.4))::

    psi_tau = S(psi0) (1 - |grad psi|),     psi(tau = 0) = psi0

in pseudo-time with Godunov's Hamiltonian on ENO2 one-sided differences and
Heun (TVD-RK2) steps ``dtau = cfl h``, in a band ``|psi0| <= band h``. The
sign is smoothed, ``S = psi0 / sqrt(psi0^2 + |grad psi0|^2 h^2)`` (Peng et
al. 1999, the scale-free form of Sussman's ``psi0/sqrt(psi0^2 + h^2)``).

Plain SSO moves the interface: at the nodes next to it the upwind stencil
reaches across it. Two subcell fixes are implemented (``subcell=``):

* ``"rs"``, Russo & Smereka (2000): at the nodes with a sign change to a
  neighbour, relax towards the distance estimated once from psi0,
  ``psi_tau = -(sgn(psi0)|psi| - D)/h``, ``D = h psi0 / Delta psi0``.
* ``True`` (default), the second-order version of that idea (du Chene, Min &
  Gibou 2008): the interface crossing on each grid edge is located once from
  psi0 by quadratic interpolation, and the one-sided differences of those
  nodes use it as a Dirichlet point (``psi = 0`` at the fraction ``s h``),
  with a local step ``dtau = cfl s h``.

Measured (``docs/levelset.md``, psi0 a distorted distance with the exact
zero set of a circle or an ellipse, ``0.4 <= |grad psi0| <= 1.6``): one call
moves the marching-squares contour by at most 0.023 h at R/h = 6 and
0.0045 h at R/h = 48 (``"rs"``: 0.048 h and 0.009 h); the tests assert the
stated bound of **0.03 h**. ``|psi - d|`` in ``|d| < 4h`` is third order for
the default (2.4e-5 at h = 0.0125), second order for ``"rs"``.

Repeated calls, however, move the contour *systematically*, by about
``2e-3 h^2 / R`` per call on a circle of radius R (inward for the default,
outward for ``"rs"``; third order per call, but a run makes O(1/h^2) calls).
With ``preserve_area=True`` (default) a constant is added to the result so
that its sub-cell area equals the input's: a constant keeps
``|grad psi| = 1`` and the shape, and removes that mean drift (measured
below 1e-9 h per call).
"""

from __future__ import annotations

import logging
import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..schema import default
from .advect import _M, _eno2_differences, _godunov, _hamiltonian
from .contour import zero_contours
from .distance import polygon_signed_distance
from .geometry import area_subcell, perimeter_delta
from .grid import Grid, spacing

__all__ = ["reinitialize", "interface_displacement", "restore_area"]

_log = logging.getLogger(__name__)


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
    _godunov(psi, S, h, g, False)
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
def _iterate(psi0, h, band, iterations, cfl, subcell):  # pragma: no cover - compiled
    S, D, iface, active = _setup(psi0, h, band)
    if not subcell:  # plain Sussman-Smereka-Osher: no interface nodes held by the Russo-Smereka term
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


def reinitialize(
    psi: NDArray[np.float64],
    h: float | Grid,
    band: float = default("method.fd.reinit_band"),
    iterations: int | None = None,
    subcell: bool | str = True,
    *,
    cfl: float = 0.5,
    preserve_area: bool = True,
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
        Pseudo-time steps; default ``ceil(band / cfl) + 2``, enough for the
        distance to travel across the band.
    subcell : {True, "second-order", "rs", False}
        The interface treatment. ``True`` / ``"second-order"``: the interface
        as a Dirichlet condition at its sub-cell position (du Chene, Min &
        Gibou 2008); ``"rs"``: Russo & Smereka (2000); ``False``: plain SSO,
        whose zero contour drifts by a fraction of h per call (for comparison).
    cfl : float
        ``dtau = cfl h``; at most 0.5 for Heun + ENO2.
    preserve_area : bool
        Remove the mean normal drift of the contour that repeated calls
        accumulate (O(h^2) per call, see the module docstring) by adding the
        constant that restores the sub-cell area of the input. A constant
        keeps ``|grad psi| = 1``; the shape is untouched.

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
    args = (psi, h, float(band), int(iterations), float(cfl))
    if subcell is True or subcell == "second-order":
        out = _iterate_dmg(*args)
    elif subcell == "rs":
        out = _iterate(*args, True)
    elif subcell is False:
        out = _iterate(*args, False)
    else:
        raise ValueError(f"subcell must be True, 'second-order', 'rs' or False, got {subcell!r}")
    if preserve_area:
        out, _ = restore_area(psi, out, h)
    return out


def restore_area(psi_in: NDArray[np.float64], psi: NDArray[np.float64], h: float
                 ) -> tuple[NDArray[np.float64], float]:
    """``psi + c`` with the sub-cell area of ``psi_in`` (two Newton steps on c, dA/dc = -perimeter), and c."""
    target = area_subcell(psi_in, h)
    total = 0.0
    if target <= 0.0 or not np.any(psi_in > 0.0):
        return psi, total
    for _ in range(2):
        per = perimeter_delta(psi, h)
        if per <= 0.0:
            break
        shift = (area_subcell(psi, h) - target) / per
        psi = psi + shift
        total += shift
        _log.debug("reinitialize: area-preserving shift %.3e (%.2e h)", shift, shift / h)
    return psi, total


def interface_displacement(psi_before: NDArray[np.float64], psi_after: NDArray[np.float64], grid: Grid) -> float:
    """Largest distance the zero contour moved between two level sets.

    The maximum over the vertices of the zero contour of ``psi_after`` of the
    exact distance to the zero-contour polygons of ``psi_before`` (both by
    marching squares, so their common interpolation error cancels). Use it to
    monitor a reinitialisation.
    """
    old = zero_contours(psi_before, grid)
    new = zero_contours(psi_after, grid)
    if not old or not new:
        raise ValueError("interface_displacement: a level set has no zero contour")
    return float(max(np.abs(polygon_signed_distance(p, old)).max() for p in new))


# --- second-order subcell scheme (du Chene, Min & Gibou 2008) ---------------------------------------------------


@njit(cache=True)
def _minmod(a, b):
    if a * b <= 0.0:
        return 0.0
    return a if abs(a) < abs(b) else b


@njit(cache=True)
def _crossing(pa, pb, ca, cb):  # pragma: no cover - compiled
    """Fraction s in (0, 1) from node a to node b where psi0 vanishes (quadratic, minmod curvature)."""
    lin = pa / (pa - pb)
    c2 = 0.5 * _minmod(ca, cb)
    d = pb - pa
    if abs(c2) <= 1e-10 * abs(d):
        return lin
    # c2 s^2 + (d - c2) s + pa = 0, roots in a cancellation-free form
    b = d - c2
    disc = b * b - 4.0 * c2 * pa
    if disc < 0.0:
        return lin
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
    best = lin
    err = 2.0
    for r in (q / c2, pa / q if q != 0.0 else -1.0):
        if 0.0 <= r <= 1.0 and abs(r - lin) < err:
            best = r
            err = abs(r - lin)
    return best


@njit(cache=True)
def _setup_dmg(psi0, h, band):  # pragma: no cover - compiled
    """Smoothed sign, interface fractions to the 4 neighbours (0 = none), zero nodes, band mask."""
    nx, ny = psi0.shape
    S = np.zeros((nx, ny))
    frac = np.zeros((4, nx, ny))  # x+, x-, y+, y-
    zero = np.zeros((nx, ny), dtype=np.bool_)
    active = np.zeros((nx, ny), dtype=np.bool_)
    for i in range(nx):
        im = max(i - 1, 0)
        ip = min(i + 1, nx - 1)
        ip2 = min(i + 2, nx - 1)
        for j in range(ny):
            jm = max(j - 1, 0)
            jp = min(j + 1, ny - 1)
            jp2 = min(j + 2, ny - 1)
            p = psi0[i, j]
            active[i, j] = abs(p) <= band * h
            zero[i, j] = p == 0.0
            gx = 0.5 * (psi0[ip, j] - psi0[im, j]) / h
            gy = 0.5 * (psi0[i, jp] - psi0[i, jm]) / h
            S[i, j] = p / math.sqrt(p * p + (gx * gx + gy * gy) * h * h + 1e-300)
            cxx = psi0[ip, j] - 2.0 * p + psi0[im, j]
            if ip != i and p * psi0[ip, j] < 0.0:
                s = _crossing(p, psi0[ip, j], cxx, psi0[ip2, j] - 2.0 * psi0[ip, j] + p)
                frac[0, i, j] = max(s, 1e-12)
                frac[1, ip, j] = max(1.0 - s, 1e-12)
            cyy = psi0[i, jp] - 2.0 * p + psi0[i, jm]
            if jp != j and p * psi0[i, jp] < 0.0:
                s = _crossing(p, psi0[i, jp], cyy, psi0[i, jp2] - 2.0 * psi0[i, jp] + p)
                frac[2, i, j] = max(s, 1e-12)
                frac[3, i, jp] = max(1.0 - s, 1e-12)
    return S, frac, zero, active


@njit(cache=True)
def _node_kinds(frac, zero, active):  # pragma: no cover - compiled
    """Per node what :func:`_rhs_dmg` does: 0 nothing (outside the band, or psi0 = 0 there), 1 the plain
    Godunov update, 2 the update with the interface as a Dirichlet point on some side."""
    nx, ny = zero.shape
    kind = np.zeros((nx, ny), np.uint8)
    for i in range(nx):
        for j in range(ny):
            if active[i, j] and not zero[i, j]:
                adjacent = frac[0, i, j] > 0.0 or frac[1, i, j] > 0.0 or frac[2, i, j] > 0.0 or frac[3, i, j] > 0.0
                kind[i, j] = 2 if adjacent else 1
    return kind


@njit(cache=True, error_model="numpy")
def _rhs_dmg(psi, S, frac, kind, h, out):  # pragma: no cover - compiled
    """The right-hand side at every node (``kind`` from :func:`_node_kinds`); ``error_model="numpy"``: its
    divisors (``h`` and ``s h``, the fractions at least 1e-12) are never 0, and without numba's division
    checks the loop compiles tighter (the same values)."""
    nx, ny = psi.shape
    for i in range(nx):
        im = max(i - 1, 0)
        ip = min(i + 1, nx - 1)
        im2 = max(i - 2, 0)
        ip2 = min(i + 2, nx - 1)
        for j in range(ny):
            kd = kind[i, j]
            if kd == 0:
                out[i, j] = 0.0
                continue
            jm = max(j - 1, 0)
            jp = min(j + 1, ny - 1)
            jm2 = max(j - 2, 0)
            jp2 = min(j + 2, ny - 1)
            if kd == 1:  # no interface next to the node: the ENO2 one-sided differences
                a, b, cc, d = _eno2_differences(psi, i, j, im, ip, im2, ip2, jm, jp, jm2, jp2, h)
                s = S[i, j]
                out[i, j] = s * (1.0 - _hamiltonian(a, b, cc, d, s))
                continue
            p = psi[i, j]
            c = psi[ip, j] - 2.0 * p + psi[im, j]
            cm = p - 2.0 * psi[im, j] + psi[im2, j]
            cp = psi[ip2, j] - 2.0 * psi[ip, j] + p
            fxp, fxm, fyp, fym = frac[0, i, j], frac[1, i, j], frac[2, i, j], frac[3, i, j]
            if fxm > 0.0:  # interface between i-1 and i: psi = 0 there (Dirichlet)
                a = p / (fxm * h) + 0.5 * fxm * _minmod(c, cm) / h
            else:
                a = (p - psi[im, j] + 0.5 * _M(cm, c)) / h
            if fxp > 0.0:
                b = -p / (fxp * h) - 0.5 * fxp * _minmod(c, cp) / h
            else:
                b = (psi[ip, j] - p - 0.5 * _M(c, cp)) / h
            c = psi[i, jp] - 2.0 * p + psi[i, jm]
            cm = p - 2.0 * psi[i, jm] + psi[i, jm2]
            cp = psi[i, jp2] - 2.0 * psi[i, jp] + p
            if fym > 0.0:
                cc = p / (fym * h) + 0.5 * fym * _minmod(c, cm) / h
            else:
                cc = (p - psi[i, jm] + 0.5 * _M(cm, c)) / h
            if fyp > 0.0:
                d = -p / (fyp * h) - 0.5 * fyp * _minmod(c, cp) / h
            else:
                d = (psi[i, jp] - p - 0.5 * _M(c, cp)) / h
            # the interface is resolved by the fractions: the exact sign
            s = 1.0 if p > 0.0 else -1.0
            out[i, j] = s * (1.0 - _hamiltonian(a, b, cc, d, s))


@njit(cache=True, error_model="numpy")
def _iterate_dmg(psi0, h, band, iterations, cfl):  # pragma: no cover - compiled
    S, frac, zero, active = _setup_dmg(psi0, h, band)
    kind = _node_kinds(frac, zero, active)
    nx, ny = psi0.shape
    # local pseudo-time step: a node at fraction s from the interface needs dtau <= cfl s h
    dtau = np.empty((nx, ny))
    for i in range(nx):
        for j in range(ny):
            m = 1.0
            for k in range(4):
                if frac[k, i, j] > 0.0 and frac[k, i, j] < m:
                    m = frac[k, i, j]
            dtau[i, j] = cfl * h * m
    psi = psi0.copy()
    star = np.empty_like(psi)
    l0 = np.empty_like(psi)
    l1 = np.empty_like(psi)
    for _ in range(iterations):
        _rhs_dmg(psi, S, frac, kind, h, l0)
        # Heun's two stages as loops into kept arrays (the operations of psi + dtau l0 and
        # psi += 0.5 dtau (l0 + l1), without their temporaries)
        for i in range(nx):
            for j in range(ny):
                star[i, j] = psi[i, j] + dtau[i, j] * l0[i, j]
        _rhs_dmg(star, S, frac, kind, h, l1)
        for i in range(nx):
            for j in range(ny):
                psi[i, j] += 0.5 * dtau[i, j] * (l0[i, j] + l1[i, j])
    return psi
