#!/usr/bin/env python3
"""Outputs a researcher can load without a manual (issue 15, Deliver 1).

Runs every command that writes files (separability, pairwise, groups, predict, predict --cases,
analyze, basis, dynamics, overlap, synth) on data/example.h5 and on a dump written here with h5py whose model,
perturbation and task names hold commas, quotes, spaces, a semicolon, a slash and non-ASCII
letters; then
  * loads every CSV it finds with pandas.read_csv(path), no arguments, and checks the header is
    the first line, the JSON beside it describes it (one JSON per set, 'files'), its columns
    have the types the JSON says (numbers numeric, integers int64, booleans bool, strings text),
    and the task / model / perturbation names come back exactly;
  * loads every JSON with json.load and checks the options are typed (numbers as numbers,
    booleans as booleans, lists as lists) and equal to what was given;
  * walks every HDF5 output: every dataset has a one-line 'description' attribute, no string
    (attribute or dataset) is variable-length, options are numeric / boolean attributes,
    'complete' is TRUE, every 'axes' attribute names label datasets of the right length, the
    pairwise matrices have them, and the label datasets hold the names exactly.
Prints one line per problem and exits 1 if there is any. Environment: WAM_CLI, WAM_SOURCE_DIR,
WAM_TEST_DIR (a scratch folder).
"""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
from pandas.api import types as ptypes

CLI = os.environ["WAM_CLI"]
EXAMPLE = Path(os.environ["WAM_SOURCE_DIR"]) / "data" / "example.h5"
WORK = Path(os.environ["WAM_TEST_DIR"])

MODEL = 'acme/wam, v2 "beta"'
PERTURBATIONS = ["light, dim", "caméra"]
TASKS = ["pick, place", 'say "hi"', "  spaced  out ", "café ☕", "semi;colon", "line\nbreak"]
PERMUTATIONS = 20

problems = []


def problem(text):
    problems.append(text)
    print("PROBLEM:", text)


def write_awkward_dump(path):
    """FORMAT.md version 1 from numpy: 6 tasks, two of them sharing a planted direction."""
    rng = np.random.default_rng(7)
    L, T, D, N = 2, 2, 12, 12
    with h5py.File(path, "w") as f:
        f.attrs["format_version"] = 1
        f.attrs["model"] = np.bytes_(MODEL.encode())
        f.attrs["module"] = np.bytes_(b"action")
        f["layers"] = np.array([4, 9], dtype=np.int64)
        f["timesteps"] = np.array([0.0, 0.5])
        for p, perturbation in enumerate(PERTURBATIONS):
            shared = rng.normal(size=D)
            for t, task in enumerate(TASKS):
                direction = shared if t < 3 else rng.normal(size=D)
                neg = rng.normal(size=(N, L, T, D))
                pos = neg + 1.5 * direction + 0.3 * rng.normal(size=(N, L, T, D))
                group = f.create_group(f"perturbations/{perturbation}/{task}")
                group["pos"] = pos.astype(np.float32)
                group["neg"] = neg.astype(np.float32)


def run(*args):
    done = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    if done.returncode != 0:
        problem(f"{' '.join(map(str, args))}: exit {done.returncode}: {done.stderr.strip()}")
    return done


def run_commands(dump, out, selection):
    out.mkdir(parents=True)
    metric = [*selection, "--permutations", PERMUTATIONS]
    run("separability", dump, *metric, "--cv", 2, "--save-null", "-o", out / "sep")
    run("pairwise", dump, *metric, "-o", out / "pw")
    run("groups", dump, *metric, "--rule", "threshold", "--threshold", 0.3, "-o", out / "gr")
    run("predict", dump, *metric, "-o", out / "pr")
    run("predict", "--cases", out / "pw_pairs.csv", "-o", out / "prc")
    run("analyze", dump, *metric, "-o", out / "report")
    run("basis", dump, *selection, "-k", 2, "-o", out / "basis.h5")
    run("basis", dump, *selection, "-k", 2, "--pool-tasks", "-o", out / "pooled_basis.h5")
    # dynamics of one perturbation (one whose name holds no comma: --perturbations splits at them), every task
    # pooled; overlap of the two kinds of samples' maps (the same task: the same coordinates).
    with h5py.File(dump, "r") as f:
        perturbation = next(p for p in f["perturbations"] if "," not in p)
    for samples in ("pairs", "centred"):
        run("dynamics", dump, out / "pooled_basis.h5", *selection, "--perturbations", perturbation, "--samples", samples,
            "-o", out / f"dynamics_{samples}.h5")
    run("overlap", out / "dynamics_pairs.h5", out / "dynamics_centred.h5", "--top", 1, "-o", out / "overlap")


# ---------------------------------------------------------------------------------------------
# JSON

