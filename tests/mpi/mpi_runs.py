"""The MPI CLI against the plain one (README "MPI"): every command's outputs under mpirun -n 1..4.

usage: mpi_runs.py CASE --plain BIN --mpi BIN --mpirun MPIRUN --work DIR

CASE is a command (separability, pairwise, groups, predict, analyze, basis): its files and stdout
must be byte-identical for R = 1, 2, 3, 4 and to the plain build's (basis: byte-identical for every
R; against the plain build within singular values 1e-6 relative and subspace cos^2 1 - 1e-9, where
a basis of several row chunks sums their Gram products in another order). Or a fault case
(fault_throw, fault_kill, fault_last_rank_nan, fault_last_rank_corrupt, fault_basis_last_rank,
fault_rank_inputs_differ: ranks that see other files under one name): the job ends with the failing rank's one line, a non-zero exit, no output file, and no hang.
"""
import argparse
import filecmp
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

TIMEOUT = 120

parser = argparse.ArgumentParser()
parser.add_argument("case")
parser.add_argument("--plain", required=True)
parser.add_argument("--mpi", required=True)
parser.add_argument("--mpirun", required=True)
parser.add_argument("--work", required=True)
args = parser.parse_args()
work = os.path.join(args.work, args.case)
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
failures = []


def check(condition, message):
    if not condition:
        failures.append(message)
        print("FAIL:", message)


def run(command, extra_env=None, expect=0):
    result = subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT, env=dict(env, **(extra_env or {})))
    if expect is not None and result.returncode != expect:
        sys.exit(f"{' '.join(command)}: exit {result.returncode}, expected {expect}\n{result.stderr}")
    return result


def mpirun(ranks, arguments, extra_env=None, expect=0):
    return run([args.mpirun, "--oversubscribe", "-n", str(ranks), args.mpi] + arguments, extra_env, expect)


def synth(name, *options):
    path = os.path.join(work, name)
    run([args.plain, "synth", "-o", path, "--seed", "3"] + list(options))
    return path


sweep_dump = lambda: synth("sweep.h5", "--n-tasks", "4", "--n-layers", "4", "--n-timesteps", "2", "--pairs", "8", "--dim", "32",
                           "--groups", "0,2;1,3")
basis_dump = lambda: synth("rows.h5", "--n-tasks", "3", "--n-layers", "3", "--n-timesteps", "1", "--pairs", "20", "--dim", "24",
                           "--rows", "300", "--groups", "0,1;2")
out_dir = os.path.join(work, "out")  # every run writes here (the options record the paths), then moves
COMMANDS = {
    "separability": (sweep_dump, lambda d: ["separability", d, "--threads", "1", "-o", os.path.join(out_dir, "run")]),
    "pairwise": (sweep_dump, lambda d: ["pairwise", d, "--threads", "1", "--permutations", "40", "-o", os.path.join(out_dir, "run")]),
    "groups": (sweep_dump, lambda d: ["groups", d, "--threads", "1", "-o", os.path.join(out_dir, "run")]),
    "predict": (sweep_dump, lambda d: ["predict", d, "--threads", "1", "-o", os.path.join(out_dir, "run")]),
    "analyze": (sweep_dump, lambda d: ["analyze", d, "--threads", "1", "--permutations", "30", "-o", out_dir]),
    "basis": (basis_dump, lambda d: ["basis", d, "--threads", "1", "-k", "8", "--pool-tasks", "--layer-groups", "0-1,2",
                                     "-o", os.path.join(out_dir, "run.h5")]),
    "basis_per_layer": (basis_dump, lambda d: ["basis", d, "--threads", "1", "-k", "8", "-o", os.path.join(out_dir, "run.h5")]),
}


def take_outputs(name):
    files = sorted(os.listdir(out_dir))
    check(files and not any(".tmp-" in f for f in files), f"{name}: outputs {files}")
    shutil.move(out_dir, os.path.join(work, name))
    os.makedirs(out_dir)
    return files


def same_files(a, b, files):
    for f in files:
        check(filecmp.cmp(os.path.join(work, a, f), os.path.join(work, b, f), shallow=False), f"{a}/{f} differs from {b}/{f}")


