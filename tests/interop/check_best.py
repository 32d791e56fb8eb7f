"""`armsweep best` against DuckDB over the same Parquet parts (issue 36).

Runs a small study whose cases vary in status (ok, diverged), saturation, the
metric and whether the gear ratio exists (ideal actuators have none), then
asks `best` four questions (with --by, --require, --allow-saturation and two
columns to minimise) and checks every row of its --out table (group, demand,
case_id, minimised values, passing, cases) against DuckDB's answer: per group
and demand, the passing case with the smallest minimised columns, ties to the
lowest case_id. A known row and a deliberately wrong table check that the
comparison can fail.

Usage: python check_best.py ARMSWEEP_BINARY
Run by .ci/run in the interop virtual environment.
"""

import csv
import pathlib
import subprocess
import sys
import tempfile

import duckdb

STUDY = """
[study]
name = "best_vs_duckdb"

[base]
duration = 1.0
control.prediction_step = 0.05   # at T = 0.2 the prediction diverges for most omega

[grid]
actuator = ["dc_motor", "ideal"]  # ideal rows have no gear ratio
motor.gear_ratio = [10, 20, 30, 40, 60]
payload_error = [0.0, 0.1, 0.2]
trajectory.omega = [0.5, 2.0, 3.0, 6.0]
control.period = [0.05, 0.2]
"""

# (best's flags, the SQL columns: group columns, demand, minimised, the pass
# condition besides status, saturation and the minimised columns being set).
QUESTIONS = [
    (["--demand", "payload_error", "--minimise", "motor.gear_ratio", "--metric", "msqerr1", "--threshold", "1e-4"],
     [], "payload_error", ["motor_gear_ratio_j1"], "msqerr1 <= 1e-4", False),
    (["--demand", "payload_error", "--by", "trajectory.omega", "--minimise", "motor.gear_ratio",
      "--metric", "msqerr1", "--threshold", "1e-5", "--require", "peak_voltage_j1 <= 40"],
     ["trajectory_omega"], "payload_error", ["motor_gear_ratio_j1"], "msqerr1 <= 1e-5 AND peak_voltage_j1 <= 40", False),
    (["--demand", "trajectory.omega", "--by", "control.period", "--minimise", "motor.gear_ratio,msqerr1",
      "--allow-saturation"],
     ["control_period"], "trajectory_omega", ["motor_gear_ratio_j1", "msqerr1"], "true", True),
    (["--demand", "payload_error", "--by", "actuator", "--minimise", "max_position_error",
      "--metric", "msqerr1", "--threshold", "1e-4"],
     ["actuator"], "payload_error", ["max_position_error"], "msqerr1 <= 1e-4", False),
]


def check(cond, what):
    if not cond:
        raise SystemExit(f"FAILED: {what}")
    print(f"ok: {what}")


def duckdb_best(con, glob, by, demand, minimise, condition, allow_saturation):
    """{(group..., demand): (case_id or None, minimised values, passing, cases)}."""
    saturation = "true" if allow_saturation else "saturated_periods = 0"
    set_ = " AND ".join(f"{m} IS NOT NULL" for m in minimise)
    keys = ", ".join(by + [demand])
    order = ", ".join(minimise + ["case_id"])
    sql = f"""
    WITH t AS (
      SELECT *, coalesce(status = 'ok' AND {saturation} AND ({condition}) AND {set_}, false) AS pass
      FROM read_parquet('{glob}') WHERE {demand} IS NOT NULL),
    counts AS (SELECT {keys}, count(*) FILTER (WHERE pass) AS passing, count(*) AS cases FROM t GROUP BY ALL),
    winners AS (
      SELECT {keys}, case_id, {", ".join(minimise)} FROM t WHERE pass
      QUALIFY row_number() OVER (PARTITION BY {keys} ORDER BY {order}) = 1)
    SELECT {keys}, w.case_id, {", ".join("w." + m for m in minimise)}, passing, cases
    FROM counts LEFT JOIN winners w USING ({keys})"""
    out = {}
    n = len(by) + 1
    for r in con.execute(sql).fetchall():
        key = tuple(str(v) if isinstance(v, str) else float(v) for v in r[:n])
        out[key] = (r[n], tuple(r[n + 1:n + 1 + len(minimise)]), r[-2], r[-1])
    return out


