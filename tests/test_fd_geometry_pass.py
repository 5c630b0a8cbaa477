"""The FD step's compiled geometry pass equals the level-set geometry functions (one geometry, evaluated fast)."""

import fem_cell  # noqa: F401
import numpy as np
import pytest

from fem_cell.fd.geometry_pass import paper_geometry
from fem_cell.levelset import geometry as G
from fem_cell.levelset.distance import signed_distance
from fem_cell.levelset.grid import Grid
from fem_cell.shapes import shape_polygon


@pytest.mark.parametrize("kind", ["circle", "peanut", "petal"])
@pytest.mark.parametrize("clip", [True, False])
def test_paper_geometry_matches_levelset(kind, clip):
    grid = Grid.from_extent((0.0, 3.0, 0.0, 3.0), 1.0 / 30.0)
    psi = signed_distance(grid, shape_polygon(kind, (1.5, 1.5), n=800))
    psi = psi + 0.01 * np.sin(3 * grid.mesh()[0])  # not a distance: |grad psi| != 1 too
    nx_, ny_, phi, kappa, P = paper_geometry(psi, grid.h, clip=clip)
    ex, ey = G.normals(psi, grid.h)
    np.testing.assert_allclose(nx_, ex, rtol=0, atol=1e-14)
    np.testing.assert_allclose(ny_, ey, rtol=0, atol=1e-14)
    np.testing.assert_allclose(phi, G.normal_angle(psi, grid.h), rtol=0, atol=1e-13)
    k = G.curvature(psi, grid.h, clip=clip)
    np.testing.assert_allclose(kappa, k, rtol=1e-12, atol=1e-12 * np.abs(k).max())
    assert P == pytest.approx(G.perimeter_div_n(psi, grid.h), rel=1e-13)


def test_paper_geometry_rejects_bad_psi():
    with pytest.raises(ValueError, match="psi must be a 2D array"):
        paper_geometry(np.zeros(7), 0.1)
