"""Sweep files: a base scene, fixed overrides and axes, expanded into points and validated.

A sweep file (TOML)::

    base = "circle.toml"        # a scene file, relative to the sweep file or absolute (default: the paper's)
    kind = "run"                # or "traveling" (the fixed point; `mode` may choose "paper")
    combine = "product"         # or "zip"
    [set]                       # fixed overrides, any scene key
    "time.T" = 1.5
    [axes]                      # scene key -> list of values
    "model.beta" = [2.5, 5.0, 10.0]
    "shape.kind" = ["circle", "ellipse"]

Everything is checked before any point runs, with the scene's own checks
(:mod:`fem_cell.scene`): an unknown key (with a did-you-mean), a bad value,
an empty axis, zip axes of unequal length, or a point whose scene is
invalid each raise one :class:`~fem_cell.errors.SceneError` line naming the
key or the point.
"""

from __future__ import annotations

import copy
import difflib
import itertools
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import SceneError
from ..scene import SCHEMA, Scene, _resolve, scene_from_dict, validate_for

__all__ = ["KINDS", "COMBINES", "SweepPoint", "Sweep", "load_sweep", "format_value"]

KINDS = ("run", "traveling")
COMBINES = ("product", "zip")
TRAVELING_MODES = ("fixed-point", "paper")
TOP_KEYS = ("base", "kind", "mode", "combine", "set", "axes")


@dataclass(frozen=True)
class SweepPoint:
    """One point of a sweep: its id, its axis values and its validated scene.

    Attributes
    ----------
    id : str
        Folder name under ``DIR/runs/``: the index and the axis values, e.g. ``003_beta=10.0``.
    values : dict
        ``{axis key: value}`` of this point, in axis order.
    raw : dict
        The nested scene dict (base file, then ``[set]``, then the axis values) the scene was built from.
    scene : Scene
        The validated scene.
    """

    id: str
    values: dict[str, Any]
    raw: dict
    scene: Scene


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: where it came from, what runs, and its points."""

    source: str
    kind: str
    mode: str
    combine: str
    base: str | None
    base_dir: str
    fixed: dict[str, Any]
    axes: dict[str, list]
    points: list[SweepPoint] = field(default_factory=list)

    @property
    def numeric_axes(self) -> list[str]:
        """Axes whose values are all numbers (the plots' x axes)."""
        return [k for k, vals in self.axes.items()
                if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals)]


def format_value(v: Any) -> str:
    """A value as written into results.csv and point ids: numbers by ``repr``, lists TOML-like."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(format_value(x) for x in v) + "]"
    return str(v)


def _did_you_mean(name: str, allowed: tuple[str, ...] | list[str]) -> str:
    hint = difflib.get_close_matches(name, list(allowed), n=1)
    return f"; did you mean '{hint[0]}'?" if hint else ""


def _flatten(table: dict, prefix: str = "") -> dict[str, Any]:
    """``{"model": {"beta": x}}`` and ``{"model.beta": x}`` both give ``{"model.beta": x}``."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        dotted = f"{prefix}.{k}" if prefix else k
        # a table is a section level unless the key it reaches is itself a scene key
        if isinstance(v, dict) and not _is_key(dotted):
            out.update(_flatten(v, dotted))
        else:
            out[dotted] = v
    return out


def _is_key(dotted: str) -> bool:
    sec, _, name = dotted.rpartition(".")
    return sec in SCHEMA and name in SCHEMA[sec]


def _nested(dotted: str, value: Any) -> dict:
    """``("method.fe.degree", 2)`` -> ``{"method": {"fe": {"degree": 2}}}``."""
    parts = dotted.split(".")
    node: dict = {}
    root = node
    for p in parts[:-1]:
        node = node.setdefault(p, {})
    node[parts[-1]] = value
    return root


def _assign(raw: dict, dotted: str, value: Any) -> None:
    parts = dotted.split(".")
    node = raw
    for p in parts[:-1]:
        nxt = node.setdefault(p, {})
        if not isinstance(nxt, dict):  # the base file has a value where a section is needed
            nxt = node[p] = {}
        node = nxt
    node[parts[-1]] = copy.deepcopy(value)


def _check_key(where: str, dotted: str, value: Any) -> None:
    """One key and value through the scene's own checks (unknown key with did-you-mean, type, bounds)."""
    if "." not in dotted:
        raise SceneError(f"{where} '{dotted}': expected a scene key 'section.key', e.g. 'model.beta'")
    _resolve(_nested(dotted, value), where)


