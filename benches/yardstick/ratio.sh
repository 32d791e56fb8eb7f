#!/usr/bin/env bash
# armsweep's speed as a ratio to the plain C plant loop in plant2r.c, timed
# in the same run (docs/performance.md, "The yardstick ratio").
#
#   bash benches/yardstick/ratio.sh [bench arguments, e.g. --mix distinct]
#
# Builds the yardstick (gcc -O2) and armsweep (release), times the
# yardstick, runs `armsweep bench --threads 1 ARGS`, times the yardstick
# again, and prints the ratio: (cases/s) x (yardstick us per case) / 1e6.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cc="${CC:-gcc}"
command -v "$cc" >/dev/null || { echo "ratio.sh: needs a C compiler (\$CC or gcc)" >&2; exit 2; }
"$cc" -O2 -o "$tmp/plant2r" "$here/plant2r.c" -lm
(cd "$root" && cargo build --release --quiet)
us() { "$tmp/plant2r" | awk '{print $1}'; }
before="$(us)"
rate="$("$root/target/release/armsweep" bench --threads 1 "$@" | tail -1 | awk '{print $1}')"
after="$(us)"
awk -v r="$rate" -v a="$before" -v b="$after" 'BEGIN {
  y = (a + b) / 2
  printf "armsweep %s cases/s on 1 thread; yardstick %.1f us per case (%.1f before, %.1f after)\n", r, y, a, b
  printf "ratio %.2f\n", r * y / 1e6
}'
