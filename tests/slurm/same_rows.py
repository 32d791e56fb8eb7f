"""Exits 0 if two armsweep results folders hold the same rows: every case id
once in each, and every column but wall_time_us equal (NaN equals NaN).

Usage: python same_rows.py DIR_A DIR_B   (run by .ci/slurm)
"""
import glob
import sys

import pyarrow.compute as pc
import pyarrow.dataset as ds


def load(d):
    t = ds.dataset(sorted(glob.glob(d + "/part-*.parquet")), format="parquet").to_table()
    return t.sort_by("case_id")


a, b = load(sys.argv[1]), load(sys.argv[2])
ids = a["case_id"]
assert len(pc.unique(ids)) == a.num_rows, "a case id appears twice"
assert a.num_rows == b.num_rows, (a.num_rows, b.num_rows)
for c in a.column_names:
    if c == "wall_time_us":
        continue
    x, y = a[c].to_pylist(), b[c].to_pylist()
    same = all(u == v or (u != u and v != v) for u, v in zip(x, y))
    assert same, f"column {c} differs"
print(f"same rows: {a.num_rows} cases, every case once, every column equal")
