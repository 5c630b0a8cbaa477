"""One source of defaults for fem_cell.traveling: the scene schema (and the CLI's options), walked by introspection.

Every keyword of every function, method and class in the package that is named like a setting (a ``[traveling]``
key, ``degree``/``curved`` of ``[method.fe]``, a :class:`TravelingSettings` field, or an option of
``fem-cell traveling``) defaults to what the scene schema (or the CLI) gives it, or to ``None`` (taken from the
settings). A caller that leaves such a keyword out then gets what a scene without it runs.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil

import pytest

import fem_cell.traveling as traveling
from fem_cell.cli import build_parser
from fem_cell.scene import SCHEMA, default, scene_from_dict
from fem_cell.traveling import TravelingSettings, settings_from_scene

#: Keyword name -> scene key: the ``[traveling]`` keys and the FE element.
SCENE_KEYS = {**{k: f"traveling.{k}" for k in SCHEMA["traveling"]}, "degree": "method.fe.degree",
              "curved": "method.fe.curved"}
#: Options of ``fem-cell traveling`` -> the keyword names that mean the same in the package.
CLI_KEYWORDS = {"mode": ("mode",), "stability_edges": ("stability_edges", "edges")}


def _modules():
    for info in pkgutil.walk_packages(traveling.__path__, prefix=f"{traveling.__name__}."):
        yield importlib.import_module(info.name)


def _functions():
    """``(where, function)`` for every function and method defined in the package (public or not)."""
    seen = set()
    for mod in [traveling, *_modules()]:
        for name, obj in vars(mod).items():
            if getattr(obj, "__module__", None) != mod.__name__ or id(obj) in seen:
                continue
            seen.add(id(obj))
            if inspect.isfunction(obj):
                yield f"{mod.__name__}.{name}", obj
            elif inspect.isclass(obj):
                for mname, meth in vars(obj).items():
                    fn = meth.__func__ if isinstance(meth, (staticmethod, classmethod)) else meth
                    if inspect.isfunction(fn):
                        yield f"{mod.__name__}.{name}.{mname}", fn


def _keyword_defaults():
    """``(where, name, default)`` of every parameter with a default."""
    for where, fn in _functions():
        for p in inspect.signature(fn).parameters.values():
            if p.default is not inspect.Parameter.empty:
                yield where, p.name, p.default


def _cli_defaults() -> dict:
    args = build_parser().parse_args(["traveling"])
    return {dest: getattr(args, dest) for dest in CLI_KEYWORDS}


def test_the_walk_finds_the_package():
    """The walk reaches every module and the keyword defaults of the solver's main entry points."""
    names = {where.rsplit(".", 1)[-1] for where, _ in _functions()}
    assert {"iterate", "solve_shape", "cosine_fit", "run_traveling", "settings_from_scene"} <= names, names
    assert sum(1 for _ in _keyword_defaults()) > 50


def test_settings_fields_are_the_schemas():
    """Every field of TravelingSettings that is a scene key has the schema's default; every scene key is one."""
    fields = {f.name: f for f in dataclasses.fields(TravelingSettings)}
    assert set(SCENE_KEYS) <= set(fields), sorted(set(SCENE_KEYS) - set(fields))
    for name, key in SCENE_KEYS.items():
        assert fields[name].default == default(key), (name, fields[name].default, default(key))


def test_every_scene_key_reaches_the_settings():
    """A scene with every [traveling] key (and the FE element) away from its default: the settings carry them."""
    values = {"n": 300, "m": 40, "mesh_size": 0.05, "adjust": 3.0, "iterations": 7, "tol": 1e-6, "mesher": "gmsh",
              "modes": 5, "damping": 0.5}
    assert set(values) == set(SCHEMA["traveling"]), "a [traveling] key has no value in this test"
    scene = scene_from_dict({"traveling": values, "method": {"fe": {"degree": 2, "curved": True}}},
                            source="<test>")
    st = settings_from_scene(scene, "fixed-point")
    for name, key in SCENE_KEYS.items():
        assert getattr(st, name) == scene[key] != default(key), name


@pytest.mark.parametrize("mode", ["paper", "fixed-point"])
def test_a_default_scene_gives_the_default_settings(mode):
    assert settings_from_scene(scene_from_dict({}, source="<test>"), mode) == TravelingSettings(mode=mode)


def test_keywords_named_like_a_setting_default_to_it():
    """No function, method or class of the package has a second default for a setting of the scene, of
    TravelingSettings or of the CLI; ``None`` (from the settings) is allowed."""
    fields = {f.name: f.default for f in dataclasses.fields(TravelingSettings)
              if f.default is not dataclasses.MISSING}
    cli = _cli_defaults()
    expected: dict[str, object] = {**fields, **{name: default(key) for name, key in SCENE_KEYS.items()}}
    for dest, names in CLI_KEYWORDS.items():
        expected.update(dict.fromkeys(names, cli[dest]))
    bad = [f"{where}({name}={value!r}): the setting's default is {expected[name]!r}"
           for where, name, value in _keyword_defaults()
           if name in expected and value is not None and value != expected[name]]
    assert not bad, "\n".join(bad)


def test_cli_defaults_are_the_packages():
    """``fem-cell traveling`` without options runs the settings' default mode."""
    assert _cli_defaults()["mode"] == TravelingSettings().mode
