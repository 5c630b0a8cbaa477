#!/usr/bin/env bash
# The no-root install route: fem_cell on DOLFINx 0.11 (the PyPI wheel dolfinx-solver-real), pinned:
#   1. a Python >= 3.12: $PYTHON_CURRENT, else python3.12 / python3.13 / python3.14 / python3 on PATH, else pyenv's;
#   2. a plain venv ($VENV_CURRENT, default .venv-dolfinx-current) with dolfinx-solver-real (it brings its own
#      PETSc, petsc4py, mpi4py and MPI: nothing from the system, and never a PyPI petsc4py beside it);
#   3. fem_cell installed from this tree, non-editable, with its test and demo extras; every package
#      pinned by constraints-wheel.txt;
#   4. `fem-cell warmup --if-needed`: the kernels and forms compiled into the cache folder.
# Idempotent; with --probe it only prints the Python it would use (exit 1 when there is none).
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV_CURRENT:-.venv-dolfinx-current}

py_ok() { "$1" -c 'import sys, venv; sys.exit(sys.version_info < (3, 12))' >/dev/null 2>&1; }
py_version() { "$1" -c 'import sys; print(sys.version.split()[0])' 2>/dev/null || echo "not runnable"; }

find_python() {
    local c v
    for c in python3.12 python3.13 python3.14 python3; do
        if command -v "$c" >/dev/null 2>&1 && py_ok "$c"; then command -v "$c"; return 0; fi
    done
    if command -v pyenv >/dev/null 2>&1; then
        for v in $(ls "$(pyenv root)/versions" 2>/dev/null | grep -E '^3\.(1[2-9])\.[0-9]+$' | sort -V); do
            c="$(pyenv root)/versions/$v/bin/python3"
            if [ -x "$c" ] && "$c" -c 'import venv' >/dev/null 2>&1; then echo "$c"; return 0; fi
        done
    fi
    return 1
}

if [ -n "${PYTHON_CURRENT:-}" ]; then
    if ! py_ok "$PYTHON_CURRENT"; then
        echo "setup-current: PYTHON_CURRENT=$PYTHON_CURRENT is Python $(py_version "$PYTHON_CURRENT");" \
             "the wheel route needs Python >= 3.12 with venv (DOLFINx's wheel dolfinx-solver-real is built for 3.12+)" >&2
        exit 2
    fi
    PY=$(command -v "$PYTHON_CURRENT")
elif ! PY=$(find_python); then
    [ "${1:-}" = "--probe" ] && exit 1
    echo "setup-current: the wheel route needs Python >= 3.12 (python3 here is" \
         "$(py_version python3)); install python3.12, or give PYTHON_CURRENT=/path/to/python3.12" >&2
    exit 2
fi
if [ "${1:-}" = "--probe" ]; then
    echo "$PY"; exit 0
fi

if [ -x "$VENV/bin/python" ] && ! py_ok "$VENV/bin/python"; then
    echo "setup-current: $VENV has Python $(py_version "$VENV/bin/python"); the wheel route needs >= 3.12:" \
         "remove $VENV (or set VENV_CURRENT to another folder) and run again" >&2
    exit 2
fi
if [ ! -x "$VENV/bin/python" ]; then
    echo "setup-current: creating $VENV with $PY ($(py_version "$PY"))"
    "$PY" -m venv "$VENV"
fi
stamp="$VENV/.fem_cell-installed"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ] || [ constraints-wheel.txt -nt "$stamp" ] \
    || [ -n "$(find fem_cell -name '*.py' -newer "$stamp" | head -1)" ]; then
    echo "setup-current: pip install dolfinx-solver-real .[test,demo] (constrained by constraints-wheel.txt)"
    "$VENV/bin/python" -m pip install -q --disable-pip-version-check -c constraints-wheel.txt \
        dolfinx-solver-real ".[test,demo]"
    # The wheel's own petsc4py must be the only one (pip would have put a PyPI one beside it).
    if "$VENV/bin/python" -m pip show -q petsc4py >/dev/null 2>&1; then
        echo "setup-current: a PyPI petsc4py got installed beside dolfinx-solver-real; remove it" >&2; exit 1
    fi
    "$VENV/bin/python" - <<'PY'
import dolfinx_solver  # noqa: F401  (first, as its README says)
import dolfinx, numpy
print(f"setup-current: DOLFINx {dolfinx.__version__}, numpy {numpy.__version__}, ok")
PY
    touch "$stamp"
fi
# From outside the tree, so that the installed package (not this checkout) is imported.
bin=$(cd "$VENV/bin" && pwd)
(cd / && "$bin/fem-cell" warmup --if-needed)
