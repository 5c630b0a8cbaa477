r"""The crawling-cell model of the paper, in one place.

Every solver (finite differences, finite elements, traveling domain) imports
its physics from here, so that the normal speed and the parameters cannot
drift apart between methods.

Scaled model (:math:`C_1/\xi = 1`)::

    b_t = f * Laplacian(b^2/2) - gamma b    in Omega(t),   b = b0 on dOmega(t)
    psi_t + V_n |grad psi| = 0
    V_n = (beta/s0^2 - Vd/2) + (beta/s0^2 + Vd/2) cos(phi) - C2 kappa - |grad b|

with ``2 s0`` the perimeter, ``phi`` the angle of the outward normal with
``e1``, ``kappa = div n`` (positive on a convex boundary), and ``f = 1`` for
the form of (2.3) (``flux_form = "half"``) or ``f = 2`` for the form printed
in (4.1), ``Laplacian(b^2)`` (``flux_form = "full"``). The flux form changes
only the PDE for ``b``; the flux term of ``V_n`` is ``|grad b|`` in both,
as (2.5) derives it from ``v = -grad b``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .schema import FLUX_FORMS, TERMS, default, derived_Vd

__all__ = [
    "TERMS",
    "FLUX_FORMS",
    "ModelParams",
    "normal_speed",
    "traveling_domain_problem",
    "protrusion_coefficients",
    "area_rate",
    "mass_rate",
]


@dataclass(frozen=True)
class ModelParams:
    """Parameters of the scaled model (defaults: the ``[model]`` keys of :data:`fem_cell.schema.SCHEMA`,
    the paper's section 3).

    Attributes
    ----------
    b0 : float
        Actin density on the boundary and initially (paper: 20).
    beta : float
        Protrusion strength; the front speed is ``2 beta / s0^2`` (paper: 5).
    Vd : float
        Retraction speed at the rear; default (``None``) ``2 beta / pi^2``, following ``beta``
        (:func:`fem_cell.schema.derived_Vd`).
    C2 : float
        Curvature coefficient (paper: 1).
    gamma : float
        Depolymerisation rate (paper: 1).
    terms : tuple of str
        Terms of V_n that are on, a subset of :data:`TERMS`. Without
        ``"flux"`` the density ``b`` does not influence the motion and is
        not solved at all.
    flux_form : str
        ``"half"`` for ``Laplacian(b^2/2)`` (2.3), ``"full"`` for
        ``Laplacian(b^2)`` as printed in (4.1).
    """

    b0: float = default("model.b0")
    beta: float = default("model.beta")
    Vd: float = None  # type: ignore[assignment]  # derived from beta in __post_init__
    C2: float = default("model.C2")
    gamma: float = default("model.gamma")
    terms: tuple[str, ...] = tuple(default("model.terms"))
    flux_form: str = default("model.flux_form")

    def __post_init__(self) -> None:
        if self.Vd is None:
            object.__setattr__(self, "Vd", derived_Vd(self.beta))
        bad = [t for t in self.terms if t not in TERMS]
        if bad:
            raise ValueError(f"unknown V_n term(s) {bad}; allowed: {list(TERMS)}")
        if self.flux_form not in FLUX_FORMS:
            raise ValueError(f"flux_form must be one of {list(FLUX_FORMS)}, got {self.flux_form!r}")

    @classmethod
    def paper(cls, **changes) -> "ModelParams":
        """The paper's parameters with some changed (``Vd`` follows ``beta`` unless given)."""
        return cls(**changes)

    def with_(self, **changes) -> "ModelParams":
        """A copy with some fields changed."""
        return replace(self, **changes)

    @property
    def diffusion_factor(self) -> float:
        """f in ``b_t = f Laplacian(b^2/2) - gamma b``: 1 ("half") or 2 ("full")."""
        return FLUX_FORMS[self.flux_form]

    @property
    def solves_b(self) -> bool:
        """Whether b enters V_n (and so must be solved)."""
        return "flux" in self.terms


def traveling_domain_problem(terms: Sequence[str], C2: float) -> str | None:
    """Why the traveling domain (4.3) cannot be solved with these terms and ``C2``; ``None`` if it can.

    Its shape is the ODE ``kappa = dphi/ds`` (the curvature term with
    ``C2 > 0``) driven by the protrusion term. The one place of this check:
    scene validation and the traveling solvers both ask it.

    Parameters
    ----------
    terms : sequence of str
        ``model.terms``.
    C2 : float
        ``model.C2``.

    Returns
    -------
    str or None
        One line naming the key, what is wrong and what is allowed.
    """
    allowed = "allowed: a list with 'curvature' and 'protrusion'"
    if "curvature" not in terms:
        return (f"model.terms = {list(terms)}: the traveling domain needs 'curvature' (its shape is the ODE "
                f"kappa = dphi/ds); {allowed}")
    if "protrusion" not in terms:
        return f"model.terms = {list(terms)}: the traveling domain needs 'protrusion'; {allowed}"
    if not C2 > 0:
        return (f"model.C2 = {C2!r}: the traveling domain needs C2 > 0 (its shape is the ODE kappa = dphi/ds); "
                "allowed: a number > 0")
    return None


def protrusion_coefficients(params: ModelParams, perimeter: float) -> tuple[float, float]:
    """Return ``(A, B)`` of the protrusion rate ``V_p = A + B cos(phi)``.

    ``A = beta/s0^2 - Vd/2`` and ``B = beta/s0^2 + Vd/2`` with ``s0 = P/2``;
    both are zero when the ``"protrusion"`` term is off.
    """
    if "protrusion" not in params.terms:
        return 0.0, 0.0
    s0 = 0.5 * perimeter
    a = params.beta / s0**2
    return a - 0.5 * params.Vd, a + 0.5 * params.Vd


def normal_speed(
    params: ModelParams,
    phi: ArrayLike,
    kappa: ArrayLike,
    perimeter: float,
    grad_b: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Normal speed V_n of (2.6) at boundary (or grid) points.

    Parameters
    ----------
    params : ModelParams
        Model parameters; ``params.terms`` selects the terms.
    phi : array_like
        Angle of the outward normal with ``e1``, radians.
    kappa : array_like
        Curvature ``div n`` (positive where the boundary is convex).
    perimeter : float
        Perimeter ``P = 2 s0`` of the whole cell boundary.
    grad_b : array_like, optional
        Boundary flux ``|grad b|``; required when the ``"flux"`` term is on.

    Returns
    -------
    numpy.ndarray
        ``V_n``, positive outward, broadcast over the inputs.
    """
    phi = np.asarray(phi, dtype=float)
    kappa = np.asarray(kappa, dtype=float)
    if perimeter <= 0.0 or not math.isfinite(perimeter):
        raise ValueError(f"perimeter must be positive and finite, got {perimeter}")
    a, b = protrusion_coefficients(params, perimeter)
    v = a + b * np.cos(phi)
    if "curvature" in params.terms:
        v = v - params.C2 * kappa
    if "flux" in params.terms:
        if grad_b is None:
            raise ValueError("grad_b is required when the 'flux' term of V_n is on")
        v = v - np.asarray(grad_b, dtype=float)
    return np.broadcast_to(v, np.broadcast_shapes(phi.shape, kappa.shape)).astype(float)


def area_rate(params: ModelParams, perimeter: float, flux_integral: float = 0.0) -> float:
    """Exact dA/dt of a closed, simple boundary moving with (2.6).

    ``dA/dt = integral of V_n ds = A P - 2 pi C2 - integral |grad b| ds``:
    ``cos(phi)`` integrates to zero over a closed curve and ``kappa`` to
    ``2 pi``. Used as a run-time balance check.

    Parameters
    ----------
    perimeter : float
        ``P``.
    flux_integral : float
        ``integral of |grad b| ds`` over the boundary (0 without the flux term).
    """
    a, _ = protrusion_coefficients(params, perimeter)
    rate = a * perimeter
    if "curvature" in params.terms:
        rate -= 2.0 * math.pi * params.C2
    if "flux" in params.terms:
        rate -= flux_integral
    return rate


def mass_rate(params: ModelParams, flux_integral: float, darea_dt: float, mass: float) -> float:
    """Exact d/dt of ``M = integral of b`` over the moving cell.

    Reynolds' transport theorem with ``b = b0`` on the boundary: the
    diffusive flux into the cell is ``f b (grad b . n) = f b0 |grad b|``
    (``b <= b0`` inside, so ``grad b`` points outward) and the moving
    boundary sweeps in ``b0 integral V_n ds = b0 dA/dt``::

        dM/dt = f b0 integral |grad b| ds + b0 dA/dt - gamma M

    With ``f = 1`` this is the identity of the issue,
    ``b0 (integral |grad b| ds + dA/dt) - gamma M``.
    """
    return params.diffusion_factor * params.b0 * flux_integral + params.b0 * darea_dt - params.gamma * mass
