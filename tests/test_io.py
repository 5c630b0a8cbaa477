"""ParaView files written without VTK must be readable by VTK (pyvista) with the right values."""

import numpy as np
import pytest

from fem_cell.io import DiagnosticsWriter, read_diagnostics, write_image_vti, write_polyline_vtu


@pytest.fixture
def pv():
    """pyvista (the demo extra; `make test` installs it): the tests that read files back with VTK skip without it."""
    return pytest.importorskip("pyvista", reason="needs pyvista (not installed; pip install -e .[demo])")


def test_image_vti_round_trip(tmp_path, pv):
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
def test_polyline_vtu_reads_back_with_meshio_and_pyvista(tmp_path, closed, pv):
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


def test_atomic_write_leaves_the_old_file_when_the_writer_fails(tmp_path):
    from fem_cell.io import atomic_write

    f = tmp_path / "a.txt"
    f.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_write(f) as fh:
            fh.write("half of the new")
            raise RuntimeError("killed")
    assert f.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]
    with atomic_write(f) as fh:
        fh.write("new")
    assert f.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def test_checkpoint_keeps_the_previous_one_and_detects_damage(tmp_path):
    from fem_cell.errors import CheckpointError
    from fem_cell.io import find_checkpoint, read_checkpoint, write_checkpoint

    ck = tmp_path / "checkpoint.npz"
    for t in (0.1, 0.2):
        write_checkpoint(ck, lambda p, t=t: np.savez(p, t=t, steps=int(10 * t), psi=np.full(1000, t)),
                         {"loop_n_out": 3})
    assert float(read_checkpoint(ck)["t"]) == 0.2 and int(read_checkpoint(ck)["loop_n_out"]) == 3
    assert float(read_checkpoint(tmp_path / "checkpoint_prev.npz")["t"]) == 0.1
    raw = bytearray(ck.read_bytes())
    raw[len(raw) // 3] ^= 0xFF  # one flipped byte inside the data: the zip CRC check must catch it
    ck.write_bytes(bytes(raw))
    with pytest.raises(CheckpointError, match="unreadable"):
        read_checkpoint(ck)
    path, data = find_checkpoint(tmp_path)
    assert path.name == "checkpoint_prev.npz" and float(data["t"]) == 0.1


def test_truncate_diagnostics_drops_later_rows_and_a_cut_row(tmp_path):
    from fem_cell.io import truncate_diagnostics

    f = tmp_path / "d.csv"
    with DiagnosticsWriter(f) as w:
        for k in range(6):
            w.write({"t": 0.1 * k, "area": 1.0 + k, "perimeter": 2.0, "xc": k, "yc": 0, "vx": None, "vy": None,
                     "steps": 4 * k})
    with f.open("a") as fh:
        fh.write("0.6,7.0,2.0,6")  # a row cut short by a kill
    last = truncate_diagnostics(f, steps=12)
    d = read_diagnostics(f)
    np.testing.assert_array_equal(d["steps"], [0, 4, 8, 12])
    assert last["steps"] == 12 and last["xc"] == 3.0 and f.read_text().endswith("\n")


def test_rebuild_collections_lists_the_files_up_to_the_checkpoint(tmp_path):
    from fem_cell.io import PVDCollection, iter_pvd, rebuild_collections

    fields = tmp_path / "fields"
    fields.mkdir()
    times = [0.0, 0.25, 0.5]
    for k in range(5):  # outputs 3 and 4 came after the checkpoint
        (fields / f"psi_{k:04d}.vti").write_text("")
    c = PVDCollection(fields / "psi.pvd")
    c.add(0.5, fields / "psi_0002.vti")  # a collection that lost its first entries (a resume of an old version)
    c.add(0.75, fields / "psi_0003.vti")
    (fields / ".psi.tmp123.pvd").write_text("<half")
    counts = rebuild_collections(fields, times)
    assert counts == {"psi": 3}
    assert [(t, f.name) for t, f in iter_pvd(fields / "psi.pvd")] == [(0.0, "psi_0000.vti"), (0.25, "psi_0001.vti"),
                                                                       (0.5, "psi_0002.vti")]
    assert sorted(p.name for p in fields.iterdir()) == ["psi.pvd", "psi_0000.vti", "psi_0001.vti", "psi_0002.vti"]
