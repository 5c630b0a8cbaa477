r"""Explicit level-set transport: the paper's ENO scheme and the normal-motion form.

Two equations, both second order in space and time (Heun, the velocity frozen
over the step):

* ``psi_t + U . grad psi = 0`` (:func:`advect_eno2`), the paper's
  section 3 scheme: ``L psi = -U1 (psi_{i+1/2,j} - psi_{i-1/2,j})/h - U2 (...)/h``
  with the face values (3.2)-(3.3) upwinded by the face velocity
  ``(u_{i+1,j} + u_{i,j})/2`` and the ENO choice ``M(a, b)`` (the argument of
  smaller modulus).
* ``psi_t + V |grad psi| = 0`` (:func:`advect_normal`): Godunov's Hamiltonian
  on one-sided differences ``D^{-/+} psi``, either the second-order ENO ones
  ``(+/-)(psi_{i(+1)} - psi_{i(-1)})/h (+/-) (h/2) M(D^2 psi_{i-1(i)}, D^2 psi_{i(+1)})``
  (``scheme="eno2"``, the paper's order) or the fifth-order WENO ones of Jiang & Peng (2000)
  (``scheme="weno5"``: three third-order stencils weighted by their smoothness, Osher & Fedkiw
  2003, sec. 3.4; the FE default, whose transport error is then below its other errors).

Grid edge: constant extrapolation, i.e. ghost nodes that copy the edge node
(``psi_{-1} = psi_0``), so no information enters from outside the grid.
Kernels are compiled with numba (costs per call: ``benchmarks/bench_levelset.py``, ``docs/levelset.md``); the
Godunov kernels with numba's ``error_model="numpy"``: their divisors (``h``, the WENO weights' positive sums)
are never 0, and without the division-by-zero checks the loops compile tighter (the same values).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ..schema import default

__all__ = ["eno2_rhs", "advect_eno2", "normal_rhs", "advect_normal", "godunov_norm", "cfl_dt", "SCHEMES"]

#: The one-sided differences of the normal-motion Hamiltonian (``scheme`` of :func:`godunov_norm`).
SCHEMES = ("eno2", "weno5")


@njit(cache=True)
def _M(a, b):  # (3.2): the argument of smaller modulus
    return a if abs(a) < abs(b) else b


@njit(cache=True)
def _face_x(psi, u1, i, j, nx):  # pragma: no cover - compiled
    """psi at the x-face i+1/2 (i from -1), upwinded by the face velocity, constant-extrapolation ghosts."""
    a = max(i - 1, 0)
    b = min(max(i, 0), nx - 1)
    c = min(i + 1, nx - 1)
    d = min(i + 2, nx - 1)
    if 0.5 * (u1[c, j] + u1[b, j]) >= 0.0:
        return psi[b, j] + 0.5 * _M(psi[c, j] - psi[b, j], psi[b, j] - psi[a, j])
    return psi[c, j] - 0.5 * _M(psi[d, j] - psi[c, j], psi[c, j] - psi[b, j])


@njit(cache=True)
def _eno2_rhs(psi, u1, u2, h, out):  # pragma: no cover - compiled
    """L psi of (3.2)-(3.3); each face value is computed once (x faces kept per row, y faces per node)."""
    nx, ny = psi.shape
    ih = 1.0 / h
    fm = np.empty(ny)  # x-face i-1/2 of the current row
    for j in range(ny):
        fm[j] = _face_x(psi, u1, -1, j, nx)
    for i in range(nx):
        im = max(i - 1, 0)
        ip = min(i + 1, nx - 1)
        ip2 = min(i + 2, nx - 1)
        # y-face -1/2 next to the ghost node: psi_{-1} = psi_0, so both upwind choices give psi_0
        gm = psi[i, 0]
        for j in range(ny):
            p = psi[i, j]
            if 0.5 * (u1[ip, j] + u1[i, j]) >= 0.0:
                fp = p + 0.5 * _M(psi[ip, j] - p, p - psi[im, j])
            else:
                q = psi[ip, j]
                fp = q - 0.5 * _M(psi[ip2, j] - q, q - p)
            jm = max(j - 1, 0)
            jp = min(j + 1, ny - 1)
            jp2 = min(j + 2, ny - 1)
            if 0.5 * (u2[i, jp] + u2[i, j]) >= 0.0:
                gp = p + 0.5 * _M(psi[i, jp] - p, p - psi[i, jm])
            else:
                q = psi[i, jp]
                gp = q - 0.5 * _M(psi[i, jp2] - q, q - p)
            out[i, j] = -(u1[i, j] * (fp - fm[j]) + u2[i, j] * (gp - gm)) * ih
            fm[j] = fp
            gm = gp


@njit(cache=True)
def _hamiltonian(a, b, c, d, s):  # pragma: no cover - compiled
    """Godunov's |grad psi| from the one-sided x (a = D-, b = D+) and y (c, d) differences, upwinded by sign(s)."""
    if s >= 0.0:
        gx = max(max(a, 0.0) ** 2, min(b, 0.0) ** 2)
        gy = max(max(c, 0.0) ** 2, min(d, 0.0) ** 2)
    else:
        gx = max(min(a, 0.0) ** 2, max(b, 0.0) ** 2)
        gy = max(min(c, 0.0) ** 2, max(d, 0.0) ** 2)
    return math.sqrt(gx + gy)


