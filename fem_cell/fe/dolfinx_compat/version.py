"""Which DOLFINx: the import in the order its installation needs, and the supported versions.

Imported first by the package (:mod:`fem_cell.fe.dolfinx_compat`): every other module of the adapter, and
every ``from dolfinx import ...`` elsewhere in fem_cell, comes after :func:`import_dolfinx` has run.
"""

from __future__ import annotations

import importlib
import importlib.util
import logging
import re

from ...errors import DependencyError

__all__ = ["SUPPORTED", "DOLFINX_VERSION", "V052", "check_version", "import_dolfinx", "dolfinx"]

log = logging.getLogger(__name__)

#: The DOLFINx releases fem_cell runs on, ``(major, minor)``; 0.5 means 0.5.2 or later 0.5.x.
SUPPORTED = ((0, 5), (0, 9), (0, 10), (0, 11))
_SUPPORTED_TEXT = "0.5.2-0.11"


def _parse_version(version: str) -> tuple[int, int, int]:
    m = re.match(r"(\d+)\.(\d+)(?:\.(\d+))?", version)
    if m is None:
        raise DependencyError(f"DOLFINx {version!r} found (not a version number); fem_cell supports "
                              f"{_SUPPORTED_TEXT}")
    return int(m[1]), int(m[2]), int(m[3] or 0)


def check_version(version: str) -> tuple[int, int]:
    """``(major, minor)`` of a supported DOLFINx version string, else :class:`DependencyError`.

    Raises
    ------
    DependencyError
        ``"DOLFINx X found; fem_cell supports 0.5.2-0.11"`` (exit code 2 in the CLI).
    """
    v = _parse_version(version)
    if v < (0, 5, 2) or v[:2] > SUPPORTED[-1]:
        raise DependencyError(f"DOLFINx {version} found; fem_cell supports {_SUPPORTED_TEXT}")
    if v[:2] not in SUPPORTED:
        raise DependencyError(f"DOLFINx {version} found; fem_cell supports {_SUPPORTED_TEXT} "
                              "(0.5.2, 0.9, 0.10 and 0.11; not 0.6-0.8)")
    return v[:2]


_dolfinx = None


def import_dolfinx(pyvista: bool | None = None):
    """Import and return the ``dolfinx`` module, in the order the installations need.

    * ``dolfinx_solver`` first when it is installed (the PyPI wheel: it loads
      ``mpi4py.MPI`` before any binding and refuses a second petsc4py);
    * pyvista (VTK) before DOLFINx: the other order made every pyvista render
      abort (``std::bad_alloc`` in ``std::regex``);
    * the version is checked before any submodule is imported.

    Parameters
    ----------
    pyvista : bool, optional
        Import pyvista first. ``None`` (default): when pyvista is installed.

    Raises
    ------
    DependencyError
        DOLFINx is missing, or its version is not supported.
    """
    global _dolfinx
    if _dolfinx is not None:
        return _dolfinx
    if importlib.util.find_spec("dolfinx_solver") is not None:
        importlib.import_module("dolfinx_solver")
    if pyvista is None:
        pyvista = importlib.util.find_spec("pyvista") is not None
    if pyvista:
        try:
            import pyvista as _pv  # noqa: F401
        except ImportError:  # pragma: no cover - a broken optional install
            log.debug("pyvista not importable; DOLFINx imported without it")
    try:
        import dolfinx
    except ImportError as exc:
        raise DependencyError(f"DOLFINx not found ({exc}); fem_cell supports {_SUPPORTED_TEXT}") from exc
    check_version(dolfinx.__version__)
    for sub in ("dolfinx.fem", "dolfinx.fem.petsc", "dolfinx.geometry", "dolfinx.mesh", "dolfinx.io",
                "dolfinx.plot"):
        importlib.import_module(sub)
    _dolfinx = dolfinx
    return _dolfinx


dolfinx = import_dolfinx()

#: ``(major, minor)`` of the installed DOLFINx.
DOLFINX_VERSION = check_version(dolfinx.__version__)
V052 = DOLFINX_VERSION == (0, 5)  # the old API: no basix.ufl, no compile_form/create_form

