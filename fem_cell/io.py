"""Writers shared by every solver: diagnostics CSV, summary JSON, and ParaView files.

All writers flush as they go, so a run that stops leaves readable files:

* :class:`DiagnosticsWriter` -- one CSV row per diagnostic step, flushed each row;
* :func:`write_summary` -- JSON with the final state, settings and versions;
* :func:`write_polyline_vtu` -- a closed boundary polygon as VTK line segments;
* :func:`write_image_vti` -- grid fields (psi, ...) as VTK ImageData;
* :class:`PVDCollection` -- a ParaView ``.pvd`` time series, rewritten after each entry;
* :func:`write_checkpoint`, :func:`read_checkpoint` -- a solver state as ``.npz``, the previous one kept;
* :func:`truncate_diagnostics`, :func:`rebuild_collections` -- a resumed run's files cut back to its checkpoint.

Whole files (summary, collections, field files, checkpoints) are written to a
temporary file in the same folder and renamed over the target
(:func:`atomic_write`): a run killed at any moment leaves either the old or
the new file, never half of one. A collection ``NAME.pvd`` lists the files
``NAME_NNNN.ext`` (NNNN the output index), which is what
:func:`rebuild_collections` relies on.

No VTK or DOLFINx is needed here: the files are plain XML.
"""

from __future__ import annotations

import base64
import contextlib
import csv
import io
import json
import logging
import math
import os
import platform
import re
import struct
import sys
import zipfile
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from .errors import CheckpointError

__all__ = [
    "DiagnosticsWriter",
    "read_diagnostics",
    "write_summary",
    "versions",
    "write_polyline_vtu",
    "write_image_vti",
    "PVDCollection",
    "atomic_write",
    "write_checkpoint",
    "read_checkpoint",
    "CheckpointError",
    "truncate_diagnostics",
    "rebuild_collections",
]

log = logging.getLogger(__name__)

BASE_COLUMNS = ("t", "area", "perimeter", "xc", "yc", "vx", "vy")


@contextlib.contextmanager
def atomic_write(path: str | Path, mode: str = "w", fsync: bool = False):
    """Open a temporary file beside ``path``; on success rename it over ``path`` (atomic on POSIX).

    Yields the temporary path (``mode=None``: the caller writes it) or an
    open file. On an exception the temporary file is removed and ``path``
    is left as it was.
    """
    path = Path(path)
    # the suffix is kept last so that writers that add one (numpy's .npz) write this very name
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}{path.suffix}")
    try:
        if mode is None:
            yield tmp
        else:
            with open(tmp, mode) as f:
                yield f
                if fsync:
                    f.flush()
                    os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _write_text(path: Path, text: str) -> None:
    with atomic_write(path) as f:
        f.write(text)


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
    _write_text(path, json.dumps(_jsonable(dict(summary)), indent=2) + "\n")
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
    _write_text(path, "".join(body))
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
    _write_text(path, "".join(body))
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
        _write_text(self.path, "\n".join(lines))


def iter_pvd(path: str | Path) -> Iterable[tuple[float, Path]]:
    """Entries ``(t, file)`` of a ``.pvd`` collection (for tests and plots)."""
    import xml.etree.ElementTree as ET

    path = Path(path)
    for ds in ET.parse(path).getroot().iter("DataSet"):
        yield float(ds.get("timestep")), path.parent / ds.get("file")


# --- checkpoints and resuming ------------------------------------------------------------------------------------

#: The checkpoint before the last one, kept so that a damaged last one still leaves a state to resume from.
PREVIOUS_SUFFIX = "_prev"


def previous_checkpoint(path: str | Path) -> Path:
    """Where the checkpoint before ``path`` is kept: ``checkpoint.npz`` -> ``checkpoint_prev.npz``."""
    path = Path(path)
    return path.with_name(path.stem + PREVIOUS_SUFFIX + path.suffix)


def write_checkpoint(path: str | Path, save: Any, extra: Mapping[str, Any] | None = None) -> Path:
    """Write a checkpoint atomically and keep the one it replaces as :func:`previous_checkpoint`.

    Parameters
    ----------
    path : path
        The checkpoint, ``.npz``.
    save : callable
        ``save(tmp_path)`` writes the solver's state as ``.npz`` (a stepper's
        ``save_state``).
    extra : mapping, optional
        Arrays added to the same file (the time loop's own state).
    """
    path = Path(path)
    with atomic_write(path, mode=None) as tmp:
        save(tmp)
        if extra:
            with zipfile.ZipFile(tmp, "a") as z:
                for k, v in extra.items():
                    buf = io.BytesIO()
                    np.lib.format.write_array(buf, np.asarray(v), allow_pickle=False)
                    z.writestr(f"{k}.npy", buf.getvalue())
        with open(tmp, "rb+") as f:  # on disk before it replaces the old one
            os.fsync(f.fileno())
        if path.exists():
            os.replace(path, previous_checkpoint(path))
    return path


