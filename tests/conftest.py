"""Shared fixtures. ``import fem_cell`` first: it sets threads, caches and logging before numba/DOLFINx load.

Optional dependencies: a test module that cannot be imported because DOLFINx
or pyvista is missing is reported as skipped, with the reason and how to
install it (not as a collection error), and tests marked ``fenics`` are
skipped without DOLFINx. Any other import error is still an error.
``tests/test_optional_deps.py`` collects the suite with both hidden.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import fem_cell  # noqa: F401
from fem_cell.errors import DependencyError

REPO = Path(__file__).resolve().parent.parent
SCENES = REPO / "demos" / "scenes"
#: The checkout's gmsh geometries (the 0.11 leg runs these tests from the checkout against an installed package).
MESHES = REPO / "meshes"

#: Optional dependency -> why the tests skip without it and how to get it.
OPTIONAL = {
    "dolfinx": "needs DOLFINx (not installed; Debian: apt install python3-dolfinx, or bash .ci/setup.sh)",
    "pyvista": "needs pyvista (not installed; pip install -e .[demo], or bash .ci/setup.sh)",
}


#: The margin of a bound taken from a measured convergence table: the same computation on another gmsh or
#: DOLFINx version meets other meshes, whose errors differ from the table's by a part of the table's own scatter.
TABLE_MARGIN = 1.5


def table_bound(hs, errs, h: float, margin: float = TABLE_MARGIN) -> float:
    """A bound at ``h`` from a measured convergence table: the fitted model ``C h^p`` times its scatter and margin.

    ``C`` and ``p`` are the least-squares fit of ``log(err)`` against ``log(h)`` over the table (>= 3 levels);
    the scatter is the largest ratio of a table entry to the model, so that a table that is not yet asymptotic
    (or not monotone) gets a bound that covers every level of it.

    Parameters
    ----------
    hs, errs : sequences of float
        The table: levels and errors (> 0).
    h : float
        The level the bound is for.
    margin : float
        Multiplies the bound (:data:`TABLE_MARGIN`).
    """
    hs, errs = np.asarray(hs, dtype=float), np.asarray(errs, dtype=float)
    if len(hs) < 3 or len(hs) != len(errs) or np.any(errs <= 0):
        raise ValueError(f"table_bound: needs >= 3 levels of positive errors, got {list(hs)}, {list(errs)}")
    p, logc = np.polyfit(np.log(hs), np.log(errs), 1)
    model = np.exp(logc) * hs**p
    return float(margin * np.max(errs / model) * np.exp(logc) * h**p)


def _missing(name: str) -> bool:
    return importlib.util.find_spec(name) is None


class _OptionalDepsModule(pytest.Module):
    """A test module whose import failing for lack of an optional dependency is a skip with the reason."""

    def _getobj(self):
        try:
            return super()._getobj()
        except DependencyError as exc:  # fem_cell's own "DOLFINx not found": a skip when it is just missing
            if isinstance(exc.__cause__, ModuleNotFoundError) and _missing("dolfinx"):
                pytest.skip(f"{self.path.name}: {OPTIONAL['dolfinx']}", allow_module_level=True)
            raise
        except self.CollectError as exc:
            cause = exc.__cause__
            # fem_cell's own "DOLFINx not found" (DependencyError) carries the ModuleNotFoundError as its cause
            if isinstance(cause, DependencyError) and isinstance(cause.__cause__, ModuleNotFoundError):
                cause = cause.__cause__
            root = (getattr(cause, "name", None) or "").split(".")[0]
            if isinstance(cause, ModuleNotFoundError) and root in OPTIONAL:
                pytest.skip(f"{self.path.name}: {OPTIONAL[root]}", allow_module_level=True)
            raise


def pytest_pycollect_makemodule(module_path, parent):
    if module_path.name.startswith("test_"):
        return _OptionalDepsModule.from_parent(parent, path=module_path)
    return None


def pytest_collection_modifyitems(config, items):
    if not _missing("dolfinx"):
        return
    skip = pytest.mark.skip(reason=OPTIONAL["dolfinx"])
    for item in items:
        if "fenics" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def scenes_dir() -> Path:
    return SCENES


@pytest.fixture(scope="session")
def meshes_dir() -> Path:
    """The repository's ``meshes/`` folder of ``.geo`` files."""
    return MESHES


@pytest.fixture
def write_scene(tmp_path):
    """Write a scene file from text and return its path."""

    def _write(text: str, name: str = "scene.toml") -> Path:
        p = tmp_path / name
        p.write_text(text)
        return p

    return _write
