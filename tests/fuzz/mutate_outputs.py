"""The fuzz round over the files the project writes and reads back (issue 26): basis, dynamics and
gains files, mutated and given to every command that reads them and to the Python readers.

usage: mutate_outputs.py CLI WORK_DIR [--mutants N] [--seed S] [--jobs J] [--timeout S] [--findings DIR]
                         [--targets a,b,...]

Sources, made in WORK_DIR with the CLI and the package (PYTHONPATH must hold build/python): a small
`synth` dump, its `basis` output, a dynamics file from `wamsep.write_dynamics` (with per-input maps)
and one from the `dynamics` command, and the `lqr` gains of the basis and the first. Each mutant is
one source with one mutation: bit flips (1 to 8 bits, half of them in the first 4 KB, where the
superblock and the root's headers are), byte sets (1 to 8 bytes set to 0x00, 0xFF or a random
value), a zeroed range (16 to 512 bytes), a swap of two ranges (4 to 64 bytes), a truncation, or a
metadata flip (a bit in one of the file's object-header or B-tree signatures' neighbourhood: "OHDR",
"OCHK", "TREE", "HEAP", "SNOD", "BTHD", "FRHP", "GCOL", "FADB", "EAHD", found in the bytes).

Targets, N mutants each (the mutants of one source are shared by the targets that read it):
  lqr-basis      lqr MUTANT basis      dynamics(py)  -o OUT.h5
  lqr-dynamics   lqr basis             MUTANT dynamics (py or cli)  -o OUT.h5
  dynamics       dynamics dump         MUTANT basis  -o OUT.h5
  overlap        overlap MUTANT dynamics(py, with /A_inputs) --sources inputs --top 2 -o OUT
  read_gains     wamsep.read_gains(MUTANT gains)  in a worker process (the reader's own containment)
  read_bases     wamsep.read_bases(MUTANT basis)  in a worker process
Each run ends as one of: ok (exit 0), error (exit 1 or 2 with one line of ours), contained (exit 5:
a crash or hang of HDF5 in a child, one line), or a finding: signal (the process died of one),
hang (no exit within --timeout, default 30 s), exit3 (internal error), nonfinite (exit 0 and an
output marked complete holding a value that is not finite), other (another exit or a message that
is not one line of ours). Findings are copied to --findings DIR (default WORK_DIR/findings) as
TARGET_SOURCE_MUTATION.h5. Prints a table of the counts; exit status 1 when there is a finding.
"""
import argparse
import concurrent.futures
import json
import os
import random
import select
import shutil
import subprocess
import sys
import time

import h5py
import numpy as np

SIGNATURES = (b"OHDR", b"OCHK", b"TREE", b"HEAP", b"SNOD", b"BTHD", b"BTLF", b"FRHP", b"FHDB", b"GCOL", b"FADB",
              b"EAHD", b"EADB", b"FAHD", b"FSHD")
TARGETS = {  # target: (source kinds it mutates)
    "lqr-basis": ("basis",), "lqr-dynamics": ("dynamics_py", "dynamics_cli"), "dynamics": ("basis",),
    "overlap": ("dynamics_py",), "read_gains": ("gains",), "read_bases": ("basis",),
}
CLEAN = ("ok", "error", "contained")
FINDINGS = ("signal", "hang", "exit3", "nonfinite", "other")


def parse():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("cli")
    parser.add_argument("work")
    parser.add_argument("--mutants", type=int, default=100, help="mutants per target (default 100)")
    parser.add_argument("--seed", type=int, default=26)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--timeout", type=float, default=30)
    parser.add_argument("--findings", default=None)
    parser.add_argument("--targets", default=",".join(TARGETS))
    return parser.parse_args()


def run_checked(cli, *args):
    result = subprocess.run([cli, *map(str, args)], capture_output=True, text=True, timeout=300)
    if result.returncode != 0:
        sys.exit(f"making the sources: wam-separability {' '.join(map(str, args))}: exit {result.returncode}\n{result.stderr}")


def make_sources(cli, work):
    import wamsep

    paths = {name: os.path.join(work, f"source_{name}.h5") for name in ("dump", "basis", "dynamics_py", "dynamics_cli", "gains")}
    run_checked(cli, "synth", "-o", paths["dump"], "--tasks", "1", "--layers", "3", "--timesteps", "2", "--pairs", "12",
                "--dim", "24", "--groups", "none")
    run_checked(cli, "basis", paths["dump"], "-k", "3", "-o", paths["basis"])
    bases = wamsep.read_bases(paths["basis"], trusted=True)
    layers = sorted({int(layer) for b in bases for layer in b.layers})
    timesteps = sorted({b.timestep for b in bases}, reverse=True)
    first = bases.bases[0]
    T, L, k = len(timesteps), len(layers) - 1, first.k
    rng = np.random.default_rng(5)
    A_inputs = 0.5 * rng.standard_normal((4, T, L, k, k))
    wamsep.write_dynamics(paths["dynamics_py"], layers=layers, timesteps=timesteps, A=A_inputs.mean(axis=0),
                          z_nominal=rng.standard_normal((T, L + 1, k)), A_inputs=A_inputs, model=first.model,
                          perturbation=first.perturbation, task=first.task, source="fuzz")
    run_checked(cli, "dynamics", paths["dump"], paths["basis"], "-o", paths["dynamics_cli"])
    run_checked(cli, "lqr", paths["basis"], paths["dynamics_py"], "-o", paths["gains"])
    return paths


