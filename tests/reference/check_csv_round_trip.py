#!/usr/bin/env python3
"""The CSVs' numbers come back as the exact doubles (docs/outputs.md, "CSV").

Runs `analyze` on data/example.h5 and reads every CSV it writes with
pandas.read_csv(path, float_precision="round_trip"), the reading docs/outputs.md names. Checks, bit
for bit:
  * every number of separability.csv and pairwise.csv against the same row and column of /rows in
    separability.h5 and pairwise.h5 (a vector column `w` is `w_0`, `w_1`, ... in the CSV);
  * every number of every CSV against Python's float() of its field as written (correctly rounded),
    so that the summaries, groups and predictions, which have no HDF5 table, are checked too.
Prints how many cells pandas' default parser (float_precision=None, not correctly rounded) gets
wrong, which is why docs/outputs.md names the option. Exits 1 on any mismatch. Environment:
WAM_CLI, WAM_SOURCE_DIR, WAM_TEST_DIR (a scratch folder).
"""
import csv
import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pandas as pd

CLI = os.environ["WAM_CLI"]
EXAMPLE = Path(os.environ["WAM_SOURCE_DIR"]) / "data" / "example.h5"
WORK = Path(os.environ["WAM_TEST_DIR"])
NAMES = {"model": str, "perturbation": str, "task": str, "task_a": str, "task_b": str,
         "source_task": str, "target_task": str}

problems = []


def bits(values):
    return np.ascontiguousarray(values, dtype=np.float64).view(np.uint64)


def numeric_columns(table):
    return [c for c in table.columns if pd.api.types.is_float_dtype(table[c]) or pd.api.types.is_integer_dtype(table[c])]


def against_text(path, table):
    """Every number against float() of the field as written."""
    with open(path, newline="", encoding="utf-8") as f:
        raw = list(csv.DictReader(f))
    cells = 0
    for column in numeric_columns(table):
        exact = np.array([float(row[column]) for row in raw])
        wrong = np.flatnonzero(bits(table[column].to_numpy(dtype=np.float64)) != bits(exact))
        cells += len(exact)
        for i in wrong[:3]:
            problems.append(f"{path.name}: row {i + 1}, {column}: read {table[column].iloc[i]!r}, written {raw[i][column]}")
    return cells


def against_hdf5(path, table, h5_path):
    """Every number against /rows of the set's HDF5 file, bit for bit."""
    cells = 0
    with h5py.File(h5_path, "r") as f:
        rows = f["rows"]
        for column in numeric_columns(table):
            name, _, index = column.rpartition("_")
            if column in rows:
                stored = rows[column][()]
            elif name in rows and index.isdigit() and rows[name].ndim == 2:
                stored = rows[name][:, int(index)]
            else:
                problems.append(f"{path.name}: column {column} has no dataset in {h5_path.name}:/rows")
                continue
            stored = np.asarray(stored, dtype=np.float64)
            if stored.shape != (len(table),):
                problems.append(f"{path.name}: {column}: {len(table)} rows, {h5_path.name}:/rows has {stored.shape}")
                continue
            wrong = np.flatnonzero(bits(table[column].to_numpy(dtype=np.float64)) != bits(stored))
            cells += len(stored)
            for i in wrong[:3]:
                problems.append(f"{path.name}: row {i + 1}, {column}: read {table[column].iloc[i]!r}, "
                                f"{h5_path.name} holds {stored[i]!r}")
    return cells


def main():
    shutil.rmtree(WORK, ignore_errors=True)
    WORK.mkdir(parents=True)
    report = WORK / "report"
    subprocess.run([CLI, "analyze", str(EXAMPLE), "--permutations", "20", "-o", str(report)], check=True,
                   stdout=subprocess.DEVNULL)
    paths = sorted(report.glob("*.csv"))
    if len(paths) < 8:
        problems.append(f"analyze wrote {len(paths)} CSVs: {[p.name for p in paths]}")
    checked = default_wrong = 0
    for path in paths:
        dtype = {name: kind for name, kind in NAMES.items()}
        table = pd.read_csv(path, float_precision="round_trip", dtype=dtype)
        checked += against_text(path, table)
        h5 = path.with_suffix(".h5")
        if h5.exists():
            checked += against_hdf5(path, table, h5)
        plain = pd.read_csv(path, dtype=dtype)
        for column in numeric_columns(table):
            default_wrong += int(np.count_nonzero(bits(plain[column].to_numpy(dtype=np.float64))
                                                  != bits(table[column].to_numpy(dtype=np.float64))))
    print(f"{len(paths)} CSVs, {checked} numbers compared bit for bit; pandas' default parser reads "
          f"{default_wrong} of their cells 1 ulp or more off")
    if checked < 10000:
        problems.append(f"only {checked} numbers compared")
    for problem in problems:
        print(problem)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
