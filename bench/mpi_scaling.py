"""Strong scaling under MPI on one machine: ranks x threads = cores (README "MPI", docs/mpi-scaling.md).

usage: /usr/bin/python3 bench/mpi_scaling.py [--build build] [--cores 2] [--repeats 3]
Times (best wall of --repeats, interleaved) on dumps made once in /tmp/wam-bench:
  * a sweep: `pairwise` (10 tasks, 8 layers x 2 timesteps, 30 pairs, D = 512, K = 100 permutations),
  * a basis: `basis --pool-tasks --layer-groups 0-3` (4 tasks x 4 layers x 32 pairs x 128 rows = 65 536
    rows of D = 512: 4 row chunks),
with the plain CLI at --threads C and the MPI CLI (tests/wam-separability-mpi) at R = 1 x 1 thread,
R = 1 x C threads and R = C x 1 thread, and prints the times, the ratios t(R = 1 x C) / t(R = C x 1)
(ranks x threads = cores: 1 is the ideal on one machine) and t(R = 1 x 1) / t(R = C x 1) (ranks alone),
the start-up of mpirun and the bytes each rank sent (WAM_MPI_STATS=1): the inputs of the model in
docs/mpi-scaling.md.
"""
import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

from bench_util import run

SWEEP = ["--n-tasks", "10", "--n-layers", "8", "--n-timesteps", "2", "--pairs", "30", "--dim", "512", "--no-checksum"]
ROWS = ["--n-tasks", "4", "--n-layers", "4", "--n-timesteps", "1", "--pairs", "32", "--rows", "128", "--dim", "512", "--groups", "0,1;2,3",
        "--no-checksum"]
# mpi_yield_when_idle: a rank waiting in a collective yields its core instead of spinning on it (the
# default spins, which on a machine with more busy processes than cores takes time from the ranks still working).
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", WAM_MPI_STATS="1",
           OMPI_MCA_mpi_yield_when_idle="1")


def timed(cmd):
    """(wall seconds, CPU seconds of the command and every rank, bytes sent per rank)."""
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        start = time.perf_counter()
        child = subprocess.Popen(cmd, stdout=out, stderr=err, env=ENV, text=True)
        _, status, usage = os.wait4(child.pid, 0)  # mpirun's usage includes the ranks it reaped
        seconds = time.perf_counter() - start
        err.seek(0)
        stderr = err.read()
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{stderr}")
    return seconds, usage.ru_utime + usage.ru_stime, [int(m) for m in re.findall(r"sent (\d+) bytes", stderr)]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build", default="build")
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    plain = os.path.join(args.build, "cli", "wam-separability")
    mpi = os.path.join(args.build, "tests", "wam-separability-mpi")
    mpirun = shutil.which("mpirun")
    for tool in (plain, mpi):
        if not os.access(tool, os.X_OK):
            sys.exit(f"{tool}: not found; build it (cmake --build {args.build} --target wam-separability wam-separability-mpi)")
    if not mpirun:
        sys.exit("mpirun not found: apt-get install openmpi-bin libopenmpi-dev")
    os.makedirs("/tmp/wam-bench", exist_ok=True)
    dumps = {"sweep": "/tmp/wam-bench/mpi_sweep.h5", "rows": "/tmp/wam-bench/mpi_rows.h5"}
    for name, spec in (("sweep", SWEEP), ("rows", ROWS)):
        if not os.path.exists(dumps[name]):
            run([plain, "synth", "-o", dumps[name]] + spec)
    C = args.cores
    with tempfile.TemporaryDirectory() as out:
        jobs = {
            "pairwise": ["pairwise", dumps["sweep"], "--permutations", "100", "-o", os.path.join(out, "pw")],
            "basis": ["basis", dumps["rows"], "-k", "32", "--pool-tasks", "--layer-groups", "0-3", "-o", os.path.join(out, "b.h5")],
        }
        startup = min(timed([mpirun, "--oversubscribe", "-n", str(C), mpi, "--version"])[0] for _ in range(args.repeats))
        print(f"load average before: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        print(f"mpirun -n {C} start-up and exit: {startup:.2f} s")
        print(f"{'job':<10} {'plain t=' + str(C):>10} {'R=1 t=1':>8} {'R=1 t=' + str(C):>8} {'R=' + str(C) + ' t=1':>8} "
              f"{'(1x' + str(C) + ')/(' + str(C) + 'x1)':>12} {'(1x1)/(' + str(C) + 'x1)':>12}  bytes sent per rank (R = {C})")
        for name, command in jobs.items():
            best = {"plain": float("inf"), "r1t1": float("inf"), "r1": float("inf"), "rc": float("inf")}
            cpu = {"r1t1": float("inf"), "rc": float("inf")}
            sent = []
            for _ in range(args.repeats):  # interleaved: a burst of load elsewhere does not fall on one setting only
                best["plain"] = min(best["plain"], timed([plain] + command + ["--threads", str(C)])[0])
                seconds, cpu_seconds, _ = timed([mpirun, "--oversubscribe", "-n", "1", mpi] + command + ["--threads", "1"])
                best["r1t1"], cpu["r1t1"] = min(best["r1t1"], seconds), min(cpu["r1t1"], cpu_seconds)
                best["r1"] = min(best["r1"], timed([mpirun, "--oversubscribe", "-n", "1", mpi] + command + ["--threads", str(C)])[0])
                seconds, cpu_seconds, sent = timed([mpirun, "--oversubscribe", "-n", str(C), mpi] + command + ["--threads", "1"])
                best["rc"], cpu["rc"] = min(best["rc"], seconds), min(cpu["rc"], cpu_seconds)
            print(f"{name:<10} {best['plain']:>10.2f} {best['r1t1']:>8.2f} {best['r1']:>8.2f} {best['rc']:>8.2f} "
                  f"{best['r1'] / best['rc']:>12.2f} {best['r1t1'] / best['rc']:>12.2f}  {', '.join(str(s) for s in sent)}")
            print(f"{'':<10} CPU s: R=1 t=1 {cpu['r1t1']:.2f}, R={C} t=1 {cpu['rc']:.2f} (all ranks)")

if __name__ == "__main__":
    main()
