#!/usr/bin/env bash
# fem_cell on Debian 13 (trixie) and its python3-dolfinx 0.9, in a chroot (as root):
#   1. debootstrap a minimal trixie into $DEBIAN13_ROOT (default /var/tmp/fem_cell-debian13, outside the
#      tree so that neither `make clean` nor a build of the package walks it; ~1.5 GB, once);
#   2. apt-get install python3-dolfinx (0.9.0) and the Debian Python stack inside it;
#   3. copy this tree (the tracked files, as they are now) to /src inside, and there make a venv
#      with --system-site-packages and `pip install .[test]`, pinned to the chroot's own
#      numpy/scipy/mpi4py/petsc4py as .ci/setup.sh does on Debian 12;
#   4. run the tests ($DEBIAN13_TESTS, default: the FE tier) inside; or, with arguments, that command
#      in /src (e.g. `.ci/debian13.sh /venv/bin/python benchmarks/...`).
# Idempotent: steps 1-2 are skipped when done; the copy of the tree and the install are redone.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=${DEBIAN13_ROOT:-/var/tmp/fem_cell-debian13}
MIRROR=${DEBIAN_MIRROR:-http://deb.debian.org/debian}
TESTS=${DEBIAN13_TESTS:-tests/test_fe_*.py tests/test_traveling_*.py}
PKGS="python3-dolfinx python3-venv python3-pip python3-numba git"

if [ "$(id -u)" -ne 0 ]; then
    echo "test-debian13: needs root (debootstrap and chroot)"; exit 2
fi
command -v debootstrap >/dev/null || {
    echo "test-debian13: installing debootstrap"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap
}
ROOT=$(realpath -m "$ROOT")
if [ ! -f "$ROOT/.fem_cell-base" ]; then
    echo "test-debian13: debootstrap trixie into $ROOT"
    t0=$(date +%s)
    debootstrap --variant=minbase trixie "$ROOT" "$MIRROR" >"$ROOT.debootstrap.log" 2>&1 \
        || { tail -20 "$ROOT.debootstrap.log"; exit 1; }
    echo "test-debian13: debootstrap $(( $(date +%s) - t0 )) s"
    touch "$ROOT/.fem_cell-base"
fi

mounted=()
cleanup() { for ((i=${#mounted[@]}-1; i>=0; i--)); do umount -l "${mounted[$i]}" 2>/dev/null || true; done; }
trap cleanup EXIT
for d in proc sys dev dev/pts dev/shm; do
    mountpoint -q "$ROOT/$d" || { mkdir -p "$ROOT/$d"; mount --bind "/$d" "$ROOT/$d"; mounted+=("$ROOT/$d"); }
done
cp /etc/resolv.conf "$ROOT/etc/resolv.conf"
# The host's trust store, for pip behind a proxy with its own certificate authority.
HOST_CA=${SSL_CERT_FILE:-/etc/ssl/certs/ca-certificates.crt}
ca_env=()
if [ -f "$HOST_CA" ]; then
    mkdir -p "$ROOT/etc/ssl/certs" && cp "$HOST_CA" "$ROOT/etc/ssl/certs/host-ca-certificates.crt"
    ca_env=(PIP_CERT=/etc/ssl/certs/host-ca-certificates.crt SSL_CERT_FILE=/etc/ssl/certs/host-ca-certificates.crt)
fi
in_root() { chroot "$ROOT" /usr/bin/env -i HOME=/root PATH=/usr/sbin:/usr/bin:/sbin:/bin LANG=C.UTF-8 \
    "${ca_env[@]}" "$@"; }

if [ ! -f "$ROOT/.fem_cell-pkgs" ]; then
    echo "test-debian13: apt-get install $PKGS"
    t0=$(date +%s)
    in_root apt-get update -qq
    in_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $PKGS >"$ROOT.apt.log" 2>&1 \
        || { tail -20 "$ROOT.apt.log"; exit 1; }
    echo "test-debian13: apt $(( $(date +%s) - t0 )) s"
    touch "$ROOT/.fem_cell-pkgs"
fi

echo "test-debian13: copying the tree to $ROOT/src"
rm -rf "$ROOT/src" && mkdir -p "$ROOT/src"
git ls-files -z --cached --others --exclude-standard | tar -cf - --null -T - | tar -xf - -C "$ROOT/src"

# gmsh from PyPI as on the other legs, not trixie's python3-gmsh (4.13), so that the meshes are the same;
# $GMSH_PIN (default: the version in .venv, if any) pins it to the other legs' version.
GMSH_PIN=${GMSH_PIN:-$(${VENV:-.venv}/bin/python -c 'import gmsh; print(gmsh.__version__)' 2>/dev/null || true)}
in_root env GMSH_PIN="$GMSH_PIN" bash -euo pipefail -c '
cd /src
[ -x /venv/bin/python ] || python3 -m venv --system-site-packages /venv
# The Debian packages DOLFINx was built against, pinned so pip leaves them alone.
python3 - >/tmp/constraints.txt <<PY
import numpy, scipy, mpi4py, petsc4py
for m in (numpy, scipy, mpi4py, petsc4py):
    print(f"{m.__name__}=={m.__version__}")
PY
/venv/bin/python -m pip install -q --disable-pip-version-check -c /tmp/constraints.txt ".[test]"
/venv/bin/python -m pip install -q --disable-pip-version-check --ignore-installed "gmsh${GMSH_PIN:+==$GMSH_PIN}"
/venv/bin/python -c "import dolfinx, numpy, gmsh, sys; print(f\"test-debian13: Python {sys.version.split()[0]}, DOLFINx {dolfinx.__version__}, numpy {numpy.__version__}, gmsh {gmsh.__version__}\")"
'
if [ $# -gt 0 ]; then  # a command to run in /src instead of the tests (benchmarks/versions.py uses it)
    in_root env FEM_CELL_CACHE=/var/cache/fem_cell bash -c 'cd /src && exec "$@"' _ "$@"
    exit $?
fi
echo "test-debian13: pytest $TESTS"
in_root bash -euo pipefail -c "cd /src && FEM_CELL_CACHE=/var/cache/fem_cell /venv/bin/python -m pytest -q -p no:cacheprovider $TESTS ${PYTEST_ARGS:-}"
