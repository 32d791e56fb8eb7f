"""Reads an armsweep results folder with pyarrow, polars, DuckDB and pandas and
checks that each sees the same table: row count (from _manifest.json), unique
case ids and column types. Also validates study files against the JSON Schema.

Usage: python check_results.py RESULTS_DIR SCHEMA STUDY.toml...
Run by .ci/run in a virtual environment it creates.
"""

import json
import pathlib
import sys
import tomllib

import duckdb
import jsonschema
import pandas as pd
import polars as pl
import pyarrow as pa
import pyarrow.dataset as ds


def check(cond, what):
    if not cond:
        raise SystemExit(f"FAILED: {what}")
    print(f"ok: {what}")


def main():
    results = pathlib.Path(sys.argv[1])
    schema = json.loads(pathlib.Path(sys.argv[2]).read_text())
    studies = sys.argv[3:]
    manifest = json.loads((results / "_manifest.json").read_text())
    rows = manifest["rows"]
    check(rows and rows > 0, f"manifest reports {rows} rows")
    glob = str(results / "part-*.parquet")

    table = ds.dataset(results, format="parquet").to_table()
    check(table.num_rows == rows, f"pyarrow reads {table.num_rows} rows from the folder")
    check(len(pa.compute.unique(table["case_id"])) == rows, "pyarrow: case ids unique")
    check(table.schema.field("case_id").type == pa.uint64(), "pyarrow: case_id is uint64")
    check(table.schema.field("msqerr1").type == pa.float64(), "pyarrow: msqerr1 is float64")
    check(pa.types.is_dictionary(table.schema.field("status").type), "pyarrow: status is dictionary-encoded")
    units = json.loads(table.schema.metadata[b"armsweep.units"])
    check(units["msqerr1"] == "rad^2" and units["control_period"] == "s", "pyarrow: units in the file metadata")

    df = pl.read_parquet(glob)
    check(df.height == rows, f"polars reads {df.height} rows")
    check(df["case_id"].n_unique() == rows, "polars: case ids unique")
    check(df.schema["case_id"] == pl.UInt64 and df.schema["msqerr1"] == pl.Float64, "polars: column types")
    check(set(df["status"].cast(pl.Utf8).unique()) <= {"ok", "diverged", "error"}, "polars: status values")

    con = duckdb.connect()
    n, distinct, typ = con.execute(
        f"SELECT count(*), count(DISTINCT case_id), typeof(any_value(msqerr1)) FROM '{glob}'"
    ).fetchone()
    check(n == rows and distinct == rows, f"duckdb reads {n} rows, {distinct} distinct case ids")
    check(typ == "DOUBLE", "duckdb: msqerr1 is DOUBLE")
    ok = con.execute(f"SELECT count(*) FROM '{glob}' WHERE status = 'ok'").fetchone()[0]
    check(ok > 0, f"duckdb filters on status ({ok} ok)")

    # .ci/run has run `report` and `match` on this folder with their default
    # outputs, which must not break the folder as a table.
    derived = sorted(p.name for p in results.iterdir() if not p.name.startswith("part-"))
    check(any(n.startswith("_report") for n in derived) and any(n.startswith("_frontier") for n in derived),
          f"report and match wrote their defaults into the folder: {derived}")
    # One meaning and one unit per column; a figure that does not exist is
    # null, never NaN (schemas/results.md). The quickstart has both actuators.
    t = table.to_pydict()
    floats = [f.name for f in table.schema if pa.types.is_floating(f.type)]
    nans = [c for c in floats if pa.compute.any(pa.compute.is_nan(table[c])).as_py()]
    check(not nans, f"pyarrow: no NaN in any float column ({len(floats)} columns; NaN in {nans})")
    check(units["peak_voltage_j1"] == "V" and units["peak_torque_j1"] == "N m", "pyarrow: peak_voltage in V, peak_torque in N m")
    status = [str(x) for x in t["status"]]
    check(all(m is None for m, st in zip(t["message"], status) if st == "ok"), "pyarrow: message is null on ok rows")
    ideal = [a == "ideal" for a in t["actuator"]]
    check(any(ideal) and not all(ideal), "the quickstart has ideal and DC-motor rows")
    for col in ["motor_gear_ratio_j1", "motor_vmax_j1", "motor_ra_j1", "bandwidth_loaded_j1", "peak_voltage_j1"]:
        check(all(v is None for v, i in zip(t[col], ideal) if i), f"pyarrow: {col} is null on ideal-actuator rows")
        check(all(v is not None for v, i, st in zip(t[col], ideal, status) if not i and st == "ok"), f"pyarrow: {col} is set on DC-motor rows")
    check(all((v is None) != i for v, i, st in zip(t["peak_torque_j1"], ideal, status) if st == "ok"), "pyarrow: peak_torque_j1 is set exactly on ideal rows")
    mean = con.execute(f"SELECT avg(msqerr1) FROM '{glob}'").fetchone()[0]
    check(mean is not None and mean == mean, f"duckdb: avg(msqerr1) = {mean} is a number")

    pdf = pd.read_parquet(results)
    check(len(pdf) == rows, f"pandas reads {len(pdf)} rows from the folder")
    dpl = pl.read_parquet(results / "*.parquet")
    check(dpl.height == rows, f"polars reads {dpl.height} rows from the folder's *.parquet")
    check(pdf["case_id"].is_unique, "pandas: case ids unique")
    check(str(pdf["msqerr1"].dtype) == "float64", "pandas: msqerr1 is float64")

    for study in studies:
        data = tomllib.loads(pathlib.Path(study).read_text())
        jsonschema.validate(data, schema)
        check(True, f"{study} conforms to the study schema")
    bad = {"study": {"name": "x"}, "base": {"control": {"perod": 0.05}}}
    try:
        jsonschema.validate(bad, schema)
        check(False, "schema rejects a misspelt key")
    except jsonschema.ValidationError:
        check(True, "schema rejects a misspelt key")
    print("interop: all checks passed")


if __name__ == "__main__":
    main()
