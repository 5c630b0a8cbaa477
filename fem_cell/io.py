"""Writers shared by every solver: diagnostics CSV, summary JSON, and ParaView files.

All writers flush as they go, so a run that stops leaves readable files:

* :class:`DiagnosticsWriter` -- one CSV row per diagnostic step, flushed each row;
* :func:`write_summary` -- JSON with the final state, settings and versions;
* :func:`write_polyline_vtu` -- a closed boundary polygon as VTK line segments;
* :func:`write_image_vti` -- grid fields (psi, ...) as VTK ImageData;
* :class:`PVDCollection` -- a ParaView ``.pvd`` time series, rewritten after each entry.

No VTK or DOLFINx is needed here: the files are plain XML.
"""

from __future__ import annotations

import base64
import csv
import json
import math
import platform
import struct
import sys
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

__all__ = [
    "DiagnosticsWriter",
    "read_diagnostics",
    "write_summary",
    "versions",
    "write_polyline_vtu",
    "write_image_vti",
    "PVDCollection",
]

BASE_COLUMNS = ("t", "area", "perimeter", "xc", "yc", "vx", "vy")


class DiagnosticsWriter:
    """CSV time series with the columns ``t, area, perimeter, xc, yc, vx, vy`` and extras.

    The header is fixed by the first row (base columns first, then the
    extra keys in the order given); later rows may omit keys (written empty)
    but not add new ones. Every row is flushed, so the file stays readable
    when a run stops.
    """

    def __init__(self, path: str | Path, append: bool = False):
        self.path = Path(path)
        self._columns: list[str] | None = None
        if append and self.path.exists():
            with self.path.open() as f:
                header = f.readline().strip()
            self._columns = header.split(",") if header else None
        self._file = self.path.open("a" if append else "w", newline="")
        self._writer = csv.writer(self._file)

    @property
    def columns(self) -> list[str] | None:
        return self._columns

    def write(self, row: Mapping[str, float]) -> None:
        """Append one row (a mapping of column name to number)."""
        if self._columns is None:
            extras = [k for k in row if k not in BASE_COLUMNS]
            self._columns = list(BASE_COLUMNS) + extras
            self._writer.writerow(self._columns)
        unknown = set(row) - set(self._columns)
        if unknown:
            raise ValueError(f"diagnostics row has columns {sorted(unknown)} not in the header {self._columns}")
        self._writer.writerow([_fmt(row.get(c)) for c in self._columns])
        self._file.flush()

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> "DiagnosticsWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return repr(float(v))


def read_diagnostics(path: str | Path) -> dict[str, np.ndarray]:
    """Read a diagnostics CSV into ``{column: array}`` (empty cells become NaN)."""
    with Path(path).open() as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = [r for r in reader if r]
    data = np.full((len(rows), len(header)), np.nan)
    for i, r in enumerate(rows):
        for j, v in enumerate(r):
            if v != "":
                data[i, j] = float(v)
    return {h: data[:, j] for j, h in enumerate(header)}


def versions() -> dict[str, str]:
    """Versions of fem_cell, Python, and the numerical stack that is loaded."""
    from . import __version__

    out = {"fem_cell": __version__, "python": platform.python_version()}
    for name in ("numpy", "scipy", "numba", "dolfinx", "gmsh", "skimage", "petsc4py"):
        mod = sys.modules.get(name)
        if mod is None and name == "dolfinx":
            # report DOLFINx even when the run did not need it, from its package metadata: importing it
            # (with PETSc) would cost a run that does not use it more than a second. The PyPI wheel
            # dolfinx-solver-* carries DOLFINx's version as its own.
            import importlib.metadata

            for dist in ("fenics-dolfinx", "dolfinx-solver-real", "dolfinx-solver-complex"):
                try:
                    out[name] = importlib.metadata.version(dist)
                    break
                except importlib.metadata.PackageNotFoundError:
                    continue
            else:
                try:  # imported in the order its installation needs
                    from .fe.dolfinx_compat import import_dolfinx

                    mod = import_dolfinx()
                except Exception:  # pragma: no cover - dolfinx missing or unsupported
                    mod = None
            if name in out:
                continue
        if mod is not None:
            out[name] = str(getattr(mod, "__version__", "?"))
    return out


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, (np.floating, float)):
        return float(v) if math.isfinite(float(v)) else None
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, Path):
        return str(v)
    return v


def write_summary(path: str | Path, summary: Mapping[str, Any]) -> Path:
    """Write ``summary`` as indented JSON (non-finite numbers become null)."""
    path = Path(path)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(_jsonable(dict(summary)), indent=2) + "\n")
    tmp.replace(path)  # atomic: a reader never sees half a file
    return path


def _b64(arr: np.ndarray) -> str:
    """VTK XML binary (base64) encoding: a UInt32 byte count header, then the data."""
    raw = np.ascontiguousarray(arr).tobytes()
    return base64.b64encode(struct.pack("<I", len(raw)) + raw).decode("ascii")


_VTK_TYPES = {np.dtype("float64"): "Float64", np.dtype("float32"): "Float32", np.dtype("int64"): "Int64",
              np.dtype("int32"): "Int32", np.dtype("uint8"): "UInt8"}


