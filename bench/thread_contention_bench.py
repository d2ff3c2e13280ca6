"""Threads under contention: `--threads 2` against `--threads 1` while two busy loops hold the cores.

usage: /usr/bin/python3 bench/thread_contention_bench.py [--build build] [--repeats 3]
On a shared node other processes hold the cores; a descheduled thread must not stall the others at
every block. This starts two processes spinning on the cores, then times (best wall of --repeats,
interleaved so a burst of load elsewhere does not fall on one thread count only):
  * `basis data/example.h5 -k 4 --memory 64K --layers 0-3` (thousands of small blocks, each a hand-off
    between threads),
  * `separability data/example.h5`,
with --threads 1 and 2, and prints the ratio t(2) / t(1). Issue 12's target: at most 1.5.
"""
import argparse
import multiprocessing
import os
import sys
import tempfile

from bench_util import run

here = os.path.dirname(os.path.abspath(__file__))
TARGET = 1.5


def spin():
    while True:
        pass


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build", default="build")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    tool = os.path.join(args.build, "cli", "wam-separability")
    example = os.path.join(here, "..", "data", "example.h5")
    if not os.access(tool, os.X_OK):
        sys.exit(f"{tool}: not found; build it first (cmake --build {args.build} --target wam-separability)")
    busy = [multiprocessing.Process(target=spin, daemon=True) for _ in range(2)]
    for process in busy:
        process.start()
    failed = False
    try:
        with tempfile.TemporaryDirectory() as out:
            commands = {
                "basis": ["basis", example, "-k", "4", "--memory", "64K", "--layers", "0-3", "-o", os.path.join(out, "b.h5")],
                "separability": ["separability", example, "-o", os.path.join(out, "sep")],
            }
            print(f"{'command':<14} {'t(1) s':>8} {'t(2) s':>8} {'t(2)/t(1)':>10}  target <= {TARGET}")
            for name, command in commands.items():
                best = {1: float("inf"), 2: float("inf")}
                for _ in range(args.repeats):
                    for threads in (1, 2):
                        seconds, _, _ = run([tool] + command + ["--threads", str(threads)])
                        best[threads] = min(best[threads], seconds)
                ratio = best[2] / best[1]
                failed |= ratio > TARGET
                print(f"{name:<14} {best[1]:8.3f} {best[2]:8.3f} {ratio:10.2f}  {'ok' if ratio <= TARGET else 'ABOVE TARGET'}")
    finally:
        for process in busy:
            process.terminate()
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