def close_bases(a, b):
    with h5py.File(os.path.join(work, a, "run.h5")) as x, h5py.File(os.path.join(work, b, "run.h5")) as y:
        names = sorted(x["bases"].keys())
        check(names == sorted(y["bases"].keys()), f"{a} and {b} hold other bases")
        for n in names:
            sx, sy = x[f"bases/{n}/singular_values"][...], y[f"bases/{n}/singular_values"][...]
            rel = np.max(np.abs(sx - sy) / np.maximum(np.abs(sx), 1e-300))
            check(rel <= 1e-6, f"basis {n}: singular values differ by {rel:.3g} (relative) between {a} and {b}")
            # V is stored as float32: its columns are orthonormal to float32 rounding only, so each is
            # orthonormalised (QR in double) before the principal angles are taken.
            rank = int(x[f"bases/{n}/rank"][()])
            vx, _ = np.linalg.qr(x[f"bases/{n}/V"][...].astype(np.float64)[:, :rank])
            vy, _ = np.linalg.qr(y[f"bases/{n}/V"][...].astype(np.float64)[:, :rank])
            cos2 = np.linalg.svd(vx.T @ vy, compute_uv=False) ** 2
            check(cos2.min() >= 1 - 1e-9, f"basis {n}: subspace cos^2 {cos2.min():.12f} between {a} and {b}")
            for d in ("actadd", "ez", "n_rows"):
                u, v = x[f"bases/{n}/{d}"][...], y[f"bases/{n}/{d}"][...]
                scale = max(float(np.max(np.abs(u))), 1e-300)
                check(np.max(np.abs(u - v)) <= 1e-6 * scale, f"basis {n}: {d} differs by {np.max(np.abs(u - v)):.3g} of {scale:.3g}")
        print(f"{len(names)} bases within tolerance between {a} and {b}")


def compare_command(case):
    make_dump, arguments = COMMANDS[case]
    dump = make_dump()
    os.makedirs(out_dir)
    plain = run([args.plain] + arguments(dump))
    files = take_outputs("plain")
    for ranks in (1, 2, 3, 4):
        result = mpirun(ranks, arguments(dump))
        check(take_outputs(f"r{ranks}") == files, f"R = {ranks}: other files")
        check(result.stdout == plain.stdout, f"R = {ranks}: stdout differs from the plain build's")
        check(result.stderr == plain.stderr, f"R = {ranks}: stderr {result.stderr!r}, the plain build's {plain.stderr!r}")
        same_files(f"r{ranks}", "r1", files)
        if case == "basis":  # bases of several row chunks: the Gram sums in another order than one process's
            close_bases(f"r{ranks}", "plain")
        else:  # basis_per_layer: every basis one chunk, computed whole by one rank as one process does
            same_files(f"r{ranks}", "plain", files)
    print(f"{case}: {len(files)} files, R = 1..4 " + ("byte-identical to R = 1, within tolerance of the plain build"
                                                       if case == "basis" else "byte-identical to R = 1 and the plain build"))


def no_outputs(name):
    left = os.listdir(out_dir)
    check(left == [], f"{name}: files left behind: {left}")


def our_lines(stderr):
    return [line for line in stderr.splitlines() if line.startswith("wam-separability")]


def expect_last_rank_failure(arguments, rank_counts, dump, obj, label):
    """For each R: exit 1, one line of ours naming rank R - 1 (the last, the only one reading the bad part),
    the dump and the object, and no output."""
    for ranks in rank_counts:
        result = mpirun(ranks, arguments, expect=None)
        lines = our_lines(result.stderr)
        check(result.returncode == 1, f"R = {ranks}: exit {result.returncode}, expected 1")
        check(len(lines) == 1 and f"rank {ranks - 1} of {ranks}: error: {dump}" in lines[0] and obj in lines[0],
              f"R = {ranks}: our lines {lines}")
        no_outputs(f"{label}R = {ranks}")
        print(f"{label}R = {ranks}: exit {result.returncode}: {lines}")


