"""Runtime settings that every fem_cell process needs, set once, here.

Imported first by ``fem_cell/__init__.py``:

* ``OMP_NUM_THREADS=1``: the small serial solves (PETSc's LU behind the Newton
  steps, SuperLU, numpy's BLAS) must not oversubscribe the cores that several
  processes share.
* The FFCx/DOLFINx JIT cache lives in the project's ignored ``build/jit``
  (or ``$FEM_CELL_CACHE``) so that tests and CI do not write into ``~``.
* numba's compiled kernels are cached in ``build/numba``.
* The form compiler's INFO chatter is silenced (logging at WARNING).
* DOLFINx's PyPI wheel gets its bootstrap (``import dolfinx_solver``) before anything loads MPI.

VTK (pyvista) must be imported before DOLFINx when both are used in one
process: the other order made every render abort with ``std::bad_alloc``.
:func:`fem_cell.fe.dolfinx_compat.import_dolfinx` takes care of that order.
"""

from __future__ import annotations

import importlib
import importlib.util
import logging
import os
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

_REPO = Path(__file__).resolve().parent.parent


def cache_dir() -> Path:
    """Folder for JIT-compiled forms and numba caches."""
    env = os.environ.get("FEM_CELL_CACHE")
    if env:
        return Path(env)
    if (_REPO / "pyproject.toml").exists() and os.access(_REPO, os.W_OK):
        return _REPO / "build" / "jit"
    return Path.home() / ".cache" / "fem_cell" / "jit"


# numba's on-disk cache of compiled kernels (cache=True), beside the JIT cache.
os.environ.setdefault("NUMBA_CACHE_DIR", str(cache_dir().parent / "numba"))

for _name in ("FFCX", "ffcx", "UFL", "ufl", "dolfinx"):
    logging.getLogger(_name).setLevel(logging.WARNING)

# DOLFINx's PyPI wheel (dolfinx-solver-*) must have its bootstrap imported before DOLFINx, mpi4py or petsc4py
# (it loads MPI first and refuses a second petsc4py); when it is installed, importing fem_cell does that.
if importlib.util.find_spec("dolfinx_solver") is not None:
    importlib.import_module("dolfinx_solver")
