#!/usr/bin/env bash
# Reading a results folder back: `armsweep best`, `match` and `report` against
# DuckDB's equivalent queries over the same Parquet parts, timed in the same
# run (issue 36). Wall time and peak RSS come from /usr/bin/time -f '%e %M';
# each timing is the best of --repeat runs (peak RSS: the largest).
#
#   bash benches/results_vs_duckdb.sh                  # million-case study in a temp folder
#   bash benches/results_vs_duckdb.sh --dir /tmp/bench/million --check
#   bash benches/results_vs_duckdb.sh --small          # 900 cases: proves the script runs (CI)
#
# Options: --dir DIR (or $ARMSWEEP_BENCH_DIR: a results folder of the million
# study or one with its axes, payload_error x motor.gear_ratio; the study is
# run into it when it has no _manifest.json), --armsweep BIN (default target/release/armsweep, or
# $ARMSWEEP), --repeat N (default 3; 1 with --small), --check (exit 1 when a
# target is missed: peak RSS <= 256 MB, best and match <= 2x DuckDB, report
# <= 10 s; ignored with --small). DuckDB comes from the interop virtual
# environment that .ci/run makes (${ARMSWEEP_CI_VENV:-/tmp/armsweep-ci-venv}).
# One untimed `best --out` also checks that DuckDB's query gives best's answers.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"

dir="${ARMSWEEP_BENCH_DIR:-}"
bin="${ARMSWEEP:-$repo/target/release/armsweep}"
small=0
check=0
repeat=""
while [ $# -gt 0 ]; do
  case "$1" in
    --dir) dir="$2"; shift 2 ;;
    --armsweep) bin="$2"; shift 2 ;;
    --repeat) repeat="$2"; shift 2 ;;
    --small) small=1; shift ;;
    --check) check=1; shift ;;
    -h|--help) sed -n '2,18p' "$0"; exit 0 ;;
    *) echo "results_vs_duckdb.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
if [ -z "$repeat" ]; then
  if [ "$small" = 1 ]; then repeat=1; else repeat=3; fi
fi
if [ ! -x "$bin" ]; then
  echo "results_vs_duckdb.sh: no armsweep binary at $bin: build it with 'cargo build --release' or pass --armsweep BIN" >&2
  exit 2
fi
if [ ! -x /usr/bin/time ]; then
  echo "results_vs_duckdb.sh: /usr/bin/time is missing: install it (apt-get install -y time)" >&2
  exit 2
fi

venv="${ARMSWEEP_CI_VENV:-${TMPDIR:-/tmp}/armsweep-ci-venv}"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
if ! "$venv/bin/python" -c 'import duckdb' 2>/dev/null; then
  "$venv/bin/pip" install --quiet --disable-pip-version-check pyarrow polars duckdb pandas jsonschema
fi
py="$venv/bin/python"

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

if [ "$small" = 1 ]; then
  # The million-case study's two axes at 30 values each: the same questions.
  study="$tmp/million_small.toml"
  sed 's/num = 1000/num = 30/; s/^name = "million"/name = "million_small"/' \
    "$repo/studies/examples/million.toml" > "$study"
  if [ "$(grep -c 'num = 30' "$study")" != 2 ]; then
    echo "results_vs_duckdb.sh: --small expects two 'num = 1000' axes in studies/examples/million.toml: update the sed above" >&2
    exit 2
  fi
else
  study="$repo/studies/examples/million.toml"
fi
if [ -z "$dir" ]; then
  dir="$tmp/results"
fi
if [ ! -f "$dir/_manifest.json" ]; then
  echo "running $(basename "$study") into $dir ..." >&2
  /usr/bin/time -f 'run: %e s, %M KB' "$bin" run "$study" --out "$dir" --quiet
fi

crit=(--metric msqerr1 --threshold 1e-4)
best_args=(best "$dir" --demand payload_error --minimise motor.gear_ratio "${crit[@]}")
match_args=(match "$dir" --demand payload_error --supply motor.gear_ratio "${crit[@]}" --figure "$tmp/frontier")
report_args=(report "$dir" --out "$tmp/report")

# timed NAME ARGS...: one run of armsweep ARGS, appending "NAME wall_s peak_kb"
# to $tmp/times.
timed() {
  local name="$1"
  shift
  if ! /usr/bin/time -o "$tmp/one" -f '%e %M' "$bin" "$@" > "$tmp/$name.out" 2> "$tmp/$name.err"; then
    echo "results_vs_duckdb.sh: armsweep $* failed:" >&2
    cat "$tmp/$name.err" >&2
    exit 1
  fi
  echo "$name $(tail -n 1 "$tmp/one")" >> "$tmp/times"
}