@njit(cache=True)
def _eno2_differences(psi, i, j, im, ip, im2, ip2, jm, jp, jm2, jp2, h):  # pragma: no cover - compiled
    """The ENO2 one-sided differences at node ``(i, j)``: backward and forward in x, backward and forward
    in y (``im, ip, im2, ip2, jm, ...``: the neighbours' indices, clamped at the edge)."""
    p = psi[i, j]
    # second differences at i-1, i, i+1 (times h^2)
    c = psi[ip, j] - 2.0 * p + psi[im, j]
    cm = p - 2.0 * psi[im, j] + psi[im2, j]
    cp = psi[ip2, j] - 2.0 * psi[ip, j] + p
    a = (p - psi[im, j] + 0.5 * _M(cm, c)) / h
    b = (psi[ip, j] - p - 0.5 * _M(c, cp)) / h
    c = psi[i, jp] - 2.0 * p + psi[i, jm]
    cm = p - 2.0 * psi[i, jm] + psi[i, jm2]
    cp = psi[i, jp2] - 2.0 * psi[i, jp] + p
    cc = (p - psi[i, jm] + 0.5 * _M(cm, c)) / h
    d = (psi[i, jp] - p - 0.5 * _M(c, cp)) / h
    return a, b, cc, d


@njit(cache=True, error_model="numpy")
def _godunov(psi, s, h, out, moving):  # pragma: no cover - compiled
    """out = Godunov |grad psi| upwinded for motion with the sign of s (ENO2 one-sided differences);
    ``moving``: 0 where ``s == 0`` (for the rate ``-s |grad psi|``, which is 0 there anyway)."""
    nx, ny = psi.shape
    for i in range(nx):
        im = max(i - 1, 0)
        ip = min(i + 1, nx - 1)
        im2 = max(i - 2, 0)
        ip2 = min(i + 2, nx - 1)
        for j in range(ny):
            if moving and s[i, j] == 0.0:
                out[i, j] = 0.0
                continue
            jm = max(j - 1, 0)
            jp = min(j + 1, ny - 1)
            jm2 = max(j - 2, 0)
            jp2 = min(j + 2, ny - 1)
            a, b, cc, d = _eno2_differences(psi, i, j, im, ip, im2, ip2, jm, jp, jm2, jp2, h)
            out[i, j] = _hamiltonian(a, b, cc, d, s[i, j])


