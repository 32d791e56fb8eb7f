#!/usr/bin/env bash
# Pinocchio beside armsweep on this machine (docs/performance.md, "Pinocchio"):
# installs Pinocchio (`pin`) and Eigen's headers from PyPI into a virtual
# environment (about 500 MB), builds puma560.cpp header-only with
# g++ -O3 -march=native, runs it, then runs armsweep's criterion benchmarks of
# the same algorithms.
#
#   bash benches/pinocchio/run.sh
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="${ARMSWEEP_PIN_VENV:-${TMPDIR:-/tmp}/armsweep-pin-venv}"
command -v g++ >/dev/null || { echo "run.sh: needs g++" >&2; exit 2; }
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --disable-pip-version-check pin cmeel-eigen
prefix="$(echo "$venv"/lib/python3*/site-packages/cmeel.prefix)"
[ -d "$prefix/include/pinocchio" ] || { echo "run.sh: no Pinocchio headers under $prefix" >&2; exit 2; }
bin="$venv/puma560-bench"
# Pinocchio's own compile definitions (its CMake config), without its
# precompiled template instantiations, so the algorithms are compiled here.
g++ -O3 -march=native -DNDEBUG -std=c++17 -w \
  -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
  -I"$prefix/include" -I"$prefix/include/eigen3" \
  "$here/puma560.cpp" -o "$bin" -L"$prefix/lib" -lpinocchio_default -Wl,-rpath,"$prefix/lib"
"$bin"
# The speed yardstick in the same run (docs/performance.md, "The yardstick ratio").
gcc -O2 -o "$venv/plant2r" "$root/benches/yardstick/plant2r.c" -lm
echo "yardstick: $("$venv/plant2r" | awk '{print $1}') us per case"
cd "$root"
cargo bench --bench engine -- "dynamics/puma560/(forward dynamics|rnea|crba)" 2>&1 |
  grep -E "^dynamics/|time:"
