#!/usr/bin/env bash
# Set up fem_cell from nothing on Debian 12 (as root, or with sudo):
#   1. Debian's DOLFINx 0.5.2 stack (python3-dolfinx, its petsc4py/mpi4py/numpy/scipy, numba);
#   2. a venv that sees those Debian packages (--system-site-packages);
#   3. fem_cell installed editable with its test and demo extras, pinned by
#      constraints.txt so pip never replaces a package DOLFINx was built against;
#   4. `fem-cell warmup --if-needed`: the kernels and forms compiled into the cache folder.
# Idempotent: every step checks first and is skipped when already done.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
DEBIAN_PKGS="python3-dolfinx python3-venv python3-numba"

missing=""
for p in $DEBIAN_PKGS; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
    echo "setup: installing Debian packages:$missing"
    SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq $missing
fi

if [ ! -x "$VENV/bin/python" ]; then
    echo "setup: creating $VENV (sees Debian's dist-packages)"
    /usr/bin/python3 -m venv --system-site-packages "$VENV"
fi

stamp="$VENV/.fem_cell-installed"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ] || [ constraints.txt -nt "$stamp" ]; then
    echo "setup: pip install -e .[test,demo] (constrained)"
    "$VENV/bin/python" -m pip install -q --disable-pip-version-check -c constraints.txt -e ".[test,demo]"
    # The pins must have held: DOLFINx breaks with a pip-installed numpy or petsc4py.
    "$VENV/bin/python" - <<'PY'
import numpy, scipy, mpi4py, petsc4py, sys
for mod in (numpy, scipy, mpi4py, petsc4py):
    if not mod.__file__.startswith("/usr/"):
        sys.exit(f"setup: {mod.__name__} {mod.__version__} was installed by pip ({mod.__file__}); "
                 "it must come from Debian")
import dolfinx
print(f"setup: DOLFINx {dolfinx.__version__}, numpy {numpy.__version__}, ok")
PY
    touch "$stamp"
fi
"$VENV/bin/fem-cell" warmup --if-needed
