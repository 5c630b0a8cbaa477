"""One source of defaults: every option class and keyword argument of fem_cell that is a scene setting takes its
default from the scene schema (:data:`fem_cell.schema.SCHEMA`), or has none.

Walks every module of the package (:func:`pkgutil.walk_packages`), every public function, class and method in
it (:func:`inspect.signature`, dataclass fields), and compares each keyword default that :data:`KEYS` names a
scene key for with that key's default. So that a new keyword cannot slip past, a string default that is one
of the choices of a ``method`` key must be named in :data:`KEYS` or :data:`NOT_SETTINGS` (with the reason).
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil

import pytest

import fem_cell
from fem_cell.scene import FLUX_FORMS, SCHEMA, default

#: Modules left out: exact and reference solutions (their defaults are the parameters of one test case,
#: e.g. the shrinking disk's b0 = 0.1, not of the model), and the command line (it reads the schema).
SKIP_MODULES = ("fem_cell.fe.exact", "fem_cell.levelset.exact", "fem_cell.fd.reference", "fem_cell.cli")

#: Keyword -> scene key wherever the keyword appears (the name says which setting it is).
BY_NAME = {
    "transport": "method.fe.transport",
    "curvature_order": "method.fe.curvature_order",
    "mesh_motion": "method.fe.mesh_motion",
    "coupling": "method.fe.coupling",
    "reinit_area": "method.fe.reinit_area",
    "transfer_rule": "method.fe.transfer",
    "time_scheme": "method.fe.time_scheme",
    "newton_rtol": "method.fe.newton_rtol",
    "newton_max_it": "method.fe.newton_max_it",
    "ghost": "method.fd.ghost",
    "theta_min": "method.fd.theta_min",
    "gradb_outside": "method.fd.gradb_outside",
    "extension_band": "method.fd.extension_band",
    "interpolation": "method.fe.extension",
    "n_points": "shape.n_points",
}

#: ``module.qualname`` -> {keyword: scene key} where the keyword's name alone does not say it.
KEYS = {
    "fem_cell.fe.actin.ActinSolver": {"degree": "method.fe.degree", "scheme": "method.fe.time_scheme",
                                      "rtol": "method.fe.newton_rtol", "max_it": "method.fe.newton_max_it",
                                      "outside": "method.fe.outside"},
    "fem_cell.fe.actin.solve_steady": {"degree": "method.fe.degree", "rtol": "method.fe.newton_rtol",
                                       "max_it": "method.fe.newton_max_it"},
    "fem_cell.fe.transfer.transfer": {"outside": "method.fe.outside", "rule": "method.fe.transfer"},
    "fem_cell.fe.boundary.cell_contour": {"rule": "method.fe.contour"},
    "fem_cell.fe.motion.LevelSetMotion": {"extension": "method.fe.extension"},
    "fem_cell.fe.motion.LevelSetMotion.reinit": {"area": "method.fe.reinit_area"},
    "fem_cell.fe.verify.steady_disk_errors": {"degree": "method.fe.degree"},
    "fem_cell.fe.verify.moving_disk_errors": {"degree": "method.fe.degree", "scheme": "method.fe.time_scheme",
                                              "outside": "method.fe.outside", "transfer": "method.fe.transfer"},
    "fem_cell.fe.verify.flux_free_circle_errors": {"cfl": "method.fe.cfl"},
    "fem_cell.fe.verify.flux_free_circle_dt": {"reinit_every": "method.fe.reinit_every"},
    "fem_cell.levelset.advect.godunov_norm": {"scheme": "method.fe.transport"},
    "fem_cell.levelset.advect.normal_rhs": {"scheme": "method.fe.transport"},
    "fem_cell.levelset.advect.advect_normal": {"scheme": "method.fe.transport"},
    "fem_cell.levelset.curvature_si.kappa_grad_norm": {"order": "method.fe.curvature_order"},
    "fem_cell.levelset.curvature_si.SemiImplicitCurvature": {"order": "method.fe.curvature_order"},
    "fem_cell.levelset.reinit.reinitialize": {"band": "method.fd.reinit_band"},
    "fem_cell.fd.gradb.grad_b_forward": {"outside": "method.fd.gradb_outside", "band": "method.fd.extension_band"},
    "fem_cell.shapes.shape_polygon": {"n": "shape.n_points", "radius": "shape.radius", "a": "shape.a",
                                      "b": "shape.b"},
    "fem_cell.shapes.parametric": {"radius": "shape.radius", "a": "shape.a", "b": "shape.b"},
    "fem_cell.gmsh_geo.geo_boundary": {"n": "shape.n_points"},
    "fem_cell.model.ModelParams": {"b0": "model.b0", "beta": "model.beta", "C2": "model.C2",
                                   "gamma": "model.gamma", "terms": "model.terms", "flux_form": "model.flux_form"},
}

#: Keywords named like a setting, or with a default among a setting's choices, that are not one (why), by the
#: qualified name of the function or of a module or class it is in.
NOT_SETTINGS = {
    "fem_cell.traveling": {"mode"},  # the traveling solver's --mode ("paper", "fixed-point"): a command-line choice
    "fem_cell.levelset.window.shift_array": {"fill"},  # how shifted-in nodes are filled ("linear": extrapolated)
    "fem_cell.levelset.advect.cfl_dt": {"cfl"},  # the ENO2 + Heun stability limit the helper is for
    "fem_cell.levelset.reinit.reinitialize": {"cfl"},  # the pseudo-time CFL of the reinitialisation
    "fem_cell.fe.meshing.gmsh_triangulate": {"boundary"},  # how the polygon reaches gmsh ("discrete", "geo")
}

#: The diffusion factor f of ``flux_form`` (its keyword in the b solvers' helpers).
DIFFUSION_FACTOR = {"diffusion_factor", "f"}


def _members():
    """``(qualified name, callable)`` of every public function, class and method of fem_cell, once each."""
    seen = set()
    for info in pkgutil.walk_packages(fem_cell.__path__, "fem_cell."):
        if info.name.startswith(SKIP_MODULES):
            continue
        try:
            mod = importlib.import_module(info.name)
        except ModuleNotFoundError as exc:  # DOLFINx missing: its modules are walked where it is installed
            if (exc.name or "").split(".")[0] in ("dolfinx", "ufl", "basix", "petsc4py"):
                continue
            raise
        for name, obj in vars(mod).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != info.name or id(obj) in seen:
                continue
            seen.add(id(obj))
            if inspect.isfunction(obj):
                yield f"{info.name}.{name}", obj
            elif inspect.isclass(obj):
                yield f"{info.name}.{name}", obj
                for attr, member in vars(obj).items():  # the class's own signature is its __init__'s
                    func = member.__func__ if isinstance(member, (classmethod, staticmethod)) else member
                    if inspect.isfunction(func) and not attr.startswith("_"):
                        yield f"{info.name}.{name}.{attr}", func


def _keyword_defaults():
    """``(qualified name, keyword, default)`` of every keyword with a default."""
    for qual, obj in _members():
        if dataclasses.is_dataclass(obj):
            for f in dataclasses.fields(obj):
                if f.default is not dataclasses.MISSING:
                    yield qual, f.name, f.default
            continue
        try:
            sig = inspect.signature(obj)
        except (TypeError, ValueError):
            continue
        for p in sig.parameters.values():
            if p.default is not inspect.Parameter.empty:
                yield qual, p.name, p.default


def _not_setting(qual: str, name: str) -> bool:
    return any(name in names for where, names in NOT_SETTINGS.items() if qual == where or qual.startswith(where + "."))


def _same(value, expected) -> bool:
    if isinstance(expected, list):
        expected = tuple(expected)
    if isinstance(value, list):
        value = tuple(value)
    return type(value) is type(expected) and value == expected


def test_every_keyword_that_is_a_setting_has_the_schema_default():
    method_choices = {str(c) for sec in ("method.fe", "method.fd") for k in SCHEMA[sec].values()
                      for c in (k.choices or ()) if isinstance(c, str)}
    wrong, unnamed, checked = [], [], 0
    for qual, name, value in _keyword_defaults():
        key = KEYS.get(qual, {}).get(name) or (BY_NAME.get(name) if not _not_setting(qual, name) else None)
        if key is not None:
            checked += 1
            expected = default(key)
            if value is not None and not _same(value, expected):
                wrong.append(f"{qual}({name}={value!r}): the schema's {key} is {expected!r}")
        elif name in DIFFUSION_FACTOR and isinstance(value, float):
            checked += 1
            expected = FLUX_FORMS[default("model.flux_form")]
            if value != expected:
                wrong.append(f"{qual}({name}={value!r}): model.flux_form's factor is {expected!r}")
        elif isinstance(value, str) and value in method_choices and not _not_setting(qual, name):
            unnamed.append(f"{qual}({name}={value!r})")
    assert checked > 40, f"only {checked} keywords compared: the walk lost modules"
    assert not wrong, "keyword defaults that differ from the scene schema:\n" + "\n".join(wrong)
    assert not unnamed, ("string defaults among a method key's choices, neither a setting in KEYS / BY_NAME nor "
                         "in NOT_SETTINGS:\n" + "\n".join(unnamed))


def _options_classes():
    from fem_cell.fd.stepper import FDOptions

    out = [(FDOptions, "method.fd")]
    try:
        from fem_cell.fe.stepper import FEOptions
    except ModuleNotFoundError:  # no DOLFINx
        return out
    return out + [(FEOptions, "method.fe")]


@pytest.mark.parametrize("cls, section", _options_classes(), ids=lambda x: getattr(x, "__name__", x))
def test_option_classes_are_their_schema_section_without_defaults_of_their_own(cls, section):
    fields = dataclasses.fields(cls)
    assert {f.name for f in fields} == set(SCHEMA[section]), f"{cls.__name__} and [{section}] have other keys"
    own = [f.name for f in fields if f.default is not dataclasses.MISSING
           or f.default_factory is not dataclasses.MISSING]
    assert not own, f"{cls.__name__} has defaults of its own for {own}: they come from the schema via from_scene"


def test_model_params_defaults_are_the_schema_model_section():
    from fem_cell.model import ModelParams
    from fem_cell.scene import derived_Vd

    p = ModelParams()
    for name in ("b0", "beta", "C2", "gamma", "flux_form"):
        assert getattr(p, name) == default(f"model.{name}"), name
    assert p.terms == tuple(default("model.terms")) and p.Vd == derived_Vd(p.beta)
