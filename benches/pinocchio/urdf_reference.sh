#!/usr/bin/env bash
# Regenerates tests/data/pinocchio_urdf.json with Pinocchio 4.1 from PyPI
# (`pin`), in a virtual environment of its own. CI does not run this: the
# values are kept in the repository and tests/urdf.rs compares with them.
#
#   bash benches/pinocchio/urdf_reference.sh
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="${ARMSWEEP_PIN_VENV:-${TMPDIR:-/tmp}/armsweep-pin-venv}"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --disable-pip-version-check "pin==4.1.*" numpy
"$venv/bin/python" "$here/urdf_reference.py" "$root" "$root/tests/data/pinocchio_urdf.json"
echo "wrote tests/data/pinocchio_urdf.json"
