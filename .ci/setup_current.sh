#!/usr/bin/env bash
# fem_cell on a current DOLFINx (0.11, the PyPI wheel dolfinx-solver-real), as a new user installs it:
#   1. a Python >= 3.12: $PYTHON_CURRENT, else python3.12 / python3.13 / python3 on PATH, else pyenv's;
#   2. a plain venv ($VENV_CURRENT, default .venv-dolfinx-current) with `pip install dolfinx-solver-real`
#      (it brings its own PETSc, petsc4py, mpi4py and MPI: nothing from the system, and never a PyPI
#      petsc4py beside it);
#   3. fem_cell installed from this tree, non-editable, with its test and demo extras.
# Idempotent; with --probe it only prints the Python it would use (exit 1 when there is none).
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV_CURRENT:-.venv-dolfinx-current}

find_python() {
    local c v
    for c in ${PYTHON_CURRENT:-} python3.12 python3.13 python3.14 python3; do
        if command -v "$c" >/dev/null 2>&1 \
            && "$c" -c 'import sys, venv; sys.exit(sys.version_info < (3, 12))' >/dev/null 2>&1; then
            command -v "$c"; return 0
        fi
    done
    if command -v pyenv >/dev/null 2>&1; then
        for v in $(ls "$(pyenv root)/versions" 2>/dev/null | grep -E '^3\.(1[2-9])\.[0-9]+$' | sort -V); do
            c="$(pyenv root)/versions/$v/bin/python3"
            if [ -x "$c" ] && "$c" -c 'import venv' >/dev/null 2>&1; then echo "$c"; return 0; fi
        done
    fi
    return 1
}

if [ "${1:-}" = "--probe" ]; then
    find_python; exit $?
fi

PY=$(find_python) || { echo "setup-current: no Python >= 3.12 (on PATH or through pyenv); set PYTHON_CURRENT"; exit 1; }

if [ ! -x "$VENV/bin/python" ]; then
    echo "setup-current: creating $VENV with $PY ($("$PY" -c 'import sys; print(sys.version.split()[0])'))"
    "$PY" -m venv "$VENV"
fi
stamp="$VENV/.fem_cell-installed"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ] || [ -n "$(find fem_cell -name '*.py' -newer "$stamp" | head -1)" ]; then
    echo "setup-current: pip install dolfinx-solver-real .[test,demo]"
    "$VENV/bin/python" -m pip install -q --disable-pip-version-check --upgrade pip
    "$VENV/bin/python" -m pip install -q --disable-pip-version-check dolfinx-solver-real
    "$VENV/bin/python" -m pip install -q --disable-pip-version-check ".[test,demo]"
    # The wheel's own petsc4py must be the only one (pip would have put a PyPI one beside it).
    if "$VENV/bin/python" -m pip show -q petsc4py >/dev/null 2>&1; then
        echo "setup-current: a PyPI petsc4py got installed beside dolfinx-solver-real; remove it"; exit 1
    fi
    "$VENV/bin/python" - <<'PY'
import dolfinx_solver  # noqa: F401  (first, as its README says)
import dolfinx, numpy
print(f"setup-current: DOLFINx {dolfinx.__version__}, numpy {numpy.__version__}, ok")
PY
    touch "$stamp"
fi