def mutate(data, rng):
    """(name, mutated bytes) for one random mutation of data."""
    data = bytearray(data)
    n = len(data)
    kind = rng.choice(("flip", "flip", "byte", "zero", "swap", "truncate", "flip_meta", "flip_meta"))
    if kind == "flip":
        for _ in range(rng.randint(1, 8)):
            at = rng.randrange(min(n, 4096)) if rng.random() < 0.5 else rng.randrange(n)
            data[at] ^= 1 << rng.randrange(8)
        return f"flip{at}", bytes(data)
    if kind == "byte":
        at, length = rng.randrange(n), rng.randint(1, 8)
        value = rng.choice((0x00, 0xFF, rng.randrange(256)))
        data[at:at + length] = bytes([value]) * min(length, n - at)
        return f"byte{at}", bytes(data)
    if kind == "zero":
        at, length = rng.randrange(n), rng.randint(16, 512)
        data[at:at + length] = bytes(min(length, n - at))
        return f"zero{at}", bytes(data)
    if kind == "swap":
        length = rng.randint(4, 64)
        a, b = rng.randrange(n - length), rng.randrange(n - length)
        data[a:a + length], data[b:b + length] = data[b:b + length], data[a:a + length]
        return f"swap{a}_{b}", bytes(data)
    if kind == "truncate":
        at = rng.randrange(n)
        return f"trunc{at}", bytes(data[:at])
    found = [i for s in SIGNATURES for i in _positions(data, s)]
    at = (rng.choice(found) if found else 0) + rng.randrange(4, 64)
    at = min(at, n - 1)
    data[at] ^= 1 << rng.randrange(8)
    return f"meta{at}", bytes(data)


def _positions(data, signature):
    start = 0
    while True:
        i = data.find(signature, start)
        if i < 0:
            return
        yield i
        start = i + 1


def nonfinite_complete(paths):
    """The first output file marked complete that holds a non-finite value, or None."""
    for path in paths:
        if not path.endswith(".h5") or not os.path.exists(path):
            continue
        with h5py.File(path, "r") as f:
            if not bool(f.attrs.get("complete", False)):
                continue
            found = []

            def visit(name, obj):
                if isinstance(obj, h5py.Dataset) and obj.dtype.kind == "f" and not np.isfinite(obj[()]).all():
                    found.append(name)
            f.visititems(visit)
            if found:
                return f"{os.path.basename(path)}:/{found[0]}"
    return None


def classify(rc, stderr, outputs):
    lines = [l for l in stderr.splitlines() if l.strip()]
    ours = len(lines) == 1 and lines[0].startswith("wam-separability: ") or not lines
    if rc is None:
        return "hang", ""
    if rc < 0 or rc >= 128:
        return "signal", f"rc {rc}"
    if rc == 3:
        return "exit3", lines[-1][:200] if lines else ""
    if rc == 0:
        where = nonfinite_complete(outputs)
        return ("nonfinite", where) if where else ("ok", "")
    warnings = [l for l in lines if l.startswith("wam-separability: warning")]
    errors = [l for l in lines if l not in warnings]
    if rc in (1, 2, 5) and len(errors) == 1 and errors[0].startswith("wam-separability: "):
        return ("contained" if rc == 5 else "error"), ""
    return "other", f"rc {rc}: {' | '.join(lines)[:200]}"


def run_cli(cli, args, outputs, timeout):
    for path in outputs:
        if os.path.exists(path):
            os.unlink(path)
    try:
        result = subprocess.run([cli, *args], capture_output=True, text=True, errors="replace", timeout=timeout,
                                stdin=subprocess.DEVNULL)
        outcome = classify(result.returncode, result.stderr, outputs)
    except subprocess.TimeoutExpired:
        outcome = classify(None, "", [])
    for prefix in outputs:  # the output set (overlap: OUT.h5, .csv, .json, ...)
        stem = prefix[:-3]
        folder = os.path.dirname(stem)
        for name in os.listdir(folder):
            if os.path.join(folder, name).startswith(stem + "."):
                os.unlink(os.path.join(folder, name))
    return outcome


WORKER = r"""
import sys, traceback
import wamsep
read = {"read_gains": wamsep.read_gains, "read_bases": wamsep.read_bases}[sys.argv[1]]
print("ready", flush=True)
for line in sys.stdin:
    path = line.rstrip("\n")
    try:
        read(path)
        outcome = "ok"
    except ValueError as error:
        text = str(error)
        outcome = "contained" if ("crashed while reading" in text or "hung while reading" in text) else "error"
        if "\n" in text:
            outcome = "other multi-line ValueError"
    except Exception as error:
        outcome = f"other {type(error).__name__}: {' '.join(str(error).split())[:150]}"
    print(outcome, flush=True)
"""


