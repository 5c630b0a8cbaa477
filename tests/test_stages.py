"""The stage timer shared by the FE and FD steppers, and the one source of defaults and methods."""

from __future__ import annotations

import dataclasses
import inspect

import pytest

import fem_cell.stages as stages
from fem_cell.levelset.advect import SCHEMES
from fem_cell.levelset.contour import CONTOUR_RULES
from fem_cell.methods import METHODS
from fem_cell.model import ModelParams
from fem_cell.scene import SCHEMA, default, derived_Vd


def test_stage_timer_accumulates_per_stage(monkeypatch):
    """With a fake clock the totals are exact: two blocks of "a" (1 + 2 s), one of a new stage "c" (4 s)."""
    ticks = iter([0.0, 1.0, 10.0, 12.0, 20.0, 24.0])
    monkeypatch.setattr(stages.time, "perf_counter", lambda: next(ticks))
    timer = stages.StageTimer(("a", "b"))
    with timer("a"):
        pass
    with timer("a"):
        pass
    with timer("c"):
        pass
    assert timer.times() == {"a": 3.0, "b": 0.0, "c": 4.0}


def test_stage_timer_counts_a_block_that_raises(monkeypatch):
    ticks = iter([0.0, 0.5])
    monkeypatch.setattr(stages.time, "perf_counter", lambda: next(ticks))
    timer = stages.StageTimer()
    with pytest.raises(RuntimeError):
        with timer("x"):
            raise RuntimeError("stage failed")
    assert timer.times() == {"x": 0.5}


def test_defaults_come_from_the_schema():
    """ModelParams, TravelingSettings and ActinSolver take their defaults from SCHEMA (not copies)."""
    from fem_cell.fe.actin import ActinSolver, TIME_SCHEMES
    from fem_cell.traveling import TravelingSettings

    p = ModelParams()
    for name in ("b0", "beta", "C2", "gamma", "flux_form"):
        assert getattr(p, name) == SCHEMA["model"][name].default
    assert p.terms == tuple(SCHEMA["model"]["terms"].default)
    assert p.Vd == derived_Vd(p.beta) and ModelParams(beta=3.0).Vd == derived_Vd(3.0)
    st = TravelingSettings()
    for f in dataclasses.fields(st):
        if f.name in SCHEMA["traveling"]:
            assert getattr(st, f.name) == default(f"traveling.{f.name}"), f.name
    assert (st.degree, st.curved) == (default("method.fe.degree"), default("method.fe.curved"))
    sig = inspect.signature(ActinSolver).parameters
    for arg, key in (("degree", "degree"), ("scheme", "time_scheme"), ("rtol", "newton_rtol"),
                     ("max_it", "newton_max_it")):
        assert sig[arg].default == default(f"method.fe.{key}"), arg
    assert TIME_SCHEMES == SCHEMA["method.fe"]["time_scheme"].choices
    # the level-set kernels' rule names are the scene's choices
    assert set(SCHEMES) == set(SCHEMA["method.fe"]["transport"].choices)
    assert CONTOUR_RULES == SCHEMA["method.fe"]["contour"].choices


def test_one_registry_of_methods():
    from fem_cell.cli import build_parser

    assert SCHEMA["method"]["name"].choices == tuple(METHODS)
    run = build_parser()._subparsers._group_actions[0].choices["run"]
    method = next(a for a in run._actions if a.dest == "method")
    assert sorted(method.choices) == sorted(METHODS)
