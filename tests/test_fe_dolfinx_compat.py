"""The DOLFINx adapter: version check, mesh from arrays, forms, transfer between meshes, point location."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fem_cell.errors import DependencyError
from fem_cell.fe import dolfinx_compat as compat
from fem_cell.fe.meshing import mesh_geo
from dolfinx import fem  # noqa: E402  (after the adapter: it imports DOLFINx in the right order)
import ufl  # noqa: E402

REPO = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("version", ["0.5.2", "0.9.0", "0.10.0.post2", "0.11.0.post0"])
def test_supported_versions(version):
    assert compat.check_version(version) in compat.SUPPORTED


@pytest.mark.parametrize("version", ["0.4.1", "0.5.1", "0.12.0", "1.0.0"])
def test_unsupported_versions_one_line(version):
    with pytest.raises(DependencyError) as exc:
        compat.check_version(version)
    assert str(exc.value) == f"DOLFINx {version} found; fem_cell supports 0.5.2-0.11"
    assert exc.value.exit_code == 2


def test_between_supported_versions():
    with pytest.raises(DependencyError, match=r"^DOLFINx 0\.7\.3 found; fem_cell supports 0\.5\.2-0\.11 \("):
        compat.check_version("0.7.3")


def _run_with_fake_dolfinx(tmp_path, version: str):
    """``fem-cell run`` in a process whose ``import dolfinx`` finds a stand-in of the given version."""
    fake = tmp_path / "fake"
    (fake / "dolfinx").mkdir(parents=True)
    (fake / "dolfinx" / "__init__.py").write_text(f"__version__ = {version!r}\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(fake)] + [p for p in [env.get("PYTHONPATH")] if p])
    import fem_cell

    # the package under test must stay importable: put its parent after the stand-in
    env["PYTHONPATH"] += os.pathsep + str(Path(fem_cell.__file__).resolve().parent.parent)
    scene = REPO / "demos" / "scenes" / "circle.toml"
    return subprocess.run([sys.executable, "-m", "fem_cell.cli", "run", str(scene), "--method", "fe",
                           "--out", str(tmp_path / "out")], env=env, capture_output=True, text=True,
                          timeout=120)


@pytest.mark.parametrize("version", ["0.12.0", "0.4.0"])
def test_cli_refuses_unsupported_dolfinx(tmp_path, version):
    r = _run_with_fake_dolfinx(tmp_path, version)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().splitlines() == [
        f"fem-cell: error: DOLFINx {version} found; fem_cell supports 0.5.2-0.11"], r.stderr
    assert "Traceback" not in r.stderr


def test_first_compile_is_quiet(tmp_path):
    """A fresh JIT cache: the C compiler's log stays out of the console (WARNING and INFO)."""
    code = (
        "import logging, sys\n"
        "logging.basicConfig(level=logging.INFO)\n"
        "import fem_cell.fe.dolfinx_compat as c\n"
        "from fem_cell.fe.exact import circle\n"
        "from fem_cell.fe.meshing import mesh_polygon\n"
        "import ufl\n"
        "from dolfinx import fem\n"
        "cm = mesh_polygon(circle(0.5), 0.2)\n"
        "u = fem.Function(c.function_space(cm.mesh, 'Lagrange', 1))\n"
        "u.x.array[:] = 2.0\n"
        "x, y = cm.boundary.T\n"
        "print(fem.assemble_scalar(c.form(u * u * ufl.dx)), 2.0 * abs((x * (y.take(range(1, len(y) + 1), mode='wrap') - y.take(range(-1, len(y) - 1), mode='wrap'))).sum()))\n"
    )
    env = dict(os.environ, FEM_CELL_CACHE=str(tmp_path / "jit"))
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert any((tmp_path / "jit").rglob("*.so")), "nothing was compiled: the test did not exercise the build"
    assert "gcc" not in r.stderr and "build_ext" not in r.stderr, r.stderr
    value, exact = map(float, r.stdout.split()[-2:])
    assert abs(value - exact) < 1e-12  # 4 times the area of the meshed polygon (shoelace)


def test_mesh_from_arrays_two_triangles():
    x = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    cells = np.array([[0, 1, 2], [0, 2, 3]])
    msh = compat.mesh_from_arrays(cells, x)
    assert msh.topology.index_map(2).size_local == 2
    assert len(compat.exterior_facets(msh)) == 4
    assert msh.comm.size == 1
    # each cell is one of the input triangles (as a set of corner points: DOLFINx may renumber the nodes and
    # reorder the cells, so compare coordinates, not indices)
    got = {frozenset(map(tuple, msh.geometry.x[c, :2])) for c in compat.geometry_dofmap(msh)}
    assert got == {frozenset(map(tuple, x[c])) for c in cells}