class ReaderWorker:
    """One Python process that reads mutants with a wamsep reader (contained by the reader itself);
    a death or silence of the worker is an uncontained crash or hang, and a new worker takes over."""

    def __init__(self, target, timeout):
        self.target, self.timeout, self.process = target, timeout, None

    def _start(self):
        self.process = subprocess.Popen([sys.executable, "-c", WORKER, self.target], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        if self.process.stdout.readline() != "ready\n":
            sys.exit(f"{self.target}: the reader worker did not start (is build/python on PYTHONPATH?)")

    def read(self, path):
        if self.process is None or self.process.poll() is not None:
            self._start()
        self.process.stdin.write(path + "\n")
        self.process.stdin.flush()
        ready, _, _ = select.select([self.process.stdout], [], [], self.timeout)
        if not ready:
            self.process.kill()
            self.process.wait()
            self.process = None
            return "hang", ""
        line = self.process.stdout.readline().rstrip("\n")
        if not line:
            rc = self.process.wait()
            self.process = None
            return "signal", f"worker rc {rc}"
        kind, _, detail = line.partition(" ")
        return kind, detail

    def close(self):
        if self.process is not None and self.process.poll() is None:
            self.process.stdin.close()
            self.process.wait()


def main():
    options = parse()
    work = os.path.abspath(options.work)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    findings_dir = options.findings or os.path.join(work, "findings")
    os.makedirs(findings_dir, exist_ok=True)
    targets = [t for t in options.targets.split(",") if t]
    unknown = [t for t in targets if t not in TARGETS]
    if unknown:
        sys.exit(f"--targets: unknown {unknown}; expected some of {list(TARGETS)}")
    start = time.perf_counter()
    sources = make_sources(options.cli, work)
    data = {name: open(path, "rb").read() for name, path in sources.items()}
    rng = random.Random(options.seed)
    mutants = os.path.join(work, "mutants")
    os.makedirs(mutants)
    jobs = []  # (target, source kind, mutation, path)
    for target in targets:
        kinds = TARGETS[target]
        for i in range(options.mutants):
            kind = kinds[i % len(kinds)]
            name, content = mutate(data[kind], rng)
            path = os.path.join(mutants, f"{target}_{kind}_{i:05d}_{name}.h5")
            with open(path, "wb") as f:
                f.write(content)
            jobs.append((target, kind, name, path))

    def cli_job(job, slot):
        target, kind, _, path = job
        out = os.path.join(work, f"out_{slot}")
        if target == "lqr-basis":
            args, outputs = ["lqr", path, sources["dynamics_py"], "-o", out + ".h5"], [out + ".h5"]
        elif target == "lqr-dynamics":
            args, outputs = ["lqr", sources["basis"], path, "-o", out + ".h5"], [out + ".h5"]
        elif target == "dynamics":
            args, outputs = ["dynamics", sources["dump"], path, "-o", out + ".h5"], [out + ".h5"]
        else:
            args, outputs = ["overlap", path, "--sources", "inputs", "--top", "2", "-o", out], [out + ".h5"]
        return run_cli(options.cli, args, outputs, options.timeout)

    outcomes = [None] * len(jobs)
    cli_indices = [i for i, job in enumerate(jobs) if not job[0].startswith("read_")]
    reader_indices = [i for i, job in enumerate(jobs) if job[0].startswith("read_")]
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, options.jobs)) as pool:
        futures = {pool.submit(cli_job, jobs[i], i): i for i in cli_indices}
        workers = {}
        for i in reader_indices:  # the readers run in this thread, beside the CLI's runs
            target = jobs[i][0]
            workers.setdefault(target, ReaderWorker(target, options.timeout))
            outcomes[i] = workers[target].read(jobs[i][3])
        for w in workers.values():
            w.close()
        for future, i in futures.items():
            outcomes[i] = future.result()
    counts = {t: {k: 0 for k in CLEAN + FINDINGS} for t in targets}
    found = []
    for (target, kind, name, path), (outcome, detail) in zip(jobs, outcomes):
        outcome = outcome if outcome in counts[target] else "other"
        counts[target][outcome] += 1
        if outcome in FINDINGS:
            found.append(f"{target} {os.path.basename(path)}: {outcome} {detail}")
            shutil.copyfile(path, os.path.join(findings_dir, os.path.basename(path)))
    header = f"{'target':14} {'mutants':>7} " + " ".join(f"{k:>9}" for k in CLEAN + FINDINGS)
    print(header)
    for t in targets:
        c = counts[t]
        print(f"{t:14} {sum(c.values()):7d} " + " ".join(f"{c[k]:9d}" for k in CLEAN + FINDINGS))
    print(f"{len(jobs)} runs in {time.perf_counter() - start:.0f} s; findings: {len(found)} (copied to {findings_dir})")
    for line in found[:60]:
        print("FINDING", line)
    shutil.rmtree(mutants, ignore_errors=True)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
