r"""The discrete map ``a -> T_h(a)`` on the coefficients of a shape parametrisation, on a mesh frozen per solve.

One evaluation is a shape step (the parametrisation's, :mod:`.parametrisation`), a field step on the mapped
mesh (:class:`~fem_cell.traveling.fieldstep.FieldSolver`) and the parametrisation's fit of the boundary flux.
With the mapped mesher and the number of boundary edges frozen (:meth:`FixedPointMap.freeze`), the mesh
topology does not change between evaluations, so ``T_h`` is a smooth function of ``a``: what Newton with a
difference Jacobian (:mod:`.newton`) needs.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..model import ModelParams
from .fieldstep import FieldResult, FieldSolver
from .parametrisation import NormalAngle, ShapeParametrisation
from .settings import TravelingSettings
from .shooting import TravelingShape

__all__ = ["FixedPointMap"]


class FixedPointMap:
    """``a -> T_h(a)`` for the unknowns ``a`` of ``parametrisation``, on a mapped mesh frozen per solve.

    Parameters
    ----------
    params : ModelParams
    settings : TravelingSettings
        ``n``, ``m`` / ``mesh_size``, ``side_factor``, ``degree``, ``curved``, ``modes`` (the mesher is always
        ``"mapped"``: the map must be smooth).
    parametrisation : ShapeParametrisation, optional
        Default :class:`~fem_cell.traveling.parametrisation.NormalAngle` with ``settings.n``.
    """

    def __init__(self, params: ModelParams, settings: TravelingSettings,
                 parametrisation: ShapeParametrisation | None = None):
        self.params, self.st = params, settings
        self.param = parametrisation if parametrisation is not None else NormalAngle(settings.n)
        self.fs: FieldSolver | None = None
        self.evaluations = 0

    def set_params(self, params: ModelParams) -> None:
        """Change the model parameters (the compiled forms are reused)."""
        self.params = params
        self.param.reset()
        if self.fs is not None:
            self.fs.params = params
            self.fs.solver.params = params

    @staticmethod
    def segments_for(shape: TravelingShape, h: float) -> int:
        """Boundary edges of the mapped mesh of size ``h`` on ``shape``."""
        return max(12, int(round(2.0 * shape.s0 / h)))

    def freeze(self, shape: TravelingShape) -> float:
        """Fix the mesh for the next solves from a (predicted) shape; returns the mesh size."""
        h = self.st.mesh_size_for(shape)
        if self.fs is None:
            self.fs = FieldSolver(self.params, h, degree=self.st.degree, curved=self.st.curved, mesher="mapped")
        self.fs.mesh_size = h
        self.fs.segments = self.segments_for(shape, h)
        return h

    def shape(self, a: NDArray[np.float64]) -> TravelingShape:
        """The shape step for ``a``."""
        return self.param.shape(a, self.params)

    def residual(self, a: NDArray[np.float64], ta: NDArray[np.float64]) -> float:
        """The fixed-point residual between ``a`` and ``ta = T_h(a)``."""
        return self.param.residual(a, ta)

    def __call__(self, a: NDArray[np.float64], shape: TravelingShape | None = None
                 ) -> tuple[NDArray[np.float64], TravelingShape, FieldResult]:
        """``(T_h(a), shape, field)``.

        Raises
        ------
        SolverFailure
            When the shape or field step fails.
        """
        self.evaluations += 1
        shape = shape if shape is not None else self.shape(a)
        if self.fs is None:
            self.freeze(shape)
        field_ = self.fs.solve(shape)
        if not self.params.solves_b:
            return np.zeros_like(a), shape, field_
        return self.param.fit(self.fs, len(a)), shape, field_
