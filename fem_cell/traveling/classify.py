r"""The label of each eigenpair of the linearised problem: the Fourier mode of its boundary displacement.

The eigenvectors' boundary part ``zeta`` (the normal displacement at the boundary vertices) is expanded in
``cos(n theta)`` and ``sin(n theta)`` (:meth:`~fem_cell.traveling.moving_frame.MovingFrameProblem.fourier`);
the dominant ``n`` and its parity label the mode, and the cos/sin pairs of one ``n`` get one even and one odd
label each in a way that does not depend on the basis the eigensolver returned (:func:`classify`).
"""

from __future__ import annotations

import logging
import math

import numpy as np
from numpy.typing import NDArray

from .modes import Mode
from .moving_frame import MovingFrameProblem

__all__ = ["classify", "DEGENERATE_RTOL", "PAIR_RTOL"]

log = logging.getLogger(__name__)


def _rate_scale(problem: MovingFrameProblem) -> float:
    """``C2/R^2``: the circle's shape modes decay at ``C2 (n^2 - 1)/R^2``, so this is the rate that separates
    "near zero" from "of the shape modes' size" (a traveling domain has ``C2 > 0``)."""
    R = problem.L / (2.0 * math.pi)
    return problem.params.C2 / R**2


#: Two eigenvalues of a shape mode are one double eigenvalue when they differ by less than this times
#: ``max(|lambda|, C2/R^2)``. A double eigenvalue of the discrete problem (the circle's cos/sin pairs and its
#: two translations) is split only by round-off: the ``zeta`` columns of ``E_u`` are central differences with
#: step ``1e-6 s0`` of residuals accurate to ~1e-16, so ``E_u`` carries ~1e-10 relative noise (measured
#: splittings of the circle's pairs 2e-12 .. 3e-10 of ``max(|lambda|, C2/R^2)``, M = 26 .. 101). Round-off of
#: that size turns the eigenvectors of a pair split by ``d`` within their plane by about ``noise/d``: at
#: ``d > 1e-7`` by less than ~3e-3, so each eigenvector is the problem's and is labelled by itself; a closer
#: pair is labelled from its plane. (The traveling domain's cos/sin pairs are split by more, by a split that
#: shrinks with the mesh: measured down to 1.4e-5 at h = 0.08, 7e-7 at h = 0.04 and 2.2e-7 at h = 0.02,
#: n = 1 .. 8; a pair that falls below 1e-7 on a finer mesh is labelled from its plane, and its mean is then
#: within 5e-8 of both eigenvalues.)
DEGENERATE_RTOL = 1e-7

#: Two eigenvalues of one mode number that differ by less than this times ``max(|lambda|, C2/R^2)`` are the
#: cos/sin pair of that mode (see :func:`classify`); the traveling domain's pairs are split by 2e-7 .. 1.3e-4
#: (h = 0.08 .. 0.02); the next eigenvalue of the same mode number is farther by orders of magnitude (h = 0.08).
PAIR_RTOL = 1e-2


def _label(problem: MovingFrameProblem, lam: complex, v: NDArray[np.complex128]) -> Mode:
    """The :class:`Mode` of one eigenvector (or of any vector of an invariant subspace): the dominant
    Fourier mode of its boundary displacement ``v[:M]``; invariant under ``v -> c v`` for complex ``c``."""
    M = problem.M
    R = problem.L / (2.0 * math.pi)
    z = v[:M]
    a, b = problem.fourier(z)
    pw_e, pw_o = np.abs(a) ** 2, np.abs(b) ** 2
    total = pw_e.sum() + pw_o.sum()
    zn = np.sqrt(np.mean(np.abs(z) ** 2)) / R
    bn = np.sqrt(np.mean(np.abs(v[M:]) ** 2)) / problem.params.b0 if problem.n_int else 0.0
    weight = zn / max(zn + bn, 1e-300)
    if total <= 0 or weight < 1e-3:
        return Mode(complex(lam), None, None, 0.0, float(weight))
    p1 = pw_e[1] + pw_o[1]
    if p1 >= 0.95 * total:
        # mode 1 is the translations: a displacement that is nearly all mode 1
        ef = pw_e[1] / p1
        return Mode(complex(lam), 1, "even" if ef >= 0.5 else "odd", float(p1 / total), float(weight), float(ef))
    # any other mode may carry a mode-1 part of any size: a change of size or shape changes the speed, so it
    # drifts against the frame (the neutral translation is excited); label it by the rest
    pn = pw_e + pw_o
    pn[1] = 0.0
    nn = int(np.argmax(pn))
    ef = pw_e[nn] / pn[nn]
    return Mode(complex(lam), nn, "even" if ef >= 0.5 else "odd", float(pn[nn] / (total - p1)), float(weight),
                float(ef))


def _pairs(modes: list[Mode], scale: float) -> list[tuple[int, int, str]]:
    """The cos/sin pairs: ``(i, j, kind)``, ``i < j``, for consecutive shape modes of one mode number ``n`` (by
    eigenvalue) that differ by at most ``PAIR_RTOL max(|lambda|, scale)``; ``kind`` is ``"double"`` within
    :data:`DEGENERATE_RTOL` (a complex-conjugate pair with a round-off imaginary part included), ``"conjugate"``
    for a complex-conjugate pair beyond that, ``"split"`` otherwise (two distinct real eigenvalues)."""
    by_n: dict[int, list[int]] = {}
    for i, m in enumerate(modes):
        if m.n is not None and m.n >= 1 and m.purity > 0.5:
            by_n.setdefault(m.n, []).append(i)
    pairs = []
    for idx in by_n.values():
        idx.sort(key=lambda i: (modes[i].eigenvalue.real, modes[i].eigenvalue.imag))
        k = 0
        while k + 1 < len(idx):
            a, b = modes[idx[k]].eigenvalue, modes[idx[k + 1]].eigenvalue
            s = max(abs(a), abs(b), scale)
            if abs(a - b) <= PAIR_RTOL * s:
                if abs(a - b) <= DEGENERATE_RTOL * s:
                    kind = "double"
                elif a.imag * b.imag < 0 and abs(a - b.conjugate()) <= DEGENERATE_RTOL * s:
                    kind = "conjugate"
                else:
                    kind = "split"
                pairs.append((min(idx[k], idx[k + 1]), max(idx[k], idx[k + 1]), kind))
                k += 2
            else:
                k += 1
    return sorted(pairs)