def is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def is_int(v):
    return isinstance(v, int) and not isinstance(v, bool)


def is_list_of(v, check):
    return isinstance(v, list) and all(check(x) for x in v)


OPTION_TYPES = {
    "tool": lambda v: isinstance(v, str), "command": lambda v: isinstance(v, str),
    "files": lambda v: is_list_of(v, lambda x: isinstance(x, str)) and len(v) > 0,
    "perturbation": lambda v: v == "all" or is_list_of(v, lambda x: isinstance(x, str)),
    "tasks": lambda v: v == "all" or is_list_of(v, lambda x: isinstance(x, str)),
    "layers": lambda v: isinstance(v, str),  # as given: "all", or indices and ranges ("0-9,27")
    "layers_selected": lambda v: is_list_of(v, is_int) or isinstance(v, str),  # a list; text per model where they differ
    "timesteps": lambda v: v == "all" or is_list_of(v, is_number),
    "C": is_number, "center": lambda v: isinstance(v, bool), "scale": lambda v: isinstance(v, str),
    "components": is_int, "svm_tolerance": is_number, "seed": is_int, "permutations": is_int, "cv_folds": is_int,
    "alpha": is_number, "save_null": lambda v: isinstance(v, bool), "drop_nonfinite": lambda v: isinstance(v, bool),
    "dropped_samples": is_int, "warnings": lambda v: is_list_of(v, lambda x: isinstance(x, str)),
    "threshold": is_number, "summary": lambda v: isinstance(v, str), "rule": lambda v: isinstance(v, str),
    "cases": lambda v: isinstance(v, str),
    "run_id": lambda v: isinstance(v, str) and len(v) == 16 and all(c in "0123456789abcdef" for c in v),
}


def check_json(path, given):
    try:
        with open(path, encoding="utf-8") as f:
            document = json.load(f)
    except Exception as error:  # noqa: BLE001 - any failure to load is the finding
        problem(f"{path}: json.load failed: {error}")
        return None
    options = document.get("options")
    if not isinstance(options, dict):
        problem(f"{path}: no 'options' object")
        return None
    for key, value in options.items():
        check = OPTION_TYPES.get(key)
        if check is not None and not check(value):
            problem(f"{path}: option {key} = {value!r} has the wrong type")
    for key, value in given.items():
        if key in options and options[key] != value:
            problem(f"{path}: option {key} = {options[key]!r}, given {value!r}")
    if "run_id" not in options:
        problem(f"{path}: no run_id")
    for name, entry in document.get("files", {}).items():
        if entry.get("format") == "csv":
            for column in entry.get("columns", []):
                if column.get("type") not in ("string", "integer", "number", "boolean") or not column.get("description"):
                    problem(f"{path}: files.{name}: column {column} lacks a type or a description")
    rows = document.get("rows")
    if rows is not None:
        types = {c["name"]: c["type"] for entry in document.get("files", {}).values() for c in entry.get("columns", [])
                 if entry.get("format") == "csv"}
        for row in rows[:50]:
            for key, value in row.items():
                want = types.get(key) or types.get(f"{key}_0")
                ok = {"string": lambda v: isinstance(v, str), "integer": is_int, "boolean": lambda v: isinstance(v, bool),
                      "number": lambda v: is_number(v) or is_list_of(v, is_number)}.get(want, lambda v: True)
                if not ok(value):
                    problem(f"{path}: rows: {key} = {value!r} is not a {want}")
    return document


# ---------------------------------------------------------------------------------------------
# CSV

NAME_COLUMNS = {"task", "task_a", "task_b", "source_task", "target_task"}


def check_csv(path, describing, names):
    text = path.read_bytes().decode("utf-8")
    if text.startswith("#") or "\n#" in text.split("\n", 1)[0]:
        problem(f"{path}: starts with a comment line")
    try:
        frame = pd.read_csv(path)
    except Exception as error:  # noqa: BLE001
        problem(f"{path}: pandas.read_csv failed: {error}")
        return
    owners = [(json_path, doc) for json_path, doc in describing if path.name in doc.get("files", {})]
    if len(owners) != 1:
        problem(f"{path}: described by {len(owners)} JSON files beside it (expected one)")
        return
    json_path, document = owners[0]
    entry = document["files"][path.name]
    columns = [c["name"] for c in entry["columns"]]
    if list(frame.columns) != columns:
        problem(f"{path}: columns {list(frame.columns)} but {json_path.name} says {columns}")
        return
    if entry.get("rows") != len(frame):
        problem(f"{path}: {len(frame)} rows but {json_path.name} says {entry.get('rows')}")
    for column in entry["columns"]:
        series, kind = frame[column["name"]], column["type"]
        ok = {"boolean": ptypes.is_bool_dtype(series),
              "integer": ptypes.is_integer_dtype(series),
              "number": ptypes.is_numeric_dtype(series) and not ptypes.is_bool_dtype(series),
              "string": ptypes.is_object_dtype(series) and all(isinstance(v, str) for v in series)}[kind]
        if not ok:
            problem(f"{path}: column {column['name']} read as {series.dtype}, the JSON says {kind}")
    if "run_id" not in frame or frame["run_id"].nunique() != 1 or frame["run_id"].iloc[0] != document["options"]["run_id"]:
        problem(f"{path}: its run_id column is not {json_path.name}'s run id")
    for column in set(frame.columns) & NAME_COLUMNS:
        unknown = set(frame[column]) - set(names["tasks"])
        if unknown:
            problem(f"{path}: column {column} holds names not in the dump: {sorted(unknown)!r}")
    for column, key in (("model", "models"), ("perturbation", "perturbations")):
        if column in frame and set(frame[column]) - set(names[key]):
            problem(f"{path}: column {column} holds {sorted(set(frame[column]) - set(names[key]))!r}")
    return frame


