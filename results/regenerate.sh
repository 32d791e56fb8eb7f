#!/usr/bin/env bash
# Regenerates every committed reference output under results/ from the
# shipped studies: reports, band tables and figures, the best-design table.
# The raw results (part-*.parquet) go to a temporary folder and are not
# kept. Every case is deterministic, so a clean tree stays clean unless the
# engine's numbers or drawings changed. Takes a few minutes on 2 cores.
# Usage: bash results/regenerate.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
B=target/release/armsweep
raw=$(mktemp -d)
trap 'rm -rf "$raw"' EXIT

run() { # STUDY NAME: run studies/STUDY.toml into $raw/NAME
  "$B" run "studies/$1.toml" --out "$raw/$2" --force --quiet
}

for s in table1 fig3 fig4 delay prediction; do
  run "paper/$s" "$s"
  "$B" report "$raw/$s" --out "results/paper/$s"
done

run bandwidth/matching matching
for supply in motor.bandwidth bandwidth_loaded_j1; do
  f=bands; [ "$supply" = bandwidth_loaded_j1 ] && f=bands_loaded
  # The printed table, with the temporary folder's name taken out.
  "$B" match "$raw/matching" --demand trajectory.omega --supply "$supply" --metric msqerr1 \
      --threshold 1e-4 --by motor.gear_ratio,control.prediction_method \
      --out "results/bandwidth/$f.csv" --figure "results/bandwidth/$f" \
    | sed "s|$raw/|results/|g" > "results/bandwidth/$f.txt"
done

# The band search over the same cells: match needs no flags on its folder
# (the no-load bandwidth), and --supply gives the loaded one. Its per-group
# feasibility maps are not kept (the band plot is the search's figure).
run bandwidth/matching_search matching_search
for f in search_bands search_bands_loaded; do
  supply=(); [ "$f" = search_bands_loaded ] && supply=(--supply bandwidth_loaded_j1)
  "$B" match "$raw/matching_search" "${supply[@]}" \
      --out "results/bandwidth/$f.csv" --figure "results/bandwidth/$f" \
    | sed "s|$raw/|results/|g" > "results/bandwidth/$f.txt"
  rm -f results/bandwidth/"$f"_map_*
done
"$B" status "$raw/matching_search" | head -2 > results/bandwidth/search_status.txt

for s in joint tip; do
  run "rrr/$s" "rrr-$s"
  "$B" report "$raw/rrr-$s" --out "results/rrr/$s"
done

for s in ur5 panda; do
  run "urdf/$s" "urdf-$s"
  "$B" report "$raw/urdf-$s" --out "results/urdf/$s"
done

run motors/catalogue motors-catalogue
"$B" report "$raw/motors-catalogue" --out results/motors/catalogue

run motors/moves motors-moves
"$B" report "$raw/motors-moves" --out results/motors/moves
"$B" best "$raw/motors-moves" --demand trajectory.move_time --minimise motor_price_j1,motor.gear_ratio \
    --metric max_position_error --threshold 0.02 \
    --require 'max(current_ratio_rms_j*) <= 1' \
    --out results/motors/moves/best.csv \
  | sed "s|$raw/|results/|g" > results/motors/moves/best.txt

run examples/quickstart quickstart
"$B" report "$raw/quickstart" --out results/examples/quickstart
# The quickstart's PNGs are not committed (the README shows the SVG).
rm -f results/examples/quickstart/*.png
echo "results/ regenerated; review with git status and git diff --stat"