@njit(cache=True)
def _weno5(v1, v2, v3, v4, v5):  # pragma: no cover - compiled
    """WENO5 value of a one-sided derivative from five consecutive differences (upwind first)."""
    s1 = 13.0 / 12.0 * (v1 - 2.0 * v2 + v3) ** 2 + 0.25 * (v1 - 4.0 * v2 + 3.0 * v3) ** 2
    s2 = 13.0 / 12.0 * (v2 - 2.0 * v3 + v4) ** 2 + 0.25 * (v2 - v4) ** 2
    s3 = 13.0 / 12.0 * (v3 - 2.0 * v4 + v5) ** 2 + 0.25 * (3.0 * v3 - 4.0 * v4 + v5) ** 2
    # Osher & Fedkiw's scaled epsilon: the weights stay ideal where psi is smooth at any scale
    eps = 1e-6 * max(v1 * v1, v2 * v2, v3 * v3, v4 * v4, v5 * v5) + 1e-99
    a1 = 0.1 / (s1 + eps) ** 2
    a2 = 0.6 / (s2 + eps) ** 2
    a3 = 0.3 / (s3 + eps) ** 2
    return (a1 * (2.0 * v1 - 7.0 * v2 + 11.0 * v3) + a2 * (-v2 + 5.0 * v3 + 2.0 * v4)
            + a3 * (2.0 * v3 + 5.0 * v4 - v5)) / (6.0 * (a1 + a2 + a3))


@njit(cache=True, error_model="numpy")
def _godunov_weno5(psi, s, h, out, moving):  # pragma: no cover - compiled
    """out = Godunov |grad psi| upwinded for motion with the sign of s (WENO5 one-sided differences);
    ``moving`` as in :func:`_godunov`."""
    nx, ny = psi.shape
    for i in range(nx):
        i0, i1, i2 = max(i - 3, 0), max(i - 2, 0), max(i - 1, 0)
        i4, i5, i6 = min(i + 1, nx - 1), min(i + 2, nx - 1), min(i + 3, nx - 1)
        for j in range(ny):
            if moving and s[i, j] == 0.0:
                out[i, j] = 0.0
                continue
            j0, j1, j2 = max(j - 3, 0), max(j - 2, 0), max(j - 1, 0)
            j4, j5, j6 = min(j + 1, ny - 1), min(j + 2, ny - 1), min(j + 3, ny - 1)
            p = psi[i, j]
            # the six differences psi_{k+1} - psi_k around i (x) and j (y), k = i-3 .. i+2
            x0, x1, x2 = psi[i1, j] - psi[i0, j], psi[i2, j] - psi[i1, j], p - psi[i2, j]
            x3, x4, x5 = psi[i4, j] - p, psi[i5, j] - psi[i4, j], psi[i6, j] - psi[i5, j]
            y0, y1, y2 = psi[i, j1] - psi[i, j0], psi[i, j2] - psi[i, j1], p - psi[i, j2]
            y3, y4, y5 = psi[i, j4] - p, psi[i, j5] - psi[i, j4], psi[i, j6] - psi[i, j5]
            a = _weno5(x0, x1, x2, x3, x4) / h
            b = _weno5(x5, x4, x3, x2, x1) / h
            cc = _weno5(y0, y1, y2, y3, y4) / h
            d = _weno5(y5, y4, y3, y2, y1) / h
            out[i, j] = _hamiltonian(a, b, cc, d, s[i, j])


def _kernel(scheme: str):
    if scheme == "eno2":
        return _godunov
    if scheme == "weno5":
        return _godunov_weno5
    raise ValueError(f"scheme must be one of {SCHEMES}, got {scheme!r}")


def _as_field(a, shape, name):
    a = np.asarray(a, dtype=float)
    if a.ndim == 0:
        return np.full(shape, float(a))
    if a.shape != shape:
        raise ValueError(f"{name} has shape {a.shape}, expected {shape} (the shape of psi) or a scalar")
    return np.ascontiguousarray(a)


def _check_psi(psi):
    psi = np.ascontiguousarray(psi, dtype=float)
    if psi.ndim != 2 or min(psi.shape) < 3:
        raise ValueError(f"psi must be a 2D (nx, ny) array with nx, ny >= 3, got shape {psi.shape}")
    return psi


def eno2_rhs(psi: NDArray[np.float64], U1, U2, h: float) -> NDArray[np.float64]:
    """``L psi = -U . grad psi`` with the paper's ENO face values (3.2)-(3.3).

    Parameters
    ----------
    psi : (nx, ny) array
        Level set on the grid nodes.
    U1, U2 : (nx, ny) arrays or floats
        Velocity components at the nodes.
    h : float
        Grid spacing.
    """
    psi = _check_psi(psi)
    u1 = _as_field(U1, psi.shape, "U1")
    u2 = _as_field(U2, psi.shape, "U2")
    out = np.empty_like(psi)
    _eno2_rhs(psi, u1, u2, float(h), out)
    return out


