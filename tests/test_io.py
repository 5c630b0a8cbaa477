"""ParaView files written without VTK must be readable by VTK (pyvista) with the right values."""

import numpy as np
import pytest

from fem_cell.io import DiagnosticsWriter, read_diagnostics, write_image_vti, write_polyline_vtu

import pyvista as pv  # the demo extra; `make test` installs it


def test_image_vti_round_trip(tmp_path):
    nx, ny, h = 7, 5, 0.25
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    psi = 10.0 * i + j  # ij-indexed: psi[i, j] at (x0 + i h, y0 + j h)
    write_image_vti(tmp_path / "g.vti", (-1.0, 2.0), h, {"psi": psi})
    img = pv.read(tmp_path / "g.vti")
    assert img.dimensions == (nx, ny, 1)
    np.testing.assert_allclose(img.points[:, 0], -1.0 + h * i.T.ravel())
    np.testing.assert_allclose(img.point_data["psi"], psi.T.ravel())  # x fastest in VTK order
    k = np.argmin(np.linalg.norm(img.points - [-1.0 + 3 * h, 2.0 + 2 * h, 0], axis=1))
    assert img.point_data["psi"][k] == 32.0


@pytest.mark.parametrize("closed", [True, False])
def test_polyline_vtu_reads_back_with_meshio_and_pyvista(tmp_path, closed):
    """Line segments (VTK_LINE): meshio keeps them (it drops a VTK_POLY_LINE cell), VTK draws the same curve."""
    import meshio

    n = 20
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    poly = np.c_[np.cos(th), np.sin(th)]
    write_polyline_vtu(tmp_path / "b.vtu", poly, {"Vn": np.sin(th)}, closed=closed)
    edges = np.c_[np.arange(n), (np.arange(n) + 1) % n][: n if closed else n - 1]
    m = meshio.read(tmp_path / "b.vtu")
    np.testing.assert_array_equal(m.cells_dict["line"], edges)
    np.testing.assert_allclose(m.points[:, :2], poly)
    np.testing.assert_allclose(m.point_data["Vn"].ravel(), np.sin(th))
    g = pv.read(tmp_path / "b.vtu")
    assert g.n_points == n and g.n_cells == len(edges)
    assert set(g.celltypes) == {pv.CellType.LINE}
    np.testing.assert_allclose(g.points[:, :2], poly)
    np.testing.assert_allclose(g.point_data["Vn"], np.sin(th))
    length = g.compute_cell_sizes(length=True, area=False, volume=False).cell_data["Length"].sum()
    assert length == pytest.approx(len(edges) * 2 * np.sin(np.pi / n))  # chords of the unit circle


def test_diagnostics_header_fixed_by_first_row(tmp_path):
    with DiagnosticsWriter(tmp_path / "d.csv") as w:
        w.write({"t": 0.0, "area": 1.0, "perimeter": 2.0, "xc": 0, "yc": 0, "vx": None, "vy": None, "mass": 3.0})
        with pytest.raises(ValueError, match="not in the header"):
            w.write({"t": 1.0, "new": 1.0})
    d = read_diagnostics(tmp_path / "d.csv")
    assert d["mass"][0] == 3.0 and np.isnan(d["vx"][0])


def test_pvd_collection_appends_on_resume(tmp_path):
    from fem_cell.io import PVDCollection, iter_pvd

    for k in range(2):
        (tmp_path / f"f{k}.vtu").write_text("")
    c = PVDCollection(tmp_path / "c.pvd")
    c.add(0.0, tmp_path / "f0.vtu")
    c2 = PVDCollection(tmp_path / "c.pvd", append=True)
    c2.add(0.5, tmp_path / "f1.vtu")
    assert [(t, f.name) for t, f in iter_pvd(tmp_path / "c.pvd")] == [(0.0, "f0.vtu"), (0.5, "f1.vtu")]
