"""The DOLFINx adapter: mesh from arrays, point location, evaluation, VTK topology."""

from __future__ import annotations

import numpy as np
import pytest
from dolfinx import fem

from fem_cell.fe import dolfinx_compat as compat
from fem_cell.fe.exact import circle
from fem_cell.fe.meshing import mesh_polygon


def test_mesh_from_arrays_two_triangles():
    x = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    cells = np.array([[0, 1, 2], [0, 2, 3]])
    msh = compat.mesh_from_arrays(cells, x)
    assert msh.topology.index_map(2).size_local == 2
    assert len(compat.exterior_facets(msh)) == 4
    assert msh.comm.size == 1


def test_locate_and_eval_reproduce_a_linear_function():
    cm = mesh_polygon(circle(0.5), 0.1)
    V = compat.function_space(cm.mesh, "Lagrange", 1)
    u = fem.Function(V)
    u.interpolate(lambda x: 1.0 + 2.0 * x[0] - 3.0 * x[1])
    rng = np.random.default_rng(1)
    pts = rng.uniform(-0.7, 0.7, size=(200, 2))
    cells = compat.locate_cells(cm.mesh, compat.bb_tree(cm.mesh), pts)
    r = np.hypot(*pts.T)
    assert np.all(cells[r < 0.45] >= 0) and np.all(cells[r > 0.5 + 1e-9] == -1)
    inside = cells >= 0
    vals = compat.eval_function(u, pts[inside], cells[inside])
    assert np.allclose(vals, 1.0 + 2.0 * pts[inside, 0] - 3.0 * pts[inside, 1], atol=1e-12)


@pytest.mark.parametrize("order", [1, 2])
def test_vtk_mesh(order):
    cm = mesh_polygon(circle(0.5), 0.2, order=order)
    topo, types, x = compat.vtk_mesh(cm.mesh)
    assert len(types) == cm.num_cells and x.shape[1] == 3
    V = compat.function_space(cm.mesh, "Lagrange", order)
    topo, types, x = compat.vtk_mesh(V)
    assert len(x) == V.dofmap.index_map.size_local


def test_gmsh_perm():
    assert list(compat.gmsh_triangle_perm(3)) == [0, 1, 2]
    assert sorted(compat.gmsh_triangle_perm(6)) == list(range(6))
