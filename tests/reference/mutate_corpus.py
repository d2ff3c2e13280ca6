"""Mutates valid dumps and checks that `inspect --deep` never crashes, hangs or silently changes a number.

usage: mutate_corpus.py CLI EXAMPLE_DUMP WORK_DIR
Sources: data/example.h5 and a small chunked float16 dump made by `synth` (HDF5 1.10 format:
checksummed metadata), a small dump written with h5py as data/FORMAT.md recommends, and one
written with h5py's defaults (the legacy format most hooks write: no metadata checksums,
variable-length strings in the global heap). Mutations: truncations every 256 bytes (capped),
bit flips and byte overwrites in the first 4 KB (metadata), a zeroed superblock. Each variant
is inspected with `inspect --deep --json --digest` (every file validated and every value read
in child processes) and ends in one of:
  correct read      exit 0 and the same JSON as the original (structure and every value's digest)
  changed read      exit 0 but different names, axes, shapes or values: a silent change
  clean error       exit 1 with only wam-separability's one-line messages (no HDF5-DIAG)
  contained crash   exit 5 with one "crashed while reading FILE:/object" line (HDF5 crashed in a child)
  stopped hang      exit 5 with one "hung while reading FILE:/object" line (a child made no progress for
                    4 s, --timeout, and was stopped)
  signal / hang     the process itself died of a signal / took over 20 s
Signals, hangs and other exits fail the test, and so does a changed read of a checksummed
source; the legacy source's changed reads cannot be detected by any reader and are only counted.
"""
import json
import os
import random
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import h5py
import numpy as np

