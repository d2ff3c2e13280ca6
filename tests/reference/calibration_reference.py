"""Checks predict's calibration outputs (tests/test_steerability.cpp) against scipy and numpy.

usage: calibration_reference.py OUT CASES.csv OUTCOMES.csv ALPHA FEW

OUT is predict's -o prefix: OUT_outcomes.csv (each outcome with its hinge loss and gain),
OUT_calibration.csv (per model when there are several, then pooled) and OUT.json (the same
statistics under "calibration"). Recomputes every statistic from CASES.csv and OUTCOMES.csv with
scipy.stats.pearsonr / spearmanr and a numpy least-squares leave-one-out fit, checks the caveat
(present exactly when n < FEW or Pearson's p > ALPHA) and exits 1 listing any mismatch.
"""
import json
import sys

import numpy as np
import pandas as pd
from scipy import stats

out, cases_path, outcomes_path = sys.argv[1:4]
alpha, few = float(sys.argv[4]), int(sys.argv[5])
keys = ["model", "perturbation", "source_task", "target_task"]
cases = pd.read_csv(cases_path, float_precision="round_trip", dtype={k: str for k in keys})
outcomes = pd.read_csv(outcomes_path, float_precision="round_trip", dtype={k: str for k in keys})
points = pd.read_csv(out + "_outcomes.csv", float_precision="round_trip", dtype={k: str for k in keys})
table = pd.read_csv(out + "_calibration.csv", float_precision="round_trip", dtype={"model": str}, keep_default_na=False)
with open(out + ".json") as f:
    document = json.load(f)
failures = []


def close(name, got, want, rel=1e-9, absolute=1e-12):
    if not abs(got - want) <= absolute + rel * abs(want):
        failures.append(f"{name}: {got!r} != {want!r}")


# The points: every outcome with its case's hinge loss and its gain.
data = outcomes.merge(cases[keys + ["hinge_loss"]], on=keys, how="left")
if len(points) != len(outcomes) or data.hinge_loss.isna().any():
    failures.append(f"{len(points)} points for {len(outcomes)} outcomes")
for i in range(min(len(points), len(data))):
    for k in keys:
        if points[k][i] != data[k][i]:
            failures.append(f"point {i}: {k} {points[k][i]!r} != {data[k][i]!r}")
    close(f"point {i} hinge_loss", points.hinge_loss[i], data.hinge_loss[i], 0, 0)
    close(f"point {i} gain", points.gain[i], data.success_steered[i] - data.success_unsteered[i], 0, 0)


def reference(x, y):
    r, r_p = stats.pearsonr(x, y)
    rho, rho_p = stats.spearmanr(x, y)
    design = np.column_stack([np.ones_like(x), x])
    intercept, slope = np.linalg.lstsq(design, y, rcond=None)[0]
    errors = []
    for i in range(len(x)):
        keep = np.arange(len(x)) != i
        a, b = np.linalg.lstsq(design[keep], y[keep], rcond=None)[0]
        errors.append(y[i] - (a + b * x[i]))
    errors = np.array(errors)
    return {"n": len(x), "pearson_r": r, "pearson_p": r_p, "spearman_rho": rho, "spearman_p": rho_p,
            "intercept": intercept, "slope": slope, "loo_rmse": np.sqrt(np.mean(errors ** 2)),
            "loo_mean_abs_error": np.mean(np.abs(errors))}


gain = (data.success_steered - data.success_unsteered).to_numpy()
hinge = data.hinge_loss.to_numpy()
models = list(dict.fromkeys(data.model))
expected = []
if len(models) > 1:
    for model in models:
        keep = (data.model == model).to_numpy()
        if keep.sum() >= 3:
            expected.append((model, 0, reference(hinge[keep], gain[keep])))
expected.append(("all", 1, reference(hinge, gain)))

if len(table) != len(expected):
    failures.append(f"{len(table)} calibration rows, expected {len(expected)}")
json_rows = document.get("calibration", [])
if len(json_rows) != len(table):
    failures.append(f"{len(json_rows)} calibration rows in {out}.json, {len(table)} in the CSV")
for i, (model, pooled, want) in enumerate(expected[: len(table)]):
    row = table.iloc[i]
    if row.model != model or int(row.pooled) != pooled:
        failures.append(f"row {i}: model {row.model!r} pooled {row.pooled}, expected {model!r} {pooled}")
    for name, value in want.items():
        close(f"{model} {name}", float(row[name]), float(value))
        if i < len(json_rows):
            close(f"{model} {name} (JSON)", float(json_rows[i][name]), float(row[name]), 0, 0)
    chance = want["n"] < few or want["pearson_p"] > alpha
    if bool(row.caveat) != chance:
        failures.append(f"{model}: caveat {row.caveat!r} with n = {want['n']}, p = {want['pearson_p']:.3g}")
    if i < len(json_rows) and json_rows[i]["caveat"] != row.caveat:
        failures.append(f"{model}: JSON caveat {json_rows[i]['caveat']!r} != CSV {row.caveat!r}")

for failure in failures:
    print("FAIL", failure, file=sys.stderr)
print(f"{len(table)} calibration rows, {len(points)} points, {len(failures)} problems")
sys.exit(1 if failures else 0)