def _data_array(name: str, arr: np.ndarray, ncomp: int = 1) -> str:
    arr = np.asarray(arr)
    if arr.dtype not in _VTK_TYPES:
        arr = arr.astype(np.float64)
    return (f'<DataArray type="{_VTK_TYPES[arr.dtype]}" Name="{name}" NumberOfComponents="{ncomp}" '
            f'format="binary">{_b64(arr.astype(arr.dtype.newbyteorder("<")))}</DataArray>')


def _header(kind: str) -> str:
    return (f'<?xml version="1.0"?>\n<VTKFile type="{kind}" version="1.0" byte_order="LittleEndian" '
            f'header_type="UInt32">\n')


def write_polyline_vtu(path: str | Path, polygon: np.ndarray, point_data: Mapping[str, np.ndarray] | None = None,
                       closed: bool = True) -> Path:
    """Write a boundary polygon ``(N, 2)`` as a VTK UnstructuredGrid of line segments.

    One ``VTK_LINE`` cell per edge (vertex ``i`` to ``i + 1``, and the last
    to the first when ``closed``): meshio reads those as ``line`` cells,
    where it drops a ``VTK_POLY_LINE`` cell, and VTK/ParaView draws them the
    same way.

    Parameters
    ----------
    path : path
        Output ``.vtu`` file.
    polygon : numpy.ndarray
        Vertices, ``(N, 2)``.
    point_data : mapping, optional
        Per-vertex fields (``V_n``, ``|grad b|``, ...), each of length N.
    closed : bool
        Add the segment from the last vertex back to the first.
    """
    path = Path(path)
    pts = np.zeros((len(polygon), 3))
    pts[:, :2] = polygon
    n = len(pts)
    start = np.arange(n if closed else n - 1)
    conn = np.c_[start, (start + 1) % n].ravel()
    m = len(start)
    body = [_header("UnstructuredGrid"), "<UnstructuredGrid>\n",
            f'<Piece NumberOfPoints="{n}" NumberOfCells="{m}">\n',
            "<Points>", _data_array("Points", pts, 3), "</Points>\n", "<Cells>",
            _data_array("connectivity", conn.astype(np.int64)),
            _data_array("offsets", 2 * np.arange(1, m + 1, dtype=np.int64)),
            _data_array("types", np.full(m, 3, dtype=np.uint8)),  # VTK_LINE
            "</Cells>\n"]
    if point_data:
        body.append("<PointData>")
        for name, values in point_data.items():
            values = np.asarray(values, dtype=float)
            if values.shape[0] != n:
                raise ValueError(f"point_data[{name!r}] has {values.shape[0]} values for {n} points")
            body.append(_data_array(name, values))
        body.append("</PointData>\n")
    body.append("</Piece>\n</UnstructuredGrid>\n</VTKFile>\n")
    path.write_text("".join(body))
    return path


def write_image_vti(path: str | Path, origin: Sequence[float], spacing: float, fields: Mapping[str, np.ndarray]) -> Path:
    """Write ij-indexed grid fields ``a[i, j]`` at ``origin + (i, j) h`` as VTK ImageData.

    VTK stores x fastest, so each ``(nx, ny)`` array is written in Fortran
    order (``a.T.ravel()``).
    """
    path = Path(path)
    shapes = {np.asarray(a).shape for a in fields.values()}
    if len(shapes) != 1:
        raise ValueError(f"all grid fields must have one shape, got {shapes}")
    nx, ny = shapes.pop()
    extent = f"0 {nx - 1} 0 {ny - 1} 0 0"
    body = [_header("ImageData"),
            f'<ImageData WholeExtent="{extent}" Origin="{origin[0]!r} {origin[1]!r} 0" '
            f'Spacing="{spacing!r} {spacing!r} {spacing!r}">\n', f'<Piece Extent="{extent}">\n<PointData>']
    for name, a in fields.items():
        body.append(_data_array(name, np.asarray(a, dtype=float).T.ravel()))
    body.append("</PointData>\n</Piece>\n</ImageData>\n</VTKFile>\n")
    path.write_text("".join(body))
    return path


class PVDCollection:
    """A ParaView ``.pvd`` collection: (time, file) entries, rewritten after each :meth:`add`."""

    def __init__(self, path: str | Path, append: bool = False):
        self.path = Path(path)
        self.entries: list[tuple[float, str]] = []
        if append and self.path.exists():  # continue a collection (a resumed run)
            self.entries = [(t, f.relative_to(self.path.parent).as_posix()) for t, f in iter_pvd(self.path)]

    def add(self, t: float, file: str | Path) -> None:
        rel = Path(file).resolve().relative_to(self.path.resolve().parent)
        self.entries.append((float(t), rel.as_posix()))
        self._write()

    def _write(self) -> None:
        lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1">', "<Collection>"]
        lines += [f'<DataSet timestep="{t!r}" part="0" file="{f}"/>' for t, f in self.entries]
        lines += ["</Collection>", "</VTKFile>", ""]
        self.path.write_text("\n".join(lines))


def iter_pvd(path: str | Path) -> Iterable[tuple[float, Path]]:
    """Entries ``(t, file)`` of a ``.pvd`` collection (for tests and plots)."""
    import xml.etree.ElementTree as ET

    path = Path(path)
    for ds in ET.parse(path).getroot().iter("DataSet"):
        yield float(ds.get("timestep")), path.parent / ds.get("file")