def _label_pair(problem: MovingFrameProblem, n: int, lam_even: complex, lam_odd: complex,
                v1: NDArray[np.complex128], v2: NDArray[np.complex128]) -> tuple[Mode, Mode] | None:
    """``(even, odd)`` modes of the invariant subspace ``span(v1, v2)`` of a pair of mode ``n``: its vectors
    without a ``sin(n theta)`` part and without a ``cos(n theta)`` part.

    Both are defined by the subspace alone, not by the basis ``v1, v2`` the eigensolver returned. When the
    subspace is real (two real eigenvalues, or a complex-conjugate pair ``v, conj v``: ``span(Re v, Im v)``)
    they are real up to a complex factor. ``None`` when the subspace has no independent cos and sin parts of
    mode ``n``, or when one of the two is not mainly mode ``n``.
    """
    W = np.column_stack([v1 / np.linalg.norm(v1), v2 / np.linalg.norm(v2)])
    a, b = problem.fourier(W[: problem.M])
    row_cos, row_sin = a[n], b[n]  # the cos-n and sin-n coefficients of the two basis vectors
    det = row_cos[0] * row_sin[1] - row_cos[1] * row_sin[0]
    if abs(det) <= 1e-8 * np.linalg.norm(row_cos) * np.linalg.norm(row_sin):
        return None
    even = _label(problem, lam_even, W @ np.array([row_sin[1], -row_sin[0]]))  # row_sin . c = 0
    odd = _label(problem, lam_odd, W @ np.array([row_cos[1], -row_cos[0]]))
    if (even.n, even.parity, odd.n, odd.parity) != (n, "even", n, "odd"):
        return None
    return even, odd


def classify(problem: MovingFrameProblem, values: NDArray[np.complex128], vectors: NDArray[np.complex128]
             ) -> list[Mode]:
    """Label each eigenpair by the dominant Fourier mode of its boundary displacement.

    ``shape_weight`` is ``|zeta|/R`` against ``|b - b*|/b0`` (rms): small for modes of b alone, which get
    ``n = None``. On the nearly circular traveling domain the cos and sin modes of each ``n >= 1`` come in
    pairs of nearly equal eigenvalues (:func:`_pairs`), and the mesh is not exactly symmetric about the x-axis,
    so their eigenvectors mix the two parities. Each pair gets one even and one odd label, in a way that does
    not depend on which basis of an invariant subspace the eigensolver returns:

    * ``"double"``: a double eigenvalue (the circle's pairs and its two translations; round-off may return it
      as two close real eigenvalues in any basis of the eigenspace or as a complex-conjugate pair): labelled
      from its eigenspace (:func:`_label_pair`): the eigenvector without a ``sin(n theta)`` part is the even
      mode, the one without a ``cos(n theta)`` part the odd one; both get the mean of the two eigenvalues (real
      unless both have an imaginary part of one sign), the even one at the lower index;
    * ``"conjugate"``: a complex-conjugate pair: its two eigenvectors have the same even fraction, so the pair
      is labelled from its real plane as a double one, and keeps its eigenvalues (the even mode the one with
      positive imaginary part);
    * ``"split"``: distinct real eigenvalues have their own eigenvectors: the more even one is the even mode.

    Parameters
    ----------
    problem : MovingFrameProblem
    values : ndarray
        Eigenvalues.
    vectors : ndarray
        The eigenvectors, column ``i`` for ``values[i]``.

    Returns
    -------
    list of Mode
        In the order of ``values`` (a ``"double"`` or ``"conjugate"`` pair: even first).
    """
    out = [_label(problem, lam, v) for lam, v in zip(values, vectors.T)]
    for i, j, kind in _pairs(out, _rate_scale(problem)):
        a, b = out[i], out[j]
        if kind in ("double", "conjugate"):
            if kind == "double":
                lam = 0.5 * (a.eigenvalue + b.eigenvalue)
                if a.eigenvalue.imag * b.eigenvalue.imag <= 0.0:
                    # two real eigenvalues or a conjugate pair: a real double eigenvalue split by round-off
                    lam = complex(lam.real, 0.0)
                lams = (lam, lam)
            else:
                lams = (a.eigenvalue, b.eigenvalue) if a.eigenvalue.imag > 0 else (b.eigenvalue, a.eigenvalue)
            pair = _label_pair(problem, a.n, *lams, vectors[:, i], vectors[:, j])
            if pair is not None:
                out[i], out[j] = pair
                out[i].pairing = out[j].pairing = kind
                continue
            log.info("stability: the pair %s, %s of mode %d has no cos/sin split in its plane; labelled by its "
                     "eigenvectors", a.eigenvalue, b.eigenvalue, a.n)
        a.pairing = b.pairing = "split"
        if a.parity == b.parity:
            even, odd = (a, b) if a.even_fraction >= b.even_fraction else (b, a)
            even.parity, odd.parity = "even", "odd"
    return out