@pytest.mark.parametrize("degree", [1, 2])
def test_forms_compiled_once_reused_on_a_new_mesh(degree, meshes_dir):
    """One compiled form per UFL signature; bound to a second mesh, it integrates on that mesh."""
    counts = []
    for r in (0.5, 0.7):
        cm = mesh_geo(meshes_dir / "disk.geo", 0.1, order=degree, R=r)
        V = compat.function_space(cm.mesh, "Lagrange", degree)
        assert compat.element_degree(V) == degree
        u = fem.Function(V)
        u.interpolate(lambda x: 1.0 + x[0])
        c = fem.Constant(cm.mesh, compat.PETSc.ScalarType(3.0))
        area = fem.assemble_scalar(compat.form(c * ufl.dx(domain=cm.mesh))) / 3.0
        m = fem.assemble_scalar(compat.form(c * u * ufl.dx))
        counts.append(len(compat._COMPILED))
        if degree == 1:
            # exact on the triangulation: its area, and 3 (area + sum of area * centroid x)
            p = cm.mesh.geometry.x[compat.geometry_dofmap(cm.mesh)][:, :, :2]
            a = 0.5 * np.abs((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
                             - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
            assert abs(area - a.sum()) < 1e-12
            assert abs(m - 3.0 * (a.sum() + (a * p[:, :, 0].mean(axis=1)).sum())) < 1e-12
        else:
            # curved P2 disk: area and the integral of 1 + x (= area, the disk being centred) to the
            # O(h^4) geometry error of quadratic boundary edges (about 1e-5 relative at h = 0.1)
            assert abs(area - np.pi * r * r) < 1e-4 * np.pi * r * r
            assert abs(m - 3.0 * np.pi * r * r) < 1e-4 * 3.0 * np.pi * r * r
    assert counts[1] == counts[0], "the second mesh compiled its forms again"


@pytest.mark.parametrize("degree", [1, 2])
def test_interpolate_nonmatching_exact_inside_b0_outside(degree, meshes_dir):
    """A degree-p polynomial moves exactly between meshes; new points outside the old mesh get the given value."""
    old = mesh_geo(meshes_dir / "disk.geo", 0.08, order=degree)
    new = mesh_geo(meshes_dir / "disk.geo", 0.07, order=degree, R=0.6, xc=0.05)
    V0, V = (compat.function_space(m.mesh, "Lagrange", degree) for m in (old, new))
    f = (lambda x: 1.0 + 2.0 * x[0] - 3.0 * x[1]) if degree == 1 else (lambda x: 1.0 + x[0] * x[1] - x[1] ** 2)
    u0, g0 = fem.Function(V0), fem.Function(V0)
    u0.interpolate(f)
    g0.x.array[:] = 7.0
    u, g = fem.Function(V), fem.Function(V)
    outside = compat.interpolate_nonmatching([u, g], [u0, g0], outside=20.0)
    xd = V.tabulate_dof_coordinates()
    r_old = np.hypot(xd[:, 0], xd[:, 1])
    far_out = r_old > 0.5 + 1e-6
    # away from the old boundary: straight cells (gmsh curves only the boundary edges), where the
    # degree-p interpolant is the polynomial itself
    deep_in = r_old < 0.5 - 0.1
    assert outside == int((u.x.array == 20.0).sum()) and outside >= far_out.sum() > 0
    assert np.all(u.x.array[far_out] == 20.0) and np.all(g.x.array[far_out] == 20.0)
    assert np.allclose(u.x.array[deep_in], f(xd[deep_in].T), atol=1e-10)
    assert np.allclose(g.x.array[deep_in], 7.0, atol=1e-12)


def test_locate_and_eval_reproduce_a_linear_function(meshes_dir):
    cm = mesh_geo(meshes_dir / "disk.geo", 0.1)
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
def test_vtk_mesh(order, meshes_dir):
    cm = mesh_geo(meshes_dir / "disk.geo", 0.2, order=order)
    topo, types, x = compat.vtk_mesh(cm.mesh)
    assert len(types) == cm.num_cells and x.shape[1] == 3
    V = compat.function_space(cm.mesh, "Lagrange", order)
    topo, types, x = compat.vtk_mesh(V)
    assert len(x) == V.dofmap.index_map.size_local
    assert compat.cell_dofs(V).shape == (cm.num_cells, 3 * order)


def test_gmsh_perm():
    """gmsh numbers a 6-node triangle's edge nodes by the edges 0-1, 1-2, 2-0; DOLFINx (basix) numbers edge i as
    the one opposite vertex i, so node 3 is gmsh's 4 (edge 1-2), 4 is 5 (edge 2-0), 5 is 3 (edge 0-1)."""
    assert list(compat.gmsh_triangle_perm(3)) == [0, 1, 2]
    assert list(compat.gmsh_triangle_perm(6)) == [0, 1, 2, 4, 5, 3]


def test_gmsh_perm_places_the_curved_edge():
    """A quadratic triangle in gmsh's node order, its edge 1-2 bulged outward by d at its middle node, the
    others straight, built through the permutation: the mesh's area is the straight triangle's plus the
    quadratic arc's segment (2/3) L d; a wrong permutation curves another edge or folds the cell."""
    import math

    d = 0.1
    corners = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    mid = 0.5 * (corners + np.roll(corners, -1, axis=0))  # gmsh's edge nodes: edges 0-1, 1-2, 2-0
    mid[1] += d * np.array([1.0, 1.0]) / math.sqrt(2.0)  # edge 1-2, outward
    x = np.vstack([corners, mid])
    cells = np.arange(6)[None, :][:, compat.gmsh_triangle_perm(6)]
    msh = compat.mesh_from_arrays(cells, x, degree=2)
    area = fem.assemble_scalar(compat.form(fem.Constant(msh, compat.PETSc.ScalarType(1.0)) * ufl.dx(domain=msh)))
    assert area == pytest.approx(0.5 + 2.0 / 3.0 * math.sqrt(2.0) * d, rel=1e-12)
