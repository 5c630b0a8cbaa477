"""Scene files: one TOML file describes one run.

A scene has top-level keys (``accuracy``) and the sections ``[model]``, ``[shape]``,
``[grid]``, ``[time]``, ``[method]`` (with ``[method.fe]`` and ``[method.fd]``) and ``[output]``;
every key has a default, the paper's section 3 settings, so an empty file
is the paper's circle. :data:`~fem_cell.schema.SCHEMA` (:mod:`fem_cell.schema`,
re-exported here) is the single list of keys, types, bounds and defaults;
``fem-cell check`` prints the resolved scene.

Every problem with a scene raises :class:`~fem_cell.errors.SceneError` with
one line naming the file, the key (or the polygon file and line, or what gmsh
says of a ``.geo`` file) and what is allowed; the CLI prints it and exits with code 2.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import GeoFileError, SceneError
from .gmsh_geo import geo_boundary
from .model import ModelParams, traveling_domain_problem
from .schema import FLUX_FORMS, PAPER_B0, PAPER_H, PAPER_T, SCHEMA, TERMS, TOP, Key, default, derived_Vd
from .shapes import PolygonFileError, polygon_area, polygon_centroid, read_polygon_file, shape_polygon

__all__ = ["SCHEMA", "TERMS", "FLUX_FORMS", "Key", "PAPER_H", "PAPER_B0", "PAPER_T", "Scene", "default",
           "derived_Vd", "load_scene", "scene_from_dict", "parse_override", "to_toml", "validate_for",
           "check_fe_mesh_size", "COMMANDS"]

#: Default centres of the parametric shapes (the paper prints 1.5 into the peanut and petal).
DEFAULT_CENTER = {"circle": (0.0, 0.0), "ellipse": (0.0, 0.0), "peanut": (1.5, 1.5), "petal": (1.5, 1.5)}

#: Cells of margin a shape must keep from the grid edge (ENO stencil + a band).
FIT_MARGIN_CELLS = 3

#: The coarsest ``method.fe.mesh_size`` as a fraction of ``sqrt(area)`` of the initial shape: a quarter
#: puts about 14 boundary edges around a disk, below which the cell mesh does not resolve the cell.
MESH_SIZE_LIMIT = 0.25


def _where(source: str, key: str) -> str:
    return f"{source}: {key}"


def _typename(v: Any) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "a list",
            dict: "a table"}.get(type(v), type(v).__name__)


def _coerce(source: str, dotted: str, key: Key, value: Any) -> Any:
    """Check one value against its key and return it normalised."""
    where = _where(source, dotted)

    def fail(what: str) -> None:
        raise SceneError(f"{where} = {value!r}: {what}")

    if key.kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail(f"expected a number, got {_typename(value)}")
        value = float(value)
        if not math.isfinite(value):
            fail("must be finite")
    elif key.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            fail(f"expected an integer, got {_typename(value)}")
    elif key.kind == "bool":
        if not isinstance(value, bool):
            fail(f"expected true or false, got {_typename(value)}")
    elif key.kind in ("str", "path"):
        if not isinstance(value, str):
            fail(f"expected a string, got {_typename(value)}")
    elif key.kind == "floats":
        if not isinstance(value, list) or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
            fail(f"expected a list of {key.length} numbers")
        if key.length is not None and len(value) != key.length:
            fail(f"expected a list of {key.length} numbers, got {len(value)}")
        value = [float(v) for v in value]
        if not all(math.isfinite(v) for v in value):
            fail("numbers must be finite")
    elif key.kind == "numbers":
        if not isinstance(value, dict) or any(isinstance(v, bool) or not isinstance(v, (int, float))
                                               for v in value.values()):
            fail("expected a table of numbers, e.g. { R = 0.5 }")
        value = {str(k): float(v) for k, v in value.items()}
        if not all(math.isfinite(v) for v in value.values()):
            fail("numbers must be finite")
    elif key.kind == "strs":
        if not isinstance(value, list) or any(not isinstance(v, str) for v in value):
            fail("expected a list of strings")
        bad = [v for v in value if key.choices and v not in key.choices]
        if bad:
            fail(f"unknown entry {bad[0]!r}; allowed: {', '.join(map(repr, key.choices))}")
        if len(set(value)) != len(value):
            fail("entries must not repeat")
        return list(value)
    if key.choices is not None and key.kind != "strs" and value not in key.choices:
        fail(f"allowed: {', '.join(map(repr, key.choices))}")
    if key.check is not None and not key.check(value):
        fail(f"must be {key.allowed}")
    return value


def _unknown(source: str, section: str, name: str) -> SceneError:
    if section:
        candidates = list(SCHEMA[section]) + [s.split(".", 1)[1] for s in SCHEMA if s.startswith(section + ".")]
    else:
        candidates = list(SCHEMA[TOP]) + [s for s in SCHEMA if s and "." not in s]
    hint = difflib.get_close_matches(name, candidates, n=1)
    dotted = f"{section}.{name}" if section else name
    did = f"; did you mean '{hint[0]}'?" if hint else ""
    what = "keys" if section else "top-level keys and sections"
    listing = ", ".join(candidates)
    return SceneError(f"{source}: unknown key '{dotted}'{did} (allowed {what}"
                      f"{' in [' + section + ']' if section else ''}: {listing})")


def _resolve(raw: dict, source: str) -> dict[str, dict[str, Any]]:
    """Fill defaults, check every key, return ``{section: {key: value}}``."""
    out: dict[str, dict[str, Any]] = {sec: {} for sec in SCHEMA}
    for top, table in raw.items():
        if top in SCHEMA[TOP]:  # a top-level key, e.g. accuracy = 1e-4
            out[TOP][top] = _coerce(source, top, SCHEMA[TOP][top], table)
            continue
        if top not in SCHEMA or top == TOP:
            raise _unknown(source, "", top)
        if not isinstance(table, dict):
            raise SceneError(f"{source}: '{top}' must be a table [{top}], got {_typename(table)}")
        for name, value in table.items():
            if isinstance(value, dict) and f"{top}.{name}" in SCHEMA:
                for sub, v in value.items():
                    if sub not in SCHEMA[f"{top}.{name}"]:
                        raise _unknown(source, f"{top}.{name}", sub)
                    out[f"{top}.{name}"][sub] = _coerce(source, f"{top}.{name}.{sub}",
                                                        SCHEMA[f"{top}.{name}"][sub], v)
                continue
            if name not in SCHEMA[top]:
                raise _unknown(source, top, name)
            out[top][name] = _coerce(source, f"{top}.{name}", SCHEMA[top][name], value)
    for sec, keys in SCHEMA.items():
        for name, key in keys.items():
            out[sec].setdefault(name, copy.deepcopy(key.default))
    return out


@dataclass(frozen=True)
class Scene:
    """A validated scene: the resolved key values plus the objects built from them.

    Attributes
    ----------
    values : dict
        ``{section: {key: value}}`` with every default filled in and
        derived defaults (``Vd``, ``center``, ``output.every``) resolved.
    params : ModelParams
        The model parameters.
    polygon : numpy.ndarray
        The initial boundary, ``(N, 2)``, counter-clockwise, not repeated.
    source : str
        Where the scene came from (file path or ``"<dict>"``).
    """

    values: dict
    params: ModelParams
    polygon: np.ndarray
    source: str

    def __getitem__(self, dotted: str) -> Any:
        """``scene["grid.h"]``, ``scene["method.fe.degree"]``."""
        sec, _, name = dotted.rpartition(".")
        return self.values[sec][name]

    @property
    def method(self) -> str:
        return self.values["method"]["name"]

    @property
    def extent(self) -> tuple[float, float, float, float]:
        return tuple(self.values["grid"]["extent"])  # type: ignore[return-value]

    @property
    def h(self) -> float:
        return self.values["grid"]["h"]

    @property
    def T(self) -> float:
        return self.values["time"]["T"]

    @property
    def dt(self) -> float | None:
        return self.values["time"]["dt"]

    def grid_shape(self) -> tuple[int, int]:
        """Number of grid *nodes* ``(nx, ny)``: ``width/h + 1`` by ``height/h + 1``."""
        x0, x1, y0, y1 = self.extent
        return round((x1 - x0) / self.h) + 1, round((y1 - y0) / self.h) + 1

    def with_changes(self, **dotted: Any) -> "Scene":
        """A new validated scene with some keys changed: ``scene.with_changes(**{"grid.h": 0.05})``."""
        raw = copy.deepcopy(self.values)
        for k, v in dotted.items():
            sec, _, name = k.rpartition(".")
            raw.setdefault(sec, {})[name] = v
        return scene_from_dict(_nest(raw), source=self.source)

    def to_dict(self) -> dict:
        """Nested plain dict (TOML/JSON-ready) of the resolved scene."""
        return _nest(copy.deepcopy(self.values))


def _nest(flat: dict[str, dict[str, Any]]) -> dict:
    """``{"method.fe": {...}}`` -> ``{"method": {"fe": {...}}}``, dropping None values."""
    out: dict = {}
    for sec, table in flat.items():
        node = out
        for part in (sec.split(".") if sec != TOP else ()):
            node = node.setdefault(part, {})
        node.update({k: v for k, v in table.items() if v is not None})
    return out


def scene_from_dict(raw: dict, source: str = "<dict>", base_dir: Path | None = None) -> Scene:
    """Validate a nested dict (as read from TOML) and build a :class:`Scene`.

    Parameters
    ----------
    raw : dict
        The TOML content.
    source : str
        Name used in error messages.
    base_dir : pathlib.Path, optional
        Folder that relative polygon file paths are taken from (the scene
        file's folder); default the working directory.
    """
    values = _resolve(raw, source)
    model, shape, grid, time_ = values["model"], values["shape"], values["grid"], values["time"]

    if model["Vd"] is None:
        model["Vd"] = derived_Vd(model["beta"])
    params = ModelParams(b0=model["b0"], beta=model["beta"], Vd=model["Vd"], C2=model["C2"],
                         gamma=model["gamma"], terms=tuple(model["terms"]), flux_form=model["flux_form"])

    x0, x1, y0, y1 = grid["extent"]
    if not (x1 > x0 and y1 > y0):
        raise SceneError(f"{source}: grid.extent = {grid['extent']}: must be [xmin, xmax, ymin, ymax] "
                         "with xmax > xmin and ymax > ymin")
    h = grid["h"]
    for axis, width in (("x", x1 - x0), ("y", y1 - y0)):
        n = width / h
        if abs(n - round(n)) > 1e-6 * max(1.0, n) or round(n) < 8:
            raise SceneError(f"{source}: grid.h = {h!r}: must divide the {axis}-width {width:g} of grid.extent "
                             f"into a whole number (>= 8) of cells (width/h = {n:.6g}); try h = {width:g}/N")

    kind = shape["kind"]
    if kind == "polygon":
        if shape["file"] is None:
            raise SceneError(f"{source}: shape.file: required when shape.kind = 'polygon' "
                             "(a text file of 'x, y' lines)")
        path = Path(shape["file"])
        if not path.is_absolute():
            path = (base_dir or Path.cwd()) / path
        if path.suffix.lower() == ".geo":
            try:
                poly = geo_boundary(path, n=shape["n_points"], **(shape["params"] or {}))
            except GeoFileError as exc:
                raise SceneError(f"{source}: shape.file: {exc}") from None
        else:
            if shape["params"] is not None:
                raise SceneError(f"{source}: shape.params: only for a gmsh .geo shape.file (got {path.name})")
            try:
                poly = read_polygon_file(path)
            except PolygonFileError as exc:
                raise SceneError(f"{source}: shape.file: {exc}") from None
        if shape["center"] is not None:
            poly = poly + (np.asarray(shape["center"]) - polygon_centroid(poly))
        shape["file"] = str(path)
    else:
        if shape["params"] is not None:
            raise SceneError(f"{source}: shape.params: only for shape.kind = 'polygon' with a .geo shape.file")
        if shape["center"] is None:
            shape["center"] = list(DEFAULT_CENTER[kind])
        poly = shape_polygon(kind, tuple(shape["center"]), n=shape["n_points"],
                             radius=shape["radius"], a=shape["a"], b=shape["b"])

    margin = FIT_MARGIN_CELLS * h
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    if lo[0] < x0 + margin or hi[0] > x1 - margin or lo[1] < y0 + margin or hi[1] > y1 - margin:
        raise SceneError(
            f"{source}: shape: the {kind} spans x in [{lo[0]:.4g}, {hi[0]:.4g}], y in [{lo[1]:.4g}, {hi[1]:.4g}], "
            f"which does not fit inside grid.extent = {grid['extent']} with a margin of {FIT_MARGIN_CELLS} cells "
            f"({margin:.4g}); enlarge grid.extent or move shape.center"
        )

    if time_["dt"] is not None and time_["dt"] > time_["T"]:
        raise SceneError(f"{source}: time.dt = {time_['dt']!r}: must not exceed time.T = {time_['T']!r}")
    if values["output"]["every"] is None:
        values["output"]["every"] = time_["T"] / 10.0
    if values["method.fe"]["curved"] and values["method.fe"]["degree"] < 2:
        raise SceneError(f"{source}: method.fe.curved = true: needs method.fe.degree = 2 (got 1)")
    return Scene(values=values, params=params, polygon=poly, source=source)


#: What :func:`validate_for` knows how to check a scene for.
COMMANDS = ("run", "traveling", "study", "sweep")

#: Studies that solve the traveling domain (so their scene must allow one).
TRAVELING_STUDIES = ("long-time",)


def check_fe_mesh_size(scene: Scene) -> None:
    """:class:`SceneError` (one line) if ``method.fe.mesh_size`` is coarser than a quarter of ``sqrt(area)``.

    The one place of this check: :func:`validate_for` makes it before a run,
    and the FE stepper makes it for scenes built in code (studies, tests).

    Parameters
    ----------
    scene : Scene
        A scene checked against :data:`SCHEMA`.
    """
    area = abs(polygon_area(scene.polygon))
    size = scene["method.fe.mesh_size"]
    if size > MESH_SIZE_LIMIT * math.sqrt(area):
        raise SceneError(f"{scene.source}: method.fe.mesh_size = {size:g} is too coarse for a cell of area "
                         f"{area:.3g}: allowed: at most a quarter of sqrt(area), "
                         f"{MESH_SIZE_LIMIT * math.sqrt(area):.3g}")


def validate_for(scene: Scene, command: str, study: str | None = None) -> Scene:
    """Check what a command needs of a scene beyond the schema; :class:`SceneError` (one line) if not.

    The checks that the solvers would otherwise make mid-run (a traceback, or
    a failure after the set-up) are made here, before anything is computed:

    * ``run`` (and each point of a ``sweep``): with ``method.name = "fe"``,
      ``method.fe.mesh_size`` at most a quarter of ``sqrt(area)`` of the
      initial shape (a coarser mesh cannot resolve the cell);
    * ``traveling`` (and the studies that solve it): the ``curvature`` term
      with ``model.C2 > 0`` (the shape ODE is ``kappa = dphi/ds``) and the
      ``protrusion`` term.

    Parameters
    ----------
    scene : Scene
        A scene from :func:`load_scene` (already checked against :data:`SCHEMA`).
    command : str
        One of :data:`COMMANDS`.
    study : str, optional
        The study's name, for ``command = "study"``.

    Returns
    -------
    Scene
        ``scene``, unchanged (so that ``validate_for(load_scene(...), "run")`` reads in one line).
    """
    if command not in COMMANDS:
        raise ValueError(f"validate_for: command must be one of {COMMANDS}, got {command!r}")
    src, m = scene.source, scene.values["model"]
    if command in ("run", "sweep") and scene.method == "fe":
        check_fe_mesh_size(scene)
    if command == "traveling" or (command == "study" and study in TRAVELING_STUDIES):
        problem = traveling_domain_problem(m["terms"], m["C2"])
        if problem is not None:
            raise SceneError(f"{src}: {problem}")
    return scene


def load_scene(path: str | Path | None = None, overrides: list[str] | None = None) -> Scene:
    """Read, override and validate a scene file.

    Parameters
    ----------
    path : str or pathlib.Path, optional
        The TOML file; ``None`` gives the defaults (the paper's circle).
    overrides : list of str, optional
        ``"section.key=value"`` strings (the CLI's ``--set``); the value is
        read as a TOML value (``0.05``, ``true``, ``[1, 2]``, ``"fd"``), or
        as a bare string if it is not one.
    """
    raw: dict = {}
    source = "<defaults>"
    base = None
    if path is not None:
        p = Path(path)
        source = str(p)
        if not p.is_file():
            raise SceneError(f"{source}: scene file not found")
        try:
            raw = tomllib.loads(p.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise SceneError(f"{source}: not valid TOML: {exc}") from None
        except UnicodeDecodeError:
            raise SceneError(f"{source}: not a text (UTF-8) file") from None
        base = p.parent
    for item in overrides or []:
        dotted, value = parse_override(item)
        parts = dotted.split(".")
        node = raw
        for part in parts[:-1]:
            nxt = node.setdefault(part, {})
            if not isinstance(nxt, dict):
                raise SceneError(f"--set {item}: '{part}' is not a section")
            node = nxt
        node[parts[-1]] = value
    return scene_from_dict(raw, source=source if not overrides else f"{source} (with --set)", base_dir=base)


def parse_override(item: str) -> tuple[str, Any]:
    """Split ``"grid.h=0.05"`` into ``("grid.h", 0.05)``; the value is parsed as TOML."""
    if "=" not in item:
        raise SceneError(f"--set {item!r}: expected section.key=value, e.g. --set grid.h=0.05")
    key, _, text = item.partition("=")
    key = key.strip()
    if not key or ("." not in key and key not in SCHEMA[TOP]) or any(not p for p in key.split(".")):
        raise SceneError(f"--set {item!r}: expected section.key=value, e.g. --set grid.h=0.05")
    try:
        value = tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = text.strip()
    return key, value


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(type(v))


def to_toml(scene: Scene, comments: bool = True) -> str:
    """The resolved scene as TOML (what ``fem-cell check`` prints); round-trips through :func:`load_scene`."""
    lines = [f"# resolved scene from {scene.source}"]
    for sec, keys in SCHEMA.items():
        lines.append("")
        if sec != TOP:  # the top-level keys come first, before any table
            lines.append(f"[{sec}]")
        for name, key in keys.items():
            v = scene.values[sec][name]
            if v is None:
                lines.append(f"# {name} = (unset: {key.doc})")
                continue
            text = f"{name} = {_toml_value(v)}"
            if comments:
                text = f"{text:<44} # {key.doc}"
            lines.append(text)
    return "\n".join(lines) + "\n"


def options_from_section(cls: type, scene: "Scene", section: str) -> Any:
    """An options dataclass ``cls`` filled from the keys of one validated scene section (e.g. ``"method.fe"``).

    The scene has already checked types, choices and bounds; the dataclass's field names are the keys.
    """
    values = scene.values[section]
    return cls(**{f.name: values[f.name] for f in dataclasses.fields(cls)})
