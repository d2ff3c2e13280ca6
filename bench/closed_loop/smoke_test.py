"""CTest closed_loop_smoke: bench/closed_loop/run.py --smoke on the committed weights, then checks that every
stage ran, the dump validates (`inspect` exits 0 and lists every task and perturbation with pairs), the
outcomes CSV parses with one own-task and one source -> target row per (task, perturbation), and
`analyze --outcomes` matched every outcome (predict_outcomes.csv) and wrote its calibration. The success
figures are the benchmark's business, not this test's. usage: smoke_test.py CLI OUTDIR"""
import csv
import importlib.util
import json
import pathlib
import shutil
import subprocess
import sys

HERE = pathlib.Path(__file__).resolve().parent
missing = [m for m in ("mujoco", "metaworld", "torch", "h5py") if importlib.util.find_spec(m) is None]
if missing:
    print(f"closed_loop_smoke: skipped: {sys.executable} lacks {', '.join(missing)} (bash .ci/setup makes .venv with them)")
    sys.exit(77)
cli, out = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
shutil.rmtree(out, ignore_errors=True)
run = subprocess.run([sys.executable, str(HERE / "run.py"), "--smoke", "--cli", str(cli), "-o", str(out)],
                     capture_output=True, text=True, timeout=290)
print(run.stdout[-4000:])
if run.returncode != 0:
    print(run.stderr[-4000:])
    sys.exit(f"closed_loop_smoke: run.py --smoke exited {run.returncode}")
results = json.loads((out / "results.json").read_text())
failures = []
for stage in ("evaluate", "capture", "analyze", "basis", "reach", "dynamics", "lqr", "select", "steer", "outcomes", "calibrate"):
    if stage not in results["times"]:
        failures.append(f"stage {stage} did not run")
tasks, perturbations = ["reach-v3", "button-press-topdown-v3"], ["camera", "proprio"]
dump = out / "joint-dit.h5"
inspect = subprocess.run([str(cli), "inspect", str(dump)], capture_output=True, text=True)
if inspect.returncode != 0:
    failures.append(f"inspect {dump} exited {inspect.returncode}: {inspect.stderr.strip()}")
for name in tasks + perturbations:
    if name not in inspect.stdout:
        failures.append(f"inspect {dump} does not list {name}")
arms = {(c["task"], c["perturbation"], c["arm"]) for c in results["cells"]}
for t in tasks:
    for p in perturbations:
        for arm in ("unsteered", "ActAdd (own)", "SubspaceActAdd", "WA-LQR", "ActAdd (gated)", "ActAdd (source's)"):
            if (t, p, arm) not in arms:
                failures.append(f"no {arm} cell for {t} / {p}")
with open(out / "joint-dit-reach.csv", newline="") as f:
    reach = list(csv.DictReader(f))
own = {(r["perturbation"], r["task"]) for r in reach if r["source_task"] == r["task"]}
if own != {(p, t) for p in perturbations for t in tasks}:
    failures.append(f"reach: own-vector rows for {sorted(own)}")
for r in reach:  # the pairs: every policy call of the 2 replayed episodes (at least one each)
    if int(r["pairs"]) < 2 or not float(r["action_error"]) >= 0:
        failures.append(f"reach: row {r} has fewer than 2 pairs or an action error that is not >= 0")
    elif float(r["action_error"]) > 0 and not float(r["reach_low"]) <= float(r["reach"]) <= float(r["reach_high"]):
        failures.append(f"reach: row {r} is not a value inside its interval")
    elif float(r["action_error"]) == 0 and r["reach"] != "":
        failures.append(f"reach: row {r} has no action error and a reach")
with open(out / "joint-dit-outcomes.csv", newline="") as f:
    outcomes = list(csv.DictReader(f))
expected = {(p, s, t) for p in perturbations for s in tasks for t in tasks}
found = {(o["perturbation"], o["source_task"], o["target_task"]) for o in outcomes}
if found != expected:
    failures.append(f"outcomes: rows {sorted(found)}, expected {sorted(expected)}")
for o in outcomes:
    for key in ("success_unsteered", "success_steered"):
        if not 0.0 <= float(o[key]) <= 1.0:
            failures.append(f"outcomes: {key} = {o[key]} outside [0, 1]")
    if int(o["n_trials"]) != 3:
        failures.append(f"outcomes: n_trials = {o['n_trials']}, expected 3")
calibrated = out / "joint-dit-calibrated"
error = results["models"]["joint-dit"].get("calibration_error")
if error is not None:  # predict read the outcomes and found every gain equal (few episodes): it reached predict
    gains = {round(float(o["success_steered"]) - float(o["success_unsteered"]), 6) for o in outcomes}
    if len(gains) != 1 or "are all equal" not in error:
        failures.append(f"analyze --outcomes failed: {error}")
    if failures:
        sys.exit("closed_loop_smoke: " + "; ".join(failures))
    print(f"closed_loop_smoke: ok (every gain {gains.pop():+.2f}, so predict computed no correlation: {error})")
    sys.exit(0)
with open(calibrated / "predict_outcomes.csv", newline="") as f:
    matched = list(csv.DictReader(f))
if len(matched) != len(outcomes):
    failures.append(f"predict matched {len(matched)} of {len(outcomes)} outcomes")
with open(calibrated / "predict_calibration.csv", newline="") as f:
    calibration = list(csv.DictReader(f))
if not calibration or not any(row.get("n") == str(len(outcomes)) for row in calibration):
    failures.append(f"predict_calibration.csv has no row with n = {len(outcomes)}: {calibration}")
if failures:
    sys.exit("closed_loop_smoke: " + "; ".join(failures))
print(f"closed_loop_smoke: ok, {len(results['cells'])} cells, {len(outcomes)} outcomes, stages "
      + ", ".join(f"{k} {v:.1f} s" for k, v in results["times"].items()))