cli, example, work = sys.argv[1], sys.argv[2], sys.argv[3]
os.makedirs(work, exist_ok=True)
small = os.path.join(work, "small_f16.h5")
subprocess.run([cli, "synth", "-o", small, "--n-tasks", "2", "--n-layers", "3", "--n-timesteps", "2", "--pairs", "8",
                "--dim", "32", "--dtype", "float16", "--groups", "0,1", "--perturbations", "camera"], check=True,
               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def write_h5py_dump(path, recommended):
    """Two tasks, L = 3, T = 2, D = 16, explicit pairs: as FORMAT.md's example, or with h5py's defaults."""
    rng = np.random.default_rng(6)
    text = np.bytes_ if recommended else str
    with h5py.File(path, "w", **({"libver": ("v110", "v110")} if recommended else {})) as f:
        f.attrs["format_version"] = 1
        f.attrs["model"] = text("hooked-wam")
        f.attrs["module"] = text("action")
        f.create_dataset("layers", data=np.arange(3), fletcher32=recommended)
        f.create_dataset("timesteps", data=np.arange(2, dtype=np.float64), fletcher32=recommended)
        for task in ("task_0", "task_1"):
            g = f.create_group(f"perturbations/camera/{task}")
            for name in ("pos", "neg"):
                x = rng.standard_normal((6, 3, 2, 16)).astype(np.float32)
                g.create_dataset(name, data=x, chunks=(6, 1, 1, 16), fletcher32=True)
            g.create_dataset("pairs", data=np.array([[i, (i + 1) % 6] for i in range(6)]), fletcher32=recommended)


recommended, legacy = os.path.join(work, "h5py_recommended.h5"), os.path.join(work, "h5py_legacy.h5")
write_h5py_dump(recommended, True)
write_h5py_dump(legacy, False)
# (name, file, metadata checksummed, (truncations at most, bit flips, overwrites)); the legacy
# format, where damage can reach HDF5 unchecked, gets the most.
SOURCES = (("example", example, True, (24, 60, 30)), ("small_f16", small, True, (24, 60, 30)),
           ("h5py_recommended", recommended, True, (24, 60, 30)), ("h5py_legacy", legacy, False, (40, 120, 60)))
INSPECT = ["inspect", "--deep", "--timeout", "4", "--json", "--digest"]


def variants(name, data, rng, sizes):
    MAX_TRUNCATIONS, FLIPS, OVERWRITES = sizes
    cuts = list(range(0, len(data), 256))
    if len(cuts) > MAX_TRUNCATIONS:  # keep the first 4 KB densely, then spread the rest evenly
        head = [c for c in cuts if c < 4096][: MAX_TRUNCATIONS // 2]
        rest = [c for c in cuts if c >= 4096]
        step = max(1, len(rest) // (MAX_TRUNCATIONS - len(head)))
        cuts = head + rest[::step][: MAX_TRUNCATIONS - len(head)]
    for cut in cuts:
        yield f"{name}_trunc_{cut}", data[:cut]
    limit = min(4096, len(data))
    for i in range(FLIPS):
        at, bit = rng.randrange(limit), rng.randrange(8)
        mutated = bytearray(data)
        mutated[at] ^= 1 << bit
        yield f"{name}_flip_{i}_{at}_{bit}", bytes(mutated)
    for i in range(OVERWRITES):
        at, length = rng.randrange(limit), rng.choice((1, 2, 4, 8))
        mutated = bytearray(data)
        mutated[at:at + length] = bytes(rng.choice((0x00, 0xFF, rng.randrange(256))) for _ in range(length))
        yield f"{name}_overwrite_{i}_{at}", bytes(mutated[: len(data)])
    mutated = bytearray(data)
    mutated[:96] = bytes(96)
    yield f"{name}_zero_superblock", bytes(mutated)


def normalized(text):
    """The JSON without what a mutation may change harmlessly: the file's path and size."""
    report = json.loads(text)
    for entry in report["files"]:
        entry.pop("path", None)
        entry.pop("size_on_disk", None)
    return report


def differences(got, want):
    if len(got["files"]) != len(want["files"]):
        return "different number of files"
    found = []
    for g, w in zip(got["files"], want["files"]):
        found += [k for k in w if k != "tasks" and g.get(k) != w[k]]
        if len(g["tasks"]) != len(w["tasks"]):
            found.append(f"{len(g['tasks'])} tasks instead of {len(w['tasks'])}")
        else:
            found += [f"{w['group']}:{k}" for gt, wt in zip(g["tasks"], w["tasks"]) for k in wt if gt.get(k) != wt[k]]
    return ", ".join(found)


def run(path, reference):
    try:
        result = subprocess.run([cli] + INSPECT + [path], capture_output=True, text=True, errors="replace", timeout=20)
    except subprocess.TimeoutExpired:
        return "hang", ""
    lines = result.stderr.splitlines()
    ours = bool(lines) and all(l.startswith("wam-separability: ") for l in lines) and "HDF5-DIAG" not in result.stderr
    if result.returncode < 0 or result.returncode >= 128:
        return "signal", result.stderr[-300:]
    # A valid read may warn about its layout (h5py's variable-length strings), one line each.
    if result.returncode == 0 and all(l.startswith("wam-separability: warning: ") for l in lines):
        try:
            diff = differences(normalized(result.stdout), reference)
        except (ValueError, KeyError) as error:
            return "bad_exit", f"rc 0 with unreadable JSON: {error}"
        return ("read", "") if not diff else ("changed", diff)
    if result.returncode == 1 and ours:
        return "error", ""
    stopped = [l for l in lines if "crashed while reading" in l or "hung while reading" in l]
    if result.returncode == 5 and ours and len(stopped) == 1:
        return ("contained" if "crashed" in stopped[0] else "stopped"), stopped[0]
    return "bad_exit", f"rc {result.returncode}: {result.stderr[-300:]}"


rng = random.Random(6)
jobs = []
for name, source, checksummed, sizes in SOURCES:
    original = subprocess.run([cli] + INSPECT + [source], capture_output=True, text=True)
    if original.returncode != 0:
        sys.exit(f"the unmutated {source} does not inspect cleanly: {original.stderr}")
    reference = normalized(original.stdout)
    data = open(source, "rb").read()
    for variant, content in variants(name, data, rng, sizes):
        path = os.path.join(work, variant + ".h5")
        with open(path, "wb") as f:
            f.write(content)
        jobs.append((name, checksummed, path, reference))
with ThreadPoolExecutor(max_workers=2) as pool:
    outcomes = list(pool.map(lambda job: run(*job[2:]), jobs))
kinds = ("read", "changed", "error", "contained", "stopped", "signal", "hang", "bad_exit")
failures, notes = [], []
counts = {name: {k: 0 for k in kinds} for name, _, _, _ in SOURCES}
for (name, checksummed, path, _), (kind, detail) in zip(jobs, outcomes):
    counts[name][kind] += 1
    if kind in ("signal", "hang", "bad_exit") or (kind == "changed" and checksummed):
        failures.append(f"{os.path.basename(path)}: {kind} {detail}")
        continue
    if kind in ("contained", "stopped", "changed"):
        notes.append(f"{kind} {os.path.basename(path)}: {detail}")
    os.remove(path)


def line(label, c, n):
    return (f"{label}: variants {n}, correct reads {c['read']}, changed reads {c['changed']}, clean errors {c['error']}, "
            f"contained crashes {c['contained']}, stopped hangs {c['stopped']}, signals {c['signal']}, hangs {c['hang']}, "
            f"other exits {c['bad_exit']}")


for name, _, checksummed, _ in SOURCES:
    print(line(f"{name}{'' if checksummed else ' (legacy format)'}", counts[name], sum(counts[name].values())))
print(line("all", {k: sum(c[k] for c in counts.values()) for k in kinds}, len(jobs)))
for note in notes:
    print(note)
for failure in failures[:40]:
    print("FAIL", failure)
sys.exit(1 if failures else 0)
