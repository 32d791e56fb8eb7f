#!/usr/bin/env bash
# armsweep's speed as a ratio to a C plant loop timed in the same run
# (docs/performance.md, "The yardstick ratio").
#
#   bash benches/yardstick/ratio.sh [--lanes] [bench arguments, e.g. --mix distinct]
#
# Without --lanes: the scalar loop plant2r.c (gcc -O2), one case at a time;
# the ratio is (cases/s) x (yardstick us per case) / 1e6.
# With --lanes: plant2r_lanes.c, the same plant over 8 cases in lockstep,
# vectorised by GCC with libmvec under fast-math (-O3 -march=native
# -mprefer-vector-width=512 -ffast-math -fopenmp), the ceiling for SIMD
# code; the same product is then the lanes fraction.
# Times the yardstick three times, runs `armsweep bench --threads 1 ARGS`,
# times it three times again, and divides by the median of the six (the
# lanes loop's time on these VMs jumps between two levels, 63 and 98 us on
# one Intel Xeon; the range is printed beside the figure).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cc="${CC:-gcc}"
command -v "$cc" >/dev/null || { echo "ratio.sh: needs a C compiler (\$CC or gcc)" >&2; exit 2; }
lanes=0
if [ "${1:-}" = "--lanes" ]; then lanes=1; shift; fi
if [ "$lanes" = 1 ]; then
  "$cc" -O3 -march=native -mprefer-vector-width=512 -ffast-math -fopenmp \
    -o "$tmp/plant2r" "$here/plant2r_lanes.c" -lm -lmvec
  what="lanes yardstick (plant2r_lanes.c, 8 lanes)"; figure="lanes fraction"
else
  "$cc" -O2 -o "$tmp/plant2r" "$here/plant2r.c" -lm
  what="yardstick (plant2r.c)"; figure="ratio"
fi
(cd "$root" && cargo build --release --quiet)
us() { "$tmp/plant2r" | awk '{print $1}'; }
times="$(us) $(us) $(us)"
rate="$("$root/target/release/armsweep" bench --threads 1 "$@" | tail -1 | awk '{print $1}')"
times="$times $(us) $(us) $(us)"
echo "$times" | tr ' ' '\n' | sort -n | awk -v r="$rate" -v what="$what" -v figure="$figure" '
  { t[NR] = $1 }
  END {
    y = (t[3] + t[4]) / 2
    printf "armsweep %s cases/s on 1 thread; %s %.1f us per case (median of 6, %.1f to %.1f)\n", r, what, y, t[1], t[6]
    printf "%s %.2f (%.2f to %.2f)\n", figure, r * y / 1e6, r * t[1] / 1e6, r * t[6] / 1e6
  }'
