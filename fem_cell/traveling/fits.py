r"""Smooth fits of the boundary flux ``|grad b|(phi)`` on ``[0, pi]``: the next ``g`` of the map T.

* :func:`polyfit_shift` -- the paper's degree-12 least-squares polynomial
  ``p(phi)`` shifted down by (4.4): ``g = p - (adjust - 1)/10 * M``, ``M`` the
  minimum of the raw values (``numpy.polynomial.Polynomial.fit``: the same
  least-squares fit as Matlab's ``polyfit``, in a scaled, well-conditioned basis).
* :func:`cosine_fit` -- a weighted least-squares cosine series
  ``g = sum_j a_j cos(j phi)``: even about ``phi = 0`` and ``phi = pi``, as the
  flux of a domain symmetric about the x-axis is, so its extension to all
  angles is smooth (a polynomial on ``[0, pi]`` has kinks at the ends of the
  even extension the shooting may step into).
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..schema import default
from .settings import PAPER_FIT_DEGREE

__all__ = ["CosineSeries", "cosine_fit", "polyfit_shift"]


class CosineSeries:
    """``g(phi) = sum_j a[j] cos(j phi)``, vectorised."""

    def __init__(self, coefficients: ArrayLike):
        self.a = np.asarray(coefficients, dtype=float)

    def __call__(self, phi: ArrayLike) -> NDArray[np.float64]:
        return np.polynomial.chebyshev.chebval(np.cos(np.asarray(phi, dtype=float)), self.a)

    @property
    def cosine_coefficients(self) -> NDArray[np.float64]:
        """``a`` (the shape step evaluates a cosine series by recurrence, without the even extension)."""
        return self.a

    def __repr__(self) -> str:
        return f"CosineSeries({len(self.a)} modes, a0={self.a[0]:.6g})"


def _check(phi: ArrayLike, values: ArrayLike, weights: ArrayLike | None) -> tuple[NDArray, NDArray, NDArray]:
    phi = np.asarray(phi, dtype=float).ravel()
    values = np.asarray(values, dtype=float).ravel()
    if phi.shape != values.shape:
        raise ValueError(f"phi and values must have the same length, got {phi.size} and {values.size}")
    if np.any(phi < -1e-12) or np.any(phi > np.pi + 1e-12):
        raise ValueError("phi must lie in [0, pi] (fold the angles first)")
    if not np.all(np.isfinite(values)):
        raise ValueError("values must be finite")
    w = np.ones_like(phi) if weights is None else np.asarray(weights, dtype=float).ravel()
    if w.shape != phi.shape or np.any(w < 0):
        raise ValueError("weights must be non-negative, one per point")
    return phi, values, w


def cosine_fit(phi: ArrayLike, values: ArrayLike, weights: ArrayLike | None = None,
               modes: int = default("traveling.modes")) -> CosineSeries:
    """Weighted least-squares cosine series with ``modes`` terms (``cos(0 phi) .. cos((modes-1) phi)``).

    Parameters
    ----------
    phi : array_like
        Normal angles in ``[0, pi]``.
    values : array_like
        ``|grad b|`` there.
    weights : array_like, optional
        Quadrature weights (arc length per point); default equal.
    modes : int
        Number of cosine terms (>= 1).

    Notes
    -----
    ``cos(j phi) = T_j(cos phi)``: the fit is a Chebyshev fit in ``cos(phi)``.
    """
    if modes < 1:
        raise ValueError(f"modes must be >= 1, got {modes}")
    phi, values, w = _check(phi, values, weights)
    V = np.polynomial.chebyshev.chebvander(np.cos(phi), modes - 1)
    sw = np.sqrt(w)
    a, *_ = np.linalg.lstsq(V * sw[:, None], values * sw, rcond=None)
    return CosineSeries(a)


def polyfit_shift(phi: ArrayLike, values: ArrayLike, fit_degree: int = PAPER_FIT_DEGREE,
                  adjust: float = default("traveling.adjust")
                  ) -> tuple[Callable[[NDArray[np.float64]], NDArray[np.float64]], float]:
    """The paper's fit: degree-``fit_degree`` polynomial minus ``(adjust - 1)/10 * min(values)`` (4.4).

    Returns
    -------
    g : callable
        The shifted polynomial on ``[0, pi]``.
    shift : float
        ``(adjust - 1)/10 * M``.
    """
    if fit_degree < 0:
        raise ValueError(f"fit_degree must be >= 0, got {fit_degree}")
    phi, values, _ = _check(phi, values, None)
    p = np.polynomial.Polynomial.fit(phi, values, fit_degree, domain=[0.0, np.pi])
    shift = (adjust - 1.0) / 10.0 * float(values.min())

    def g(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return p(np.asarray(x, dtype=float)) - shift

    return g, shift