# ---------------------------------------------------------------------------------------------
# HDF5

NUMERIC_ATTRIBUTES = {"C", "svm_tolerance", "alpha", "components", "seed", "permutations", "cv_folds", "k",
                      "oversampling", "power_iterations", "memory_bytes", "rank_tolerance", "passes", "dropped_samples",
                      "ridge", "samples", "top", "chance", "space_dim"}
BOOLEAN_ATTRIBUTES = {"center", "complete", "drop_nonfinite", "save_null", "pool_tasks"}


def text_of(value):
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)


def fixed_length(dtype):
    info = h5py.check_string_dtype(dtype)
    return info is None or info.length is not None


def check_hdf5(path, names, given, from_tool=True):
    with h5py.File(path, "r") as f:
        for key in f.attrs:
            dtype = f.attrs.get_id(key).dtype
            if not fixed_length(dtype):
                problem(f"{path}: root attribute {key} is a variable-length string")
            value = f.attrs[key]
            if key in NUMERIC_ATTRIBUTES and not (np.issubdtype(np.asarray(value).dtype, np.number)):
                problem(f"{path}: root attribute {key} = {value!r} is not numeric")
            if key in BOOLEAN_ATTRIBUTES and np.asarray(value).dtype != np.bool_:
                problem(f"{path}: root attribute {key} = {value!r} is not a boolean")
            if key in given and value != given[key]:
                problem(f"{path}: root attribute {key} = {value!r}, given {given[key]!r}")
        if from_tool and f.attrs.get("complete") is not np.True_:
            problem(f"{path}: complete = {f.attrs.get('complete')!r}, expected TRUE")

        def visit(name, obj):
            for key in obj.attrs:
                if not fixed_length(obj.attrs.get_id(key).dtype):
                    problem(f"{path}: /{name}@{key} is a variable-length string")
            if not isinstance(obj, h5py.Dataset):
                return
            if not fixed_length(obj.dtype):
                problem(f"{path}: /{name} holds variable-length strings")
            if not from_tool:
                return
            description = obj.attrs.get("description")
            if not isinstance(description, bytes) or not description or b"\n" in description:
                problem(f"{path}: /{name} has no one-line description ({description!r})")
            if "axes" in obj.attrs:
                axes = [text_of(a) for a in obj.attrs["axes"]]
                if len(axes) != obj.ndim:
                    problem(f"{path}: /{name}: {len(axes)} axes for {obj.ndim} dimensions")
                for axis, label in enumerate(axes):
                    sibling = obj.parent.get(label)
                    if not isinstance(sibling, h5py.Dataset) or sibling.shape != (obj.shape[axis],):
                        problem(f"{path}: /{name}: axis {axis} names '{label}', not a label dataset of {obj.shape[axis]}")
            elif name.startswith("pairwise/") and obj.ndim >= 2:
                problem(f"{path}: /{name} {obj.shape} has no axes attribute")

        f.visititems(visit)
        if "pairwise" in f:
            groups = []
            f["pairwise"].visititems(lambda n, o: groups.append(o) if isinstance(o, h5py.Group) and "tasks" in o else None)
            if not groups:
                problem(f"{path}: no matrix group under /pairwise")
            for group in groups:
                model, perturbation = text_of(group.attrs.get("model", b"")), text_of(group.attrs.get("perturbation", b""))
                if model not in names["models"] or perturbation not in names["perturbations"]:
                    problem(f"{path}: {group.name} names model {model!r}, perturbation {perturbation!r}")
                tasks = [text_of(t) for t in group["tasks"][()]]
                if sorted(tasks) != sorted(names["tasks"]):  # every task of the dump, by its exact name
                    problem(f"{path}: {group.name}/tasks = {tasks!r}")
        if "rows" in f:
            for column in set(f["rows"]) & NAME_COLUMNS:
                if set(text_of(v) for v in f["rows"][column][()]) - set(names["tasks"]):
                    problem(f"{path}: /rows/{column} holds names not in the dump")
        if "bases" in f:
            for key in f["bases"]:
                if "tasks" not in f["bases"][key]:
                    problem(f"{path}: /bases/{key} has no tasks dataset")
                    continue
                tasks = [text_of(t) for t in f["bases"][key]["tasks"][()]]
                if not tasks or set(tasks) - set(names["tasks"]):
                    problem(f"{path}: /bases/{key}/tasks = {tasks!r}")


