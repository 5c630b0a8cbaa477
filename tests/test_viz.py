"""ParaView output of b read back by another reader, and the pictures of `fem-cell view`.

* b on its changing mesh (DOLFINx's VTKFile, listed by fe_b.pvd) read back with pyvista: every dof of
  the solver's Function found at its coordinate (KD-tree), with its value, at every output; P1, P2 on
  curved cells and P2 on straight cells.
* `fem-cell run ... output.view=true` and `fem-cell view DIR`: a PNG and a GIF with one frame per b output.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial import cKDTree

from fem_cell.cli import main
from fem_cell.io import iter_pvd
from fem_cell.scene import scene_from_dict

pv = pytest.importorskip("pyvista", reason="pyvista (the demo extra) reads the VTK files back and draws the run")


def _scene(degree: int, curved: bool):
    return scene_from_dict({
        "shape": {"kind": "circle", "radius": 0.5}, "grid": {"extent": [-1.0, 1.5, -1.0, 1.0], "h": 0.05},
        "time": {"T": 0.01}, "method": {"name": "fe", "fe": {"mesh_size": 0.1, "degree": degree, "curved": curved}},
        "output": {"fields": True, "plots": False}})


@pytest.mark.parametrize("degree,curved", [(1, False), (2, True), (2, False)], ids=["P1", "P2-curved", "P2"])
def test_fe_b_series_matches_the_solver_by_coordinate(tmp_path, degree, curved):
    from fem_cell.fe import make_stepper

    st = make_stepper(_scene(degree, curved))
    dt = st.suggested_dt()
    written = []
    for k in range(3):
        st.advance(dt)
        st.write_fields(tmp_path, k)
        V = st.solver.b.function_space
        written.append((st.t, V.tabulate_dof_coordinates()[:, :2].copy(), st.solver.b.x.array.copy()))

    reader = pv.PVDReader(str(tmp_path / "fe_b.pvd"))
    np.testing.assert_allclose(reader.time_values, [t for t, _, _ in written], rtol=1e-14)
    sizes = set()
    for (t, dofs, values), (tp, f) in zip(written, iter_pvd(tmp_path / "fe_b.pvd")):
        grid = pv.read(f)
        assert grid.n_points == len(dofs), "one VTK point per dof"
        assert set(np.unique(grid.celltypes)) == {pv.CellType.LAGRANGE_TRIANGLE}
        assert grid.get_cell(0).n_points == (3 if degree == 1 else 6)
        dist, idx = cKDTree(grid.points[:, :2]).query(dofs)
        assert dist.max() < 1e-12 and len(np.unique(idx)) == len(dofs), "every dof at its own point"
        # DOLFINx writes ASCII with 16 significant digits
        np.testing.assert_allclose(grid.point_data["b"][idx], values, rtol=1e-14, atol=0)
        sizes.add((len(dofs), float(np.abs(dofs).sum())))
    # a new mesh, or the same one moved with the boundary: each output has its own dof positions
    assert len(sizes) == len(written), f"the mesh should change between outputs (dofs, sum |x|: {sizes})"


def _gif_frames(path) -> int:
    from PIL import Image

    with Image.open(path) as im:
        return im.n_frames


def _check_png(path, min_colours: int = 50) -> None:
    from PIL import Image

    with Image.open(path) as im:
        assert im.width >= 800 and im.height >= 400
        colours = im.convert("RGB").getcolors(maxcolors=1 << 20)
    assert colours is not None and len(colours) >= min_colours, "a picture, not a blank frame"


def test_view_draws_png_and_gif_of_a_tiny_run(tmp_path, scenes_dir, capsys):
    out = tmp_path / "run"
    args = ["run", str(scenes_dir / "circle.toml"), "--out", str(out), "--set", "grid.h=0.1",
            "--set", "grid.extent=[-1.0, 1.4, -1.0, 1.0]", "--set", "method.fe.mesh_size=0.1",
            "--set", "time.T=0.01", "--set", "output.every=0.004", "--set", "output.plots=false",
            "--set", "output.view=true"]
    assert main(args) == 0
    assert f"view: {out}/crawl.gif, {out}/cell.png" in capsys.readouterr().out
    n_b = len(list(iter_pvd(out / "fields" / "fe_b.pvd")))
    assert n_b == len(list(iter_pvd(out / "boundary.pvd"))) - 1  # no b before the first step
    _check_png(out / "cell.png")
    assert _gif_frames(out / "crawl.gif") == n_b
    # the boundary series is what both readers take
    import meshio

    for _, f in iter_pvd(out / "boundary.pvd"):
        assert len(meshio.read(f).cells_dict["line"]) == pv.read(f).n_cells > 10

    # `fem-cell view` in a process that loaded the FE solver first: fem_cell.fe imports VTK before DOLFINx
    # (the other order aborts VTK's scalar bar in std::regex)
    (out / "cell.png").unlink()
    code = ("import sys, fem_cell.fe.actin; from fem_cell.cli import main; "
            f"sys.exit(main(['view', {str(out)!r}, '--no-gif']))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    _check_png(out / "cell.png")


def test_view_without_pyvista_says_so_in_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyvista", None)  # `import pyvista` raises ImportError
    assert main(["view", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("fem-cell: error: drawing a run needs pyvista") and "[demo]" in err
    assert len(err.splitlines()) == 1


def test_view_refuses_a_process_that_imported_dolfinx_before_vtk():
    from fem_cell.errors import FemCellError
    from fem_cell.view import check_import_order

    check_import_order()  # this process: fem_cell.fe imported pyvista first
    check_import_order(["numpy", "vtkmodules.vtkCommonCore", "dolfinx"])
    with pytest.raises(FemCellError, match="imported DOLFINx before VTK"):
        check_import_order(["numpy", "dolfinx", "vtkmodules.vtkCommonCore"])


def test_view_of_a_folder_without_fields_is_bad_input(tmp_path, capsys):
    assert main(["view", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "no run outputs to draw" in err and len(err.splitlines()) == 1