def advect_eno2(psi: NDArray[np.float64], U1, U2, h: float, dt: float) -> NDArray[np.float64]:
    """One Heun step of ``psi_t + U . grad psi = 0`` (the paper's scheme), ``U`` frozen.

    Returns ``psi^{n+1} = psi^n + dt/2 (L psi^n + L psi^*)``, ``psi^* = psi^n + dt L psi^n``.
    Stable for ``dt <= cfl_dt(h, max(|U1|, |U2|))`` (CFL 0.5).
    """
    psi = _check_psi(psi)
    u1 = _as_field(U1, psi.shape, "U1")
    u2 = _as_field(U2, psi.shape, "U2")
    h = float(h)
    l0 = np.empty_like(psi)
    _eno2_rhs(psi, u1, u2, h, l0)
    star = psi + dt * l0
    l1 = np.empty_like(psi)
    _eno2_rhs(star, u1, u2, h, l1)
    return psi + (0.5 * dt) * (l0 + l1)


def godunov_norm(psi: NDArray[np.float64], V, h: float, scheme: str = default("method.fe.transport"), *,
                 moving: bool = False) -> NDArray[np.float64]:
    """Godunov ``|grad psi|`` upwinded for motion with speed sign ``sign(V)``.

    ``scheme`` (:data:`SCHEMES`): the one-sided differences, ENO2 (second order) or WENO5 (fifth
    order where psi is smooth). ``moving``: only where ``V != 0``, 0 elsewhere (what the rate
    ``-V |grad psi|`` needs: the same rate, bitwise, without the work where the speed is 0, e.g.
    beyond the band the extension fills).
    """
    kernel = _kernel(scheme)
    psi = _check_psi(psi)
    v = _as_field(V, psi.shape, "V")
    out = np.empty_like(psi)
    kernel(psi, v, float(h), out, bool(moving))
    return out


def normal_rhs(psi: NDArray[np.float64], V, h: float, scheme: str = default("method.fe.transport")
               ) -> NDArray[np.float64]:
    """``-V |grad psi|`` with Godunov upwinding (the right-hand side of :func:`advect_normal`)."""
    return -_as_field(V, np.shape(psi), "V") * godunov_norm(psi, V, h, scheme, moving=True)


def advect_normal(psi: NDArray[np.float64], V, h: float, dt: float, scheme: str = default("method.fe.transport")
                  ) -> NDArray[np.float64]:
    """One Heun step of ``psi_t + V |grad psi| = 0`` (motion with normal speed ``V``, outward positive).

    ``V`` (nodes, or a scalar) is frozen over the step; ``scheme`` as in :func:`godunov_norm`. Stable
    for ``dt <= cfl_dt(h, max|V|)``.
    """
    kernel = _kernel(scheme)
    psi = _check_psi(psi)
    v = _as_field(V, psi.shape, "V")
    h = float(h)
    g = np.empty_like(psi)
    kernel(psi, v, h, g, True)
    l0 = -v * g
    star = psi + dt * l0
    kernel(star, v, h, g, True)
    return psi + (0.5 * dt) * (l0 - v * g)


def cfl_dt(h: float, umax: float, cfl: float = 0.5) -> float:
    """Largest stable explicit step ``cfl * h / umax``.

    Parameters
    ----------
    h : float
        Grid spacing.
    umax : float
        ``max(max|U1|, max|U2|)`` for :func:`advect_eno2` (the paper's ``U_m``),
        ``max|V|`` for :func:`advect_normal`.
    cfl : float
        Courant number in ``(0, 1]``; 0.5 keeps the sum of the two directional
        Courant numbers of Heun + ENO2 at most 1.

    Returns
    -------
    float
        The time step; ``inf`` when ``umax == 0``.
    """
    if not h > 0.0:
        raise ValueError(f"h must be positive, got {h!r}")
    if not 0.0 < cfl <= 1.0:
        raise ValueError(f"cfl must be in (0, 1], got {cfl!r}")
    if not umax >= 0.0 or not math.isfinite(umax):
        raise ValueError(f"umax must be finite and >= 0, got {umax!r}")
    return math.inf if umax == 0.0 else cfl * h / umax