# DuckDB's answers to the same questions over DIR/**/part-*.parquet, timed
# in-process (query to fetched result) with a fresh connection each time.
cat > "$tmp/duck.py" <<'EOF'
import sys, time, duckdb
glob, out = sys.argv[1], sys.argv[2]
src = f"read_parquet('{glob}')"
passing = "coalesce(status = 'ok' AND saturated_periods = 0 AND msqerr1 <= 1e-4, false)"
# best: per payload_error, the passing case with the smallest gear ratio
# (ties to the lowest case_id), how many pass and of how many.
best = f"""
SELECT payload_error,
       arg_min(case_id, (motor_gear_ratio_j1, case_id)) FILTER (WHERE pass) AS case_id,
       min(motor_gear_ratio_j1) FILTER (WHERE pass) AS motor_gear_ratio_j1,
       count(*) FILTER (WHERE pass) AS passing, count(*) AS cases
FROM (SELECT payload_error, case_id, motor_gear_ratio_j1,
             {passing} AND motor_gear_ratio_j1 IS NOT NULL AS pass FROM {src})
WHERE payload_error IS NOT NULL
GROUP BY payload_error ORDER BY payload_error"""
# match: per (payload_error, gear ratio) cell, whether every case passes, and
# how many; kept in DuckDB (a temp table) rather than fetched into Python.
match = f"""
CREATE OR REPLACE TEMP TABLE cells AS
SELECT payload_error, motor_gear_ratio_j1, bool_and({passing}) AS pass, count(*) AS cases
FROM {src} GROUP BY payload_error, motor_gear_ratio_j1"""
with open(out, "a") as f:
    for name, sql in [("best", best), ("match", match)]:
        t0 = time.perf_counter()
        con = duckdb.connect()
        rows = con.execute(sql).fetchall()
        if name == "match":
            rows = con.execute("SELECT count(*), count(*) FILTER (WHERE pass) FROM cells").fetchall()
        wall = time.perf_counter() - t0
        con.close()
        f.write(f"duck_{name} {wall:.3f} 0\n")
        if name == "best":
            with open(out + ".best", "w") as b:
                b.write("".join(f"{r[0]!r},{r[1]}\n" for r in rows))
EOF

: > "$tmp/times"
load_before="$(cut -d' ' -f1-3 /proc/loadavg)"
for ((r = 1; r <= repeat; r++)); do
  echo "round $r of $repeat ..." >&2
  timed best "${best_args[@]}"
  timed match "${match_args[@]}"
  timed report "${report_args[@]}"
  "$py" "$tmp/duck.py" "$dir/**/part-*.parquet" "$tmp/times"
done

# The same answers: armsweep best's table (one untimed run with --out) has
# DuckDB's case per payload error.
"$bin" "${best_args[@]}" --out "$tmp/best.csv" > /dev/null
"$py" - "$tmp/best.csv" "$tmp/times.best" <<'EOF'
import csv, sys
ours = {}
for row in csv.DictReader(open(sys.argv[1])):
    ours[repr(float(row["payload_error"]))] = row["case_id"] or "None"
theirs = dict(line.strip().split(",") for line in open(sys.argv[2]))
if ours != theirs:
    bad = sorted(k for k in set(ours) | set(theirs) if ours.get(k) != theirs.get(k))[:5]
    sys.exit(f"results_vs_duckdb.sh: armsweep best and DuckDB disagree at payload_error {bad}: "
             f"{[(ours.get(k), theirs.get(k)) for k in bad]}")
print(f"same answers: best's case per payload error agrees with DuckDB on all {len(ours)} values",
      file=sys.stderr)
EOF

cpu="$(lscpu | sed -n 's/^Model name: *//p' | head -n 1)"
rows="$("$py" -c 'import json,sys; print(json.load(open(sys.argv[1]))["rows"])' "$dir/_manifest.json")"
"$py" - "$tmp/times" "$small" "$check" "$repeat" "$cpu" "$rows" "$dir" \
  "$("$bin" --version)" "$("$py" -c 'import duckdb; print(duckdb.__version__)')" "$(nproc)" \
  "$load_before" "$(cut -d' ' -f1-3 /proc/loadavg)" <<'EOF'
import sys
times, small, check, repeat, cpu, rows, folder, version, duck, cores, load0, load1 = sys.argv[1:]
small, check = small == "1", check == "1"
wall, rss, runs = {}, {}, {}
for line in open(times):
    name, w, kb = line.split()
    runs.setdefault(name, []).append(w if name.startswith("duck_") else f"{w} s {int(kb) // 1024} MB")
    wall[name] = min(wall.get(name, float("inf")), float(w))
    rss[name] = max(rss.get(name, 0), int(kb))
commands = {
    "best": "best DIR --demand payload_error --minimise motor.gear_ratio --metric msqerr1 --threshold 1e-4",
    "match": "match DIR --demand payload_error --supply motor.gear_ratio --metric msqerr1 --threshold 1e-4 --figure TMP/frontier",
    "report": "report DIR --out TMP/report",
}
print(f"{rows} rows in {folder}; {version}, DuckDB {duck}; {cpu}, {cores} cores")
print(f"best of {repeat} runs each (peak RSS: the largest), armsweep and DuckDB in the same run;"
      f" load average {load0} before, {load1} after (other work on the machine slows both)")
print()
print("| command | armsweep wall | armsweep peak RSS | DuckDB wall | ratio | target |")
print("|---|---|---|---|---|---|")
missed = []
for name, cmd in commands.items():
    mb = rss[name] / 1024
    targets = [(mb <= 256, "RSS <= 256 MB")]
    if name in ("best", "match"):
        d = wall["duck_" + name]
        ratio = wall[name] / d
        duck_s, ratio_s = f"{d:.2f} s", f"{ratio:.1f}x"
        targets.append((ratio <= 2, "<= 2x DuckDB"))
    else:
        duck_s, ratio_s = "-", "-"
        targets.append((wall[name] <= 10, "<= 10 s"))
    verdict = ", ".join(("ok " if good else "MISSED ") + what for good, what in targets)
    missed += [f"{name}: {what}" for good, what in targets if not good]
    print(f"| `armsweep {cmd}` | {wall[name]:.2f} s | {mb:.0f} MB | {duck_s} | {ratio_s} | {verdict} |")
print()
print("every run: " + "; ".join(f"{name} {', '.join(r)}" for name, r in runs.items()))
if small:
    print("--small: targets not checked (they are for the million-case study)")
elif missed:
    print("targets missed: " + "; ".join(missed))
    if check:
        sys.exit(1)
else:
    print("every target met")
EOF