def armsweep_best(path, by, demand, minimise):
    """best's --out table in the same shape, keyed the same way."""
    out = {}
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        key = tuple(row[b] if not is_number(row[b]) else float(row[b]) for b in by) + (float(row[demand]),)
        check_unique = key not in out
        if not check_unique:
            raise SystemExit(f"FAILED: best printed {key} twice")
        case = int(row["case_id"]) if row["case_id"] else None
        values = tuple(float(row[m]) if row[m] else None for m in minimise)
        out[key] = (case, values, int(row["passing"]), int(row["cases"]))
    return out, rows


def is_number(s):
    try:
        float(s)
        return True
    except ValueError:
        return False


def differences(ours, theirs):
    keys = sorted(set(ours) | set(theirs), key=str)
    return [(k, ours.get(k), theirs.get(k)) for k in keys if ours.get(k) != theirs.get(k)]


def main():
    armsweep = sys.argv[1]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        (tmp / "study.toml").write_text(STUDY)
        res = tmp / "res"
        subprocess.run([armsweep, "run", str(tmp / "study.toml"), "--out", str(res), "--quiet"], check=True)
        glob = str(res / "**" / "part-*.parquet")
        con = duckdb.connect()

        # The folder really varies in what decides passing.
        statuses = dict(con.execute(f"SELECT status, count(*) FROM read_parquet('{glob}') GROUP BY ALL").fetchall())
        check(statuses.get("ok", 0) > 0 and statuses.get("diverged", 0) > 0, f"the study has ok and diverged cases: {statuses}")
        sat, above, no_ratio = con.execute(
            f"SELECT count(*) FILTER (WHERE status = 'ok' AND saturated_periods > 0),"
            f" count(*) FILTER (WHERE msqerr1 > 1e-4), count(*) FILTER (WHERE motor_gear_ratio_j1 IS NULL)"
            f" FROM read_parquet('{glob}')").fetchone()
        check(sat > 0 and above > 0 and no_ratio > 0,
              f"ok cases that saturate ({sat}), cases above 1e-4 ({above}), cases without a gear ratio ({no_ratio})")

        tables = []
        for i, (flags, by, demand, minimise, condition, allow) in enumerate(QUESTIONS):
            out = tmp / f"best{i}.csv"
            subprocess.run([armsweep, "best", str(res), *flags, "--out", str(out)], check=True,
                           stdout=subprocess.DEVNULL)
            ours, rows = armsweep_best(out, by, demand, minimise)
            theirs = duckdb_best(con, glob, by, demand, minimise, condition, allow)
            diff = differences(ours, theirs)
            check(not diff, f"best {' '.join(flags)}: all {len(ours)} rows agree with DuckDB"
                            + (f"; (key, armsweep, DuckDB) differ: {diff[:5]}" if diff else ""))
            tables.append((ours, theirs, rows))
        won = [sum(1 for v in t[0].values() if v[0] is not None) for t in tables]
        rows_ = [len(t[0]) for t in tables]
        check(all(w > 0 for w in won) and any(w < n for w, n in zip(won, rows_)),
              f"every question has answers, some rows none ({won} of {rows_} rows have a passing case)")

        # Ties go to the lowest case_id: at payload error 0 the smallest
        # gear ratio (10) passes first at case 0 (dc_motor, omega 0.5, T 0.05).
        ours, theirs, rows = tables[0]
        check(ours[(0.0,)][:2] == (0, (10.0,)), f"best's known row: payload_error 0 -> case 0 at gear ratio 10 ({ours[(0.0,)]})")
        check(sum(1 for r in rows if r["actuator"] == "ideal") == 0, "no ideal case (no gear ratio) wins")

        # The comparison can fail: a wrong case id, a wrong count and a
        # missing row are each reported.
        for what, mutate in [
            ("a wrong case_id", lambda t: t.__setitem__((0.0,), (t[(0.0,)][0] + 1,) + t[(0.0,)][1:])),
            ("a wrong passing count", lambda t: t.__setitem__((0.1,), t[(0.1,)][:2] + (t[(0.1,)][2] + 1, t[(0.1,)][3]))),
            ("a missing row", lambda t: t.pop((0.2,))),
        ]:
            wrong = dict(ours)
            mutate(wrong)
            check(len(differences(wrong, theirs)) == 1, f"the comparison detects {what}")


if __name__ == "__main__":
    main()
