"""The registry of time-dependent solvers: ``method.name`` of a scene -> the module that runs it.

Each module provides ``make_stepper(scene)`` (a :class:`fem_cell.timeloop.Stepper`) and
``load_stepper(scene, checkpoint)`` (the same, restored from a checkpoint). The scene's
``method.name`` choices, the CLI's ``--method`` and the studies all read this one table.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

from .errors import SceneError

if TYPE_CHECKING:  # pragma: no cover
    from .scene import Scene

__all__ = ["METHODS", "solver_module", "make_stepper", "load_stepper"]

#: Method name -> (module, one-line description).
METHODS: dict[str, tuple[str, str]] = {
    "fe": ("fem_cell.fe", "finite elements"),
    "fd": ("fem_cell.fd", "the paper's finite differences"),
}


def solver_module(method: str) -> ModuleType:
    """The module of ``method`` (a key of :data:`METHODS`).

    :class:`~fem_cell.errors.SceneError` (one line) when the method needs DOLFINx and it is not installed.
    """
    try:
        return importlib.import_module(METHODS[method][0])
    except ModuleNotFoundError as exc:
        if (exc.name or "").split(".")[0] != "dolfinx":
            raise
        raise SceneError(f"method.name = {method!r} needs DOLFINx, which is not installed (Debian: apt install "
                         "python3-dolfinx, or bash .ci/setup.sh); allowed without it: "
                         f"{', '.join(repr(m) for m in METHODS if m != method)}") from None


def make_stepper(scene: "Scene") -> Any:
    """The stepper of ``scene.method`` in its initial state."""
    return solver_module(scene.method).make_stepper(scene)


def load_stepper(scene: "Scene", path: str | Path) -> Any:
    """The stepper of ``scene.method`` restored from ``path`` (a checkpoint of ``save_state``)."""
    return solver_module(scene.method).load_stepper(scene, Path(path))
