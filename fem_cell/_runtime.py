"""Runtime settings that every fem_cell process needs, set once, here.

Imported first by ``fem_cell/__init__.py``:

* ``OMP_NUM_THREADS=1``: the small serial solves (PETSc's LU behind the Newton
  steps, SuperLU, numpy's BLAS) must not oversubscribe the cores that several
  processes share.
* The caches of compiled code live in one folder, :func:`cache_root`: numba's
  kernels (``cache=True``) in ``numba/`` and the FFCx/DOLFINx forms in
  ``jit/``. It is ``$FEM_CELL_CACHE`` when set, else the checkout's ignored
  ``build/`` (a source tree), else ``~/.cache/fem_cell`` (``$XDG_CACHE_HOME``;
  an installed package). A folder that cannot be written is replaced by a
  temporary one for this process (one warning line: every kernel then
  compiles again in each process).
* A numba cache built by another numba version is emptied (one line): numba
  would not load it, and the stale files would stay.
* The form compiler's INFO chatter is silenced (logging at WARNING).
* DOLFINx's PyPI wheel gets its bootstrap (``import dolfinx_solver``) before anything loads MPI.

VTK (pyvista) must be imported before DOLFINx when both are used in one
process: the other order made every render abort with ``std::bad_alloc``.
:func:`fem_cell.fe.dolfinx_compat.import_dolfinx` takes care of that order.
"""

from __future__ import annotations

import atexit
import importlib
import importlib.metadata
import importlib.util
import logging
import os
import shutil
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

_REPO = Path(__file__).resolve().parent.parent


def _writable(path: Path) -> bool:
    """Whether ``path`` exists as a folder (created if needed) that this process can write a file in."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError:
        return False
    return True


def _user_cache() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "fem_cell"


def _choose_root() -> Path:
    """The cache folder (see the module's docstring), writable; warns once when it had to fall back."""
    env = os.environ.get("FEM_CELL_CACHE")
    if env:
        wanted, what = Path(env).expanduser(), f"FEM_CELL_CACHE={env}"
    elif (_REPO / "pyproject.toml").exists() and os.access(_REPO, os.W_OK):
        wanted, what = _REPO / "build", f"the checkout's cache folder {_REPO / 'build'}"
    else:
        wanted, what = _user_cache(), f"the cache folder {_user_cache()}"
    if _writable(wanted):
        return wanted
    tmp = Path(tempfile.mkdtemp(prefix="fem_cell-cache-"))
    atexit.register(shutil.rmtree, tmp, ignore_errors=True)
    sys.stderr.write(f"fem_cell: warning: {what} is not writable; kernels and forms are compiled for this process "
                     f"only (in {tmp}, removed at exit); set FEM_CELL_CACHE to a writable folder to keep them\n")
    return tmp


_ROOT = _choose_root()


def cache_root() -> Path:
    """The folder of the compiled-code caches (``numba/``, ``jit/``)."""
    return _ROOT


def cache_dir() -> Path:
    """Folder for the JIT-compiled forms (FFCx)."""
    return _ROOT / "jit"


def numba_cache_dir() -> Path:
    """Folder of numba's cached kernels (``NUMBA_CACHE_DIR``, unless the environment sets it)."""
    return Path(os.environ["NUMBA_CACHE_DIR"])


os.environ.setdefault("NUMBA_CACHE_DIR", str(_ROOT / "numba"))


def _check_numba_cache() -> None:
    """Empty this Python's part of the numba cache when another numba version built it, and say so.

    The stamp ``numba/fem_cell-pyXY.txt`` names the numba that filled the cache for Python X.Y (numba's
    own file names carry the Python version, so two Pythons can share the folder).
    """
    try:
        version = importlib.metadata.version("numba")
    except importlib.metadata.PackageNotFoundError:  # numba missing: the import of a kernel module says so
        return
    folder = numba_cache_dir()
    tag = f"py{sys.version_info.major}{sys.version_info.minor}"
    stamp = folder / f"fem_cell-{tag}.txt"
    try:
        old = stamp.read_text().strip() if stamp.is_file() else None
        if old == version:
            return
        stale = [*folder.rglob(f"*.{tag}.nbi"), *folder.rglob(f"*.{tag}.*.nbc")] if folder.is_dir() else []
        if stale and old is not None:
            sys.stderr.write(f"fem_cell: the kernel cache {folder} was built by numba {old}; emptied for numba "
                             f"{version}, whose first run compiles every kernel again (`fem-cell warmup` does it "
                             "ahead)\n")
            for p in stale:
                p.unlink(missing_ok=True)
        folder.mkdir(parents=True, exist_ok=True)
        stamp.write_text(version + "\n")
    except OSError:  # a NUMBA_CACHE_DIR of the environment that cannot be written: numba falls back on its own
        return


_check_numba_cache()

for _name in ("FFCX", "ffcx", "UFL", "ufl", "dolfinx"):
    logging.getLogger(_name).setLevel(logging.WARNING)

# DOLFINx's PyPI wheel (dolfinx-solver-*) must have its bootstrap imported before DOLFINx, mpi4py or petsc4py
# (it loads MPI first and refuses a second petsc4py); when it is installed, importing fem_cell does that.
if importlib.util.find_spec("dolfinx_solver") is not None:
    importlib.import_module("dolfinx_solver")
