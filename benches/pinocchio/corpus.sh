#!/usr/bin/env bash
# Regenerates the URDF corpus tests/urdf_corpus.rs checks: the arms of the
# PyPI package example-robot-data copied into tests/data/urdf_corpus/ (with
# its LICENSE note), and Pinocchio's M, C qd + g and g of each arm's chain in
# tests/data/urdf_corpus.json (benches/pinocchio/corpus.py says how the
# chain is reduced). Uses Pinocchio 4.1 (`pin`) in a virtual environment of
# its own. CI does not run this: the values are kept in the repository.
# Afterwards, refresh the table with
#   ARMSWEEP_WRITE_CORPUS_TABLE=1 cargo test --release --test urdf_corpus
#
#   bash benches/pinocchio/corpus.sh
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="${ARMSWEEP_PIN_VENV:-${TMPDIR:-/tmp}/armsweep-pin-venv}"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --disable-pip-version-check "pin==4.1.*" numpy "example-robot-data==6.0.0"
"$venv/bin/python" "$here/corpus.py" "$root"
echo "wrote tests/data/urdf_corpus/ and tests/data/urdf_corpus.json"
