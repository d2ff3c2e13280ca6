"""Mutates valid dumps and checks that the CLI never crashes or hangs on any variant.

usage: mutate_corpus.py CLI EXAMPLE_DUMP WORK_DIR
Mutations of data/example.h5 and of a small chunked float16 dump made by `synth`: truncations
every 256 bytes (capped), bit flips and byte overwrites in the first 4 KB (metadata), a zeroed
superblock. Every variant must end in exit 0 or in exit 1 with only wam-separability's own
one-line messages; a signal (exit >= 128 or negative) or a hang (10 s) fails the test.
"""
import os
import random
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

cli, example, work = sys.argv[1], sys.argv[2], sys.argv[3]
os.makedirs(work, exist_ok=True)
small = os.path.join(work, "small_f16.h5")
subprocess.run([cli, "synth", "-o", small, "--tasks", "2", "--layers", "3", "--timesteps", "2", "--pairs", "8",
                "--dim", "32", "--dtype", "float16", "--groups", "0,1", "--perturbations", "camera"], check=True,
               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
MAX_TRUNCATIONS, FLIPS, OVERWRITES = 40, 120, 60


def variants(name, data, rng):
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


def run(path):
    try:
        result = subprocess.run([cli, "inspect", path], capture_output=True, text=True, errors="replace", timeout=10)
    except subprocess.TimeoutExpired:
        return "hang", ""
    lines = result.stderr.splitlines()
    if result.returncode < 0 or result.returncode >= 128:
        return "signal", result.stderr[-300:]
    if result.returncode == 0:
        return "read", ""
    if result.returncode == 1 and lines and all(l.startswith("wam-separability: ") for l in lines) \
            and "HDF5-DIAG" not in result.stderr:
        return "error", ""
    return "bad_exit", f"rc {result.returncode}: {result.stderr[-300:]}"


rng = random.Random(6)
jobs = []
for name, source in (("example", example), ("small_f16", small)):
    data = open(source, "rb").read()
    for variant, content in variants(name, data, rng):
        path = os.path.join(work, variant + ".h5")
        with open(path, "wb") as f:
            f.write(content)
        jobs.append(path)
with ThreadPoolExecutor(max_workers=4) as pool:
    outcomes = list(pool.map(run, jobs))
counts = {k: 0 for k in ("read", "error", "signal", "hang", "bad_exit")}
failures = []
for path, (kind, detail) in zip(jobs, outcomes):
    counts[kind] += 1
    if kind in ("signal", "hang", "bad_exit"):
        failures.append(f"{os.path.basename(path)}: {kind} {detail}")
    else:
        os.remove(path)
print(f"variants {len(jobs)}, clean errors {counts['error']}, correct reads {counts['read']}, "
      f"signals {counts['signal']}, hangs {counts['hang']}, other exits {counts['bad_exit']}")
for failure in failures[:20]:
    print("FAIL", failure)
sys.exit(1 if failures else 0)