# ---------------------------------------------------------------------------------------------

def names_of(dump):
    with h5py.File(dump, "r") as f:
        perturbations = list(f["perturbations"])
        tasks = sorted({t for p in perturbations for t in f["perturbations"][p]})
        return {"models": [text_of(f.attrs["model"])], "perturbations": perturbations, "tasks": tasks}


def check_folder(folder, names, given):
    jsons = []
    for path in sorted(folder.rglob("*.json")):
        document = check_json(path, given)
        if document is not None:
            jsons.append((path, document))
    csvs = sorted(folder.rglob("*.csv"))
    frames = {}
    for path in csvs:
        describing = [(p, d) for p, d in jsons if p.parent == path.parent]
        frames[path] = check_csv(path, describing, names)
    for path in sorted(folder.rglob("*.h5")):
        check_hdf5(path, names, {"permutations": PERMUTATIONS} if not any(n in path.name for n in ("basis", "dynamics", "overlap")) else {})
    return frames, jsons


def main():
    shutil.rmtree(WORK, ignore_errors=True)
    WORK.mkdir(parents=True)
    awkward = WORK / "awkward.h5"
    write_awkward_dump(awkward)
    given = {"permutations": PERMUTATIONS, "cv_folds": 2, "save_null": True, "C": 10, "center": False}
    cases = [(EXAMPLE, WORK / "example", ["--layers", "0,11"]),
             (awkward, WORK / "awkward", [])]
    counts = {"csv": 0, "json": 0, "h5": 0}
    for dump, out, selection in cases:
        run_commands(dump, out, selection)
        names = names_of(dump)
        frames, jsons = check_folder(out, names, {})
        sep_json = json.load(open(out / "sep.json", encoding="utf-8"))["options"]
        for key, value in given.items():
            if sep_json.get(key) != value or type(sep_json.get(key)) is not type(value):
                problem(f"{out}/sep.json: option {key} = {sep_json.get(key)!r}, given {value!r}")
        counts["csv"] += len(frames)
        counts["json"] += len(jsons)
        counts["h5"] += len(list(out.rglob("*.h5")))
        if dump == awkward:
            # Every name of the dump back exactly, through pandas with no arguments.
            seen = set()
            for frame in frames.values():
                if frame is not None:
                    for column in set(frame.columns) & NAME_COLUMNS:
                        seen |= set(frame[column])
            if seen != set(TASKS):
                problem(f"awkward task names read back: {sorted(seen)!r}, expected {sorted(TASKS)!r}")
            pairs = frames[out / "pw_pairs.csv"]
            if set(pairs["model"]) != {MODEL} or set(pairs["perturbation"]) != set(PERTURBATIONS):
                problem(f"pw_pairs.csv: model / perturbation {set(pairs['model'])!r} / {set(pairs['perturbation'])!r}")
            pw = frames[out / "pw.csv"]
            if not (pw["task_a"] == pw["task_b"]).any() or not (pw["task_a"] != pw["task_b"]).any():
                problem("pw.csv: expected rows of single tasks (task_a = task_b) and of pairs")
            groups = frames[out / "gr.csv"]
            members = groups.groupby(["model", "perturbation", "group"]).task.apply(list)
            if sorted(t for m in members for t in m) != sorted(TASKS * len(PERTURBATIONS)):
                problem(f"gr.csv: members {members.tolist()!r} are not every task once per perturbation")
    # synth writes a dump (FORMAT.md), not a result: its strings must be fixed-length too.
    synth = WORK / "synth.h5"
    run("synth", "-o", synth, "--n-tasks", 3, "--n-layers", 2, "--n-timesteps", 2, "--pairs", 8, "--dim", 32, "--groups", "none")
    check_hdf5(synth, names_of(synth), {}, from_tool=False)
    print(f"checked {counts['csv']} CSV, {counts['json']} JSON and {counts['h5'] + 1} HDF5 files")
    for text in problems:
        print(text)
    if problems:
        sys.exit(1)
    print("ok")


if __name__ == "__main__":
    main()