def read_checkpoint(path: str | Path) -> dict[str, np.ndarray]:
    """Every array of a checkpoint, read and CRC-checked; :class:`CheckpointError` if it is not whole."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such file")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError) as exc:
        raise CheckpointError(f"{path}: unreadable ({type(exc).__name__}: {exc})") from None
    missing = {"t", "steps"} - set(data)
    if missing:
        raise CheckpointError(f"{path}: not a fem_cell checkpoint (no {', '.join(sorted(missing))})")
    return data


def find_checkpoint(out_dir: str | Path, name: str = "checkpoint.npz") -> tuple[Path, dict[str, np.ndarray]]:
    """The checkpoint to resume ``out_dir`` from: the last one, or the previous one (with a warning) if the
    last is damaged. :class:`CheckpointError` (one line) when neither is readable."""
    path = Path(out_dir) / name
    prev = previous_checkpoint(path)
    try:
        return path, read_checkpoint(path)
    except CheckpointError as exc:
        if not prev.is_file():
            if not path.exists():
                raise CheckpointError(f"{out_dir}: no {name} there to resume from") from None
            raise CheckpointError(f"{exc}; and there is no previous checkpoint {prev.name}") from None
        try:
            data = read_checkpoint(prev)
        except CheckpointError as exc2:
            raise CheckpointError(f"{exc}; the previous checkpoint too: {exc2}") from None
        log.warning("%s; resuming from the previous checkpoint %s (t = %.6g)", exc, prev.name, float(data["t"]))
        return prev, data


def truncate_diagnostics(path: str | Path, steps: int) -> dict[str, float] | None:
    """Cut ``diagnostics.csv`` back to the rows of steps ``<= steps`` (a resumed run's checkpoint).

    Rows written after the checkpoint, and a last row cut short by a kill
    (no line end, or the wrong number of fields), are dropped; the file is
    rewritten atomically. Returns the last row kept (``{column: value}``,
    empty cells NaN), or ``None`` if none is left.
    """
    path = Path(path)
    if not path.is_file():
        return None
    text = path.read_text()
    lines = text.split("\n")
    if not lines or not lines[0]:
        return None
    header = next(csv.reader([lines[0]]))
    if "steps" not in header:
        raise CheckpointError(f"{path}: no 'steps' column to match the checkpoint with")
    js = header.index("steps")
    keep, last = [lines[0]], None
    for line in lines[1:-1]:  # the piece after the last line end is incomplete (or empty)
        fields = next(csv.reader([line])) if line else []
        if len(fields) != len(header):
            continue
        try:
            values = [float(v) if v != "" else math.nan for v in fields]
        except ValueError:
            continue
        if values[js] <= steps:
            keep.append(line)
            last = dict(zip(header, values))
    _write_text(path, "\n".join(keep) + "\n")
    if last is not None:
        last["steps"] = int(last["steps"])
    return last


_INDEXED = re.compile(r"^(?P<name>.+)_(?P<index>\d{4,})\.(?P<ext>[A-Za-z0-9]+)$")


def rebuild_collections(fields_dir: str | Path, times: Sequence[float],
                        locations: Mapping[str, Path] | None = None) -> dict[str, int]:
    """Rewrite every collection of a resumed run from the field files on disk up to its checkpoint.

    ``times`` are the output times up to the checkpoint. A collection
    ``NAME.pvd`` (in ``fields_dir``, or where ``locations[NAME]`` says)
    keeps its entries at those times whose files exist, and gains the files
    ``NAME_NNNN.ext`` of ``fields_dir`` with ``NNNN < len(times)`` that it
    lacks (at ``times[NNNN]``). Files written after the checkpoint (an
    index ``>= len(times)``, or an entry at a later time) are deleted: the
    resumed run writes them again. So are temporary files a kill left.

    Returns
    -------
    dict
        ``{collection name: number of entries}``.
    """
    import xml.etree.ElementTree as ET

    fields_dir = Path(fields_dir)
    locations = {k: Path(v) for k, v in (locations or {}).items()}
    known = {float(t) for t in times}
    for dirpath in {fields_dir, *(p.parent for p in locations.values())}:
        for f in dirpath.glob(".*.tmp*"):
            f.unlink()
    names = {p.stem for p in fields_dir.glob("*.pvd")} | {n for n, p in locations.items() if p.exists()}
    indexed: dict[str, list[tuple[int, Path]]] = {}
    for f in sorted(fields_dir.iterdir()):
        m = _INDEXED.match(f.name)
        if m is None or f.suffix == ".pvd" or not f.is_file():
            continue
        i = int(m["index"])
        if i >= len(times):
            f.unlink()
            continue
        indexed.setdefault(m["name"], []).append((i, f))
    counts = {}
    for name in sorted(names | set(indexed)):
        pvd = PVDCollection(locations.get(name, fields_dir / f"{name}.pvd"))
        entries: dict[Path, float] = {}
        if pvd.path.exists():
            try:
                old = list(iter_pvd(pvd.path))
            except ET.ParseError:
                log.warning("%s: unreadable; rebuilt from the indexed files only", pvd.path)
                old = []
            for t, f in old:
                if t in known and f.exists():
                    entries[f.resolve()] = t
                elif t not in known and f.is_file():
                    f.unlink()
        for i, f in indexed.get(name, []):
            entries.setdefault(f.resolve(), float(times[i]))
        base = pvd.path.resolve().parent
        pvd.entries = [(t, f.relative_to(base).as_posix()) for f, t in sorted(entries.items(), key=lambda e: (e[1],
                                                                                                             str(e[0])))]
        pvd._write()
        counts[name] = len(pvd.entries)
    return counts
