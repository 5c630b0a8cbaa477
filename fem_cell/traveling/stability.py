r"""The spectrum of a traveling domain: the eigenvalues of the linearised moving-frame problem, and whether
it is stable.

:func:`spectrum` solves the generalised eigenproblem ``E_u v = -lambda E_{u_t} v`` of
:class:`~fem_cell.traveling.moving_frame.MovingFrameProblem` (dense QZ, or shift-invert Arnoldi for large
problems) and labels its modes (:mod:`.classify`); :func:`traveling_spectrum` does so around any traveling
shape, and :func:`stability_columns` gives one branch point's stability columns, so that the stability can be
computed at any point of a branch (:func:`branch_stability_hook` does it at every point).
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
import scipy.linalg
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from ..errors import SceneError
from ..model import ModelParams
from .classify import classify
from .modes import MODES_N, Mode, Spectrum
from .moving_frame import MovingFrameProblem
from .settings import STABILITY_COLUMNS, STABILITY_EDGES
from .shooting import TravelingShape

__all__ = ["DENSE_MAX", "ARNOLDI_COUNT", "spectrum", "traveling_spectrum", "spectrum_with_edges", "check_edges",
           "stability_columns", "branch_stability_hook"]


#: Above this size :func:`spectrum` uses shift-invert Arnoldi instead of the dense QZ.
DENSE_MAX = 2500
#: Eigenvalues shift-invert Arnoldi computes when no count is given: all shape modes up to n = 8 and the
#: slowest modes of b, with room to spare.
ARNOLDI_COUNT = 60


def _eigs_shift_invert(A, B, count: int, sigma: float) -> tuple[NDArray, NDArray]:
    """The ``count`` eigenvalues of ``A v = lambda (-B) v`` nearest ``sigma``: ARPACK on the operator
    ``(A + sigma B)^-1 (-B)`` (a standard problem; its eigenvalues are ``1/(lambda - sigma)``), one sparse LU."""
    lu = spla.splu((A + sigma * B).tocsc())
    n = A.shape[0]
    op = spla.LinearOperator((n, n), matvec=lambda x: lu.solve(-(B @ x)), dtype=float)
    nu, vecs = spla.eigs(op, k=min(count, n - 2), which="LM", tol=1e-12, maxiter=20 * n)
    return sigma + 1.0 / nu, vecs


def spectrum(problem: MovingFrameProblem, delta: float | None = None, count: int | None = None,
             sigma: float = 1.0) -> Spectrum:
    """Eigenvalues of ``E_u v = -lambda E_{u_t} v``, labelled; translations identified.

    All of them by dense QZ (``scipy.linalg.eig``) up to :data:`DENSE_MAX` unknowns, else (or when ``count`` is
    given) the ``count`` (default :data:`ARNOLDI_COUNT`) nearest ``sigma`` by shift-invert Arnoldi.
    """
    if count is None and problem.size <= DENSE_MAX:
        A, B = problem.matrices(delta)
        vals, vecs = scipy.linalg.eig(A, -B)
        method = "qz"
    else:
        A, B = problem.matrices(delta, sparse=True)
        vals, vecs = _eigs_shift_invert(A, B, count or ARNOLDI_COUNT, sigma)
        method = "shift-invert arnoldi"
    ok = np.isfinite(vals)
    vals, vecs = vals[ok], vecs[:, ok]
    order = np.argsort(-vals.real)
    modes = classify(problem, vals[order], vecs[:, order])
    leading: dict[tuple[int, str], Mode] = {}
    for m in modes:
        if m.n is not None and m.n in MODES_N and m.purity > 0.5 and (m.n, m.parity) not in leading:
            leading[(m.n, m.parity)] = m
    translations = []
    for par in ("even", "odd"):
        cands = [m for m in modes if m.n == 1 and m.parity == par]
        if cands:
            translations.append(min(cands, key=lambda m: abs(m.eigenvalue)))
    ids = {id(m) for m in translations}
    rest = [m for m in modes if id(m) not in ids]
    stable = bool(rest) and max(m.eigenvalue.real for m in rest) < 0
    cells = problem.cell_mesh.num_cells if problem.solves_b else 0
    return Spectrum(modes, leading, translations, stable, problem.size, problem.M, cells,
                    problem.equilibrium_residual(), {"method": method})


def traveling_spectrum(params: ModelParams, shape: TravelingShape, mesh_size: float,
                       delta: float | None = None) -> Spectrum:
    """:func:`spectrum` of the :class:`MovingFrameProblem` around ``shape`` at ``mesh_size``."""
    return spectrum(MovingFrameProblem(params, shape, mesh_size), delta)


def spectrum_with_edges(params: ModelParams, shape: TravelingShape, edges: int) -> Spectrum:
    """:func:`traveling_spectrum` on a mesh with ``edges`` boundary vertices (its size follows the cell)."""
    return traveling_spectrum(params, shape, shape.perimeter / edges)


def check_edges(edges: int) -> None:
    """Raise :class:`~fem_cell.errors.SceneError` unless ``12 <= edges <= 400``."""
    if not (isinstance(edges, (int, np.integer)) and 12 <= edges <= 400):
        raise SceneError(f"--stability-edges {edges}: must be an integer in 12 .. 400 (boundary vertices of the "
                         f"linearised problem; {STABILITY_EDGES} gives ~1000 unknowns)")


def stability_columns(sp: Spectrum, count: int = STABILITY_COLUMNS) -> dict[str, Any]:
    """One branch point's stability columns: ``stable``, the translation eigenvalues, the ``count`` leading
    other eigenvalues (with their mode labels), the leading ones of modes 0, 2 and 3 (even) and the mesh's
    boundary vertices."""
    out: dict[str, Any] = {"stable": sp.stable}
    for m in sp.translations:
        out[f"lambda_translation_{'x' if m.parity == 'even' else 'y'}"] = m.eigenvalue.real
    for i, m in enumerate(sp.others()[:count], start=1):
        out[f"lambda_{i}"] = m.eigenvalue.real
        out[f"lambda_{i}_imag"] = m.eigenvalue.imag
        out[f"lambda_{i}_mode"] = m.label
    for key in ((0, "even"), (2, "even"), (3, "even")):
        if key in sp.leading:
            out[f"lambda_mode_{key[0]}{key[1][0]}"] = sp.leading[key].eigenvalue.real
    out["stability_edges"] = sp.M
    return out


def branch_stability_hook(edges: int = STABILITY_EDGES, count: int = STABILITY_COLUMNS
                          ) -> Callable[[Any, Any, Any], None]:
    """An ``on_point`` for :func:`~fem_cell.traveling.branch_solver.continue_branch` that adds
    :func:`stability_columns` to each point; the linearised problem's mesh has ``edges`` boundary vertices."""

    def hook(point, newton, tmap) -> None:
        point.extra.update(stability_columns(spectrum_with_edges(tmap.params, newton.shape, edges), count))

    return hook
