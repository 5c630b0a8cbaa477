#!/usr/bin/env bash
# Which install route this machine takes (printed: debian or wheel), for `make` without ROUTE=...:
#   debian -- Debian's python3-dolfinx is installed, or can be (apt-get as root or through sudo, on Debian 12);
#   wheel  -- otherwise, when a Python >= 3.12 is found (.ci/setup_current.sh --probe): no root needed.
# Neither: one line saying what is missing, exit 2.
set -euo pipefail
cd "$(dirname "$0")/.."
if dpkg-query -W -f='${Status}' python3-dolfinx 2>/dev/null | grep -q "install ok installed"; then
    echo debian; exit 0
fi
if command -v apt-get >/dev/null 2>&1 && grep -qs '^VERSION_ID="12"' /etc/os-release \
    && { [ "$(id -u)" -eq 0 ] || sudo -n true 2>/dev/null; }; then
    echo debian; exit 0
fi
if bash .ci/setup_current.sh --probe >/dev/null 2>&1; then
    echo wheel; exit 0
fi
echo "fem_cell: no install route: neither Debian 12 with root (apt's python3-dolfinx) nor a Python >= 3.12" \
     "(for the DOLFINx wheel); install python3.12 or give PYTHON_CURRENT=/path/to/python3.12" >&2
exit 2