def fault(case):
    os.makedirs(out_dir)
    if case in ("fault_throw", "fault_kill"):
        dump = sweep_dump()
        kind = "throw" if case == "fault_throw" else "kill"
        for command in ("separability", "basis"):
            arguments = COMMANDS[command][1](dump)
            if command == "basis":
                arguments = ["basis", dump, "--threads", "1", "-k", "4", "-o", os.path.join(out_dir, "run.h5")]
            result = mpirun(3, arguments, {"WAM_TEST_RANK_FAULT": f"1:{kind}"}, expect=None)
            no_outputs(f"{case} {command}")
            if kind == "throw":
                lines = our_lines(result.stderr)
                check(result.returncode == 3, f"{command}: exit {result.returncode}, expected 3 (internal error)")
                check(len(lines) == 1 and "rank 1 of 3" in lines[0], f"{command}: our lines {lines}")
            else:
                check(result.returncode not in (0, None), f"{command}: exit {result.returncode} after a rank was killed")
                check("rank 1" in result.stderr and "signal 9" in result.stderr, f"{command}: mpirun's notice: {result.stderr}")
            print(f"{case} {command}: exit {result.returncode}: {our_lines(result.stderr) or result.stderr.strip().splitlines()[-2:]}")
        if kind == "throw":  # an error every rank meets (a bad option): rank 0's line alone, as the plain build's
            bad = ["separability", dump, "--permutations", "-3", "-o", os.path.join(out_dir, "run")]
            plain = run([args.plain] + bad, expect=2)
            result = mpirun(3, bad, expect=2)
            check(our_lines(result.stderr) == our_lines(plain.stderr), f"usage error: {our_lines(result.stderr)}")
            no_outputs("usage error")
            print(f"usage error: exit {result.returncode}: {our_lines(result.stderr)}")
        return
    if case in ("fault_last_rank_nan", "fault_last_rank_corrupt"):
        dump = sweep_dump()
        with h5py.File(dump, "r+") as f:
            data = f["perturbations/camera/task_3/neg"]
            if case == "fault_last_rank_nan":
                values = data[...]
                values[5, 3, 1, 7] = np.nan  # the last slab (task_3, layer 3, timestep 1): the last rank's
                data[...] = values
            else:
                last_chunk = data.id.get_num_chunks() - 1
                info = data.id.get_chunk_info(last_chunk)
        if case == "fault_last_rank_corrupt":
            check(info.chunk_offset[1:3] == (3, 1), f"the last chunk is {info.chunk_offset}, expected the last slab's")
            with open(dump, "r+b") as f:
                f.seek(info.byte_offset + 10)
                byte = f.read(1)
                f.seek(info.byte_offset + 10)
                f.write(bytes([byte[0] ^ 0xFF]))
        plain = run([args.plain] + COMMANDS["separability"][1](dump), expect=1)
        no_outputs("plain")
        expect_last_rank_failure(COMMANDS["separability"][1](dump), (2, 3, 4), dump, "task_3/neg", "")
        print("plain:", plain.stderr.strip())
        return
    if case == "fault_basis_last_rank":
        dump = basis_dump()
        with h5py.File(dump, "r+") as f:
            data = f["perturbations/camera/task_2/neg_rows"]
            data[19, 2, 0, 299, 3] = np.nan  # the last row of the last chunk of the pooled basis
        arguments = ["basis", dump, "--threads", "1", "-k", "8", "--pool-tasks", "--layer-groups", "0-2",
                     "-o", os.path.join(out_dir, "run.h5")]
        expect_last_rank_failure(arguments, (2, 4), dump, "task_2", "basis ")
        return
    if case == "fault_rank_inputs_differ":
        # The same name, other files: each rank runs in a folder of its own, holding its own copy
        # of run.h5 (rank 0's of seed 3, the others' of seed 4 or of other shapes).
        for variant, options in (("values", ["--seed", "4", "--pairs", "8"]), ("shape", ["--seed", "3", "--pairs", "9"])):
            for rank in range(3):
                folder = os.path.join(work, f"{variant}_rank{rank}")
                os.makedirs(folder, exist_ok=True)
                spec = ["--seed", "3", "--pairs", "8"] if rank == 0 else options
                run([args.plain, "synth", "-o", os.path.join(folder, "run.h5"), "--n-tasks", "2", "--n-layers", "2",
                     "--n-timesteps", "1", "--dim", "24", "--groups", "0;1"] + spec)
            script = (f'cd {work}/{variant}_rank$OMPI_COMM_WORLD_RANK && exec {args.mpi} separability run.h5 --threads 1 '
                      f'--permutations 3 -o {out_dir}/run')
            result = run([args.mpirun, "--oversubscribe", "-n", "3", "sh", "-c", script], expect=None)
            lines = our_lines(result.stderr)
            check(result.returncode == 1, f"{variant}: exit {result.returncode}, expected 1: {result.stderr}")
            check(len(lines) == 1 and "run.h5: differs between the ranks of the MPI job" in lines[0] and "rank 1 sees" in lines[0],
                  f"{variant}: our lines {lines}")
            no_outputs(f"{case} {variant}")
            print(f"{case} {variant}: exit {result.returncode}: {lines}")
        return
    sys.exit(f"unknown case {case}")


def rank_zero_alone():
    """synth (and inspect, lqr) split no work: rank 0 alone runs them, so the file is written once."""
    os.makedirs(out_dir)
    spec = ["synth", "-o", os.path.join(out_dir, "run.h5"), "--seed", "3", "--n-tasks", "2", "--n-layers", "2",
            "--n-timesteps", "1", "--pairs", "4", "--dim", "20", "--groups", "0;1"]
    run([args.plain] + spec)
    files = take_outputs("plain")
    mpirun(3, spec)
    check(take_outputs("r3") == files == ["run.h5"], "synth under mpirun: other files")
    same_files("r3", "plain", files)
    dump = os.path.join(work, "plain", "run.h5")
    inspected = mpirun(3, ["inspect", dump])
    check(inspected.stdout == run([args.plain, "inspect", dump]).stdout, "inspect under mpirun: other output")
    print("synth and inspect under mpirun -n 3: rank 0 alone, the plain build's dump and output")


if args.case == "rank_zero_alone":
    rank_zero_alone()
elif args.case in COMMANDS:
    compare_command(args.case)
else:
    fault(args.case)
if failures:
    sys.exit(f"{len(failures)} checks failed")
print("ok")