def _slug(values: dict[str, Any]) -> str:
    """Short, filesystem-safe ``name=value`` parts of a point id (the last part of each key)."""
    names = [k.rsplit(".", 1)[-1] for k in values]
    parts = []
    for (key, v), short in zip(values.items(), names):
        name = short if names.count(short) == 1 else key
        parts.append(f"{name}={format_value(v)}")
    slug = re.sub(r"[^A-Za-z0-9._=+-]+", "", "_".join(parts).replace(" ", "").replace(",", "+"))
    return slug[:80]


def _read_toml(path: Path, what: str) -> dict:
    if not path.is_file():
        raise SceneError(f"{path}: {what} not found")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise SceneError(f"{path}: not a text (UTF-8) file") from None


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file and every one of its points.

    Parameters
    ----------
    path : str or pathlib.Path
        The sweep TOML file.

    Returns
    -------
    Sweep
        With ``points`` in order (product: the last axis varies fastest).

    Raises
    ------
    SceneError
        One line naming the key, the axis or the point that is wrong.
    """
    p = Path(path)
    src = str(p)
    spec = _read_toml(p, "sweep file")
    for k in spec:
        if k not in TOP_KEYS:
            raise SceneError(f"{src}: unknown key '{k}'{_did_you_mean(k, TOP_KEYS)} "
                             f"(allowed: {', '.join(TOP_KEYS)})")

    def choice(key: str, allowed: tuple[str, ...], default: str) -> str:
        v = spec.get(key, default)
        if v not in allowed:
            raise SceneError(f"{src}: {key} = {v!r}: allowed: {', '.join(map(repr, allowed))}")
        return v

    kind = choice("kind", KINDS, "run")
    combine = choice("combine", COMBINES, "product")
    if "mode" in spec and kind != "traveling":
        raise SceneError(f"{src}: mode = {spec['mode']!r}: only for kind = 'traveling'")
    mode = choice("mode", TRAVELING_MODES, "fixed-point") if kind == "traveling" else ""

    base_raw: dict = {}
    base_dir = p.parent.resolve()
    base = spec.get("base")
    if base is not None:
        if not isinstance(base, str):
            raise SceneError(f"{src}: base = {base!r}: expected a scene file path (a string)")
        bp = Path(base)
        if not bp.is_absolute():
            bp = p.parent / bp
        base_raw = _read_toml(bp, f"base scene (base = {base!r} in {src})")
        base_dir = bp.parent.resolve()
        base = str(bp.resolve())

    tables = {}
    for name in ("set", "axes"):
        t = spec.get(name, {})
        if not isinstance(t, dict):
            raise SceneError(f"{src}: '{name}' must be a table [{name}], got {type(t).__name__}")
        tables[name] = _flatten(t)
    fixed, axes = tables["set"], tables["axes"]
    for key, value in fixed.items():
        _check_key(f"{src}: [set]", key, value)
    for key, vals in axes.items():
        if not isinstance(vals, list):
            raise SceneError(f"{src}: [axes] '{key}' = {vals!r}: expected a list of values")
        if not vals:
            raise SceneError(f"{src}: [axes] '{key}' is empty: give at least one value")
        if key in fixed:
            raise SceneError(f"{src}: '{key}' is both in [set] and in [axes]: keep one")
        for i, v in enumerate(vals):
            _check_key(f"{src}: [axes] '{key}'[{i}]", key, v)
    if combine == "zip" and axes:
        lengths = {k: len(v) for k, v in axes.items()}
        if len(set(lengths.values())) > 1:
            raise SceneError(f"{src}: combine = 'zip' needs axes of equal length, got "
                             + ", ".join(f"'{k}': {n}" for k, n in lengths.items()))

    keys = list(axes)
    combos = (zip(*axes.values()) if combine == "zip" else itertools.product(*axes.values())) if keys else [()]
    combos = list(combos)
    width = max(3, len(str(len(combos) - 1)))
    sweep = Sweep(source=src, kind=kind, mode=mode, combine=combine, base=base, base_dir=str(base_dir),
                  fixed=fixed, axes=axes)
    seen: set[str] = set()
    for i, combo in enumerate(combos):
        values = dict(zip(keys, combo))
        pid = f"{i:0{width}d}" + (f"_{_slug(values)}" if values else "")
        if pid in seen:  # two points the slug cannot tell apart: the index alone still does
            pid = f"{i:0{width}d}"
        seen.add(pid)
        raw = copy.deepcopy(base_raw)
        for k, v in {**fixed, **values}.items():
            _assign(raw, k, v)
        where = f"{src}: point {pid} (" + ", ".join(f"{k} = {format_value(v)}" for k, v in values.items()) + ")"
        # what the point's run needs beyond the schema (mesh size, the traveling domain's terms), before any runs
        scene = validate_for(scene_from_dict(raw, source=where, base_dir=base_dir),
                             "sweep" if kind == "run" else "traveling")
        sweep.points.append(SweepPoint(pid, values, raw, scene))
    return sweep

