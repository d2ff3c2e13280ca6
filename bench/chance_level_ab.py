"""Before / after of the chance level in one invocation: two binaries, interleaved, medians.

usage: /usr/bin/python3 bench/chance_level_ab.py BEFORE_BIN AFTER_BIN [--dump PATH] [--repeats 3]
           [--commands separability,pairwise] [--threads 2] [--layers SPEC] [--output both|none|prefix]
On the paper-scale dump of bench_util.paper_dump (made by BEFORE_BIN's synth if absent), runs each
command with --permutations 0 (the plain sweep) and with the default K (read from --help), with -o to a
temporary prefix and / or without, under both binaries, round robin (before, after, before, after, ...)
so that both meet the same spells of load on a shared machine. Prints, per cell, the median wall and
CPU (user + system of the child) seconds of --repeats runs, the chance level's cost (default-K run /
plain run, per binary) and the after / before ratio. CPU time is the steadier figure on a loaded
machine: on 2 threads the wall time follows it when the machine is idle.
"""
import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

from bench_util import PAPER_DUMP, paper_dump


def default_permutations(tool):
    text = subprocess.run([tool, "separability", "--help"], capture_output=True, text=True, check=True).stdout
    return int(re.search(r"--permutations arg \(=(\d+)\)", text).group(1))


def timed(cmd):
    """(wall s, CPU s) of one run of cmd; its output is discarded, a failure stops the bench."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    err = proc.stderr.read().decode(errors="replace")
    proc.stderr.close()
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"{' '.join(cmd)} failed: {err.strip()[:400]}")
    return wall, usage.ru_utime + usage.ru_stime


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--dump", default=PAPER_DUMP)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--commands", default="separability,pairwise")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--layers", default=None, help="a --layers spec to run on fewer rows (default: all)")
    ap.add_argument("--output", choices=["both", "none", "prefix"], default="both")
    args = ap.parse_args()
    tools = {"before": os.path.realpath(args.before), "after": os.path.realpath(args.after)}
    paper_dump(tools["before"], args.dump)
    K = default_permutations(tools["after"])
    outputs = {"both": [False, True], "none": [False], "prefix": [True]}[args.output]
    tmp = tempfile.mkdtemp(prefix="chance_ab.")
    cells = [(c, k, o) for c in args.commands.split(",") for o in outputs for k in (0, K)]
    times = {(side, cell): [] for side in tools for cell in cells}
    for r in range(args.repeats):
        for cell in cells:
            command, k, with_output = cell
            for side, tool in tools.items():
                cmd = [tool, command, args.dump, "--threads", str(args.threads), "--permutations", str(k)]
                if args.layers:
                    cmd += ["--layers", args.layers]
                if with_output:
                    cmd += ["-o", os.path.join(tmp, f"{side}_{command}_{k}")]
                times[(side, cell)].append(timed(cmd))
                print(f"  {side} {command} K={k} -o={with_output}: {times[(side, cell)][-1][0]:.2f} s wall,"
                      f" {times[(side, cell)][-1][1]:.2f} s CPU", file=sys.stderr, flush=True)
        print(f"round {r + 1} of {args.repeats} done", file=sys.stderr, flush=True)
    med = {key: (statistics.median(t[0] for t in v), statistics.median(t[1] for t in v)) for key, v in times.items()}
    print(f"dump {args.dump}, {args.threads} threads, default K = {K}, medians of {args.repeats} interleaved runs")
    print(f"load average at the end: {os.getloadavg()[0]:.1f}")
    print("| command | -o | K | before wall s | before CPU s | after wall s | after CPU s | after / before (CPU) |")
    print("|---|---|---|---|---|---|---|---|")
    for cell in cells:
        b, a = med[("before", cell)], med[("after", cell)]
        print(f"| {cell[0]} | {'yes' if cell[2] else 'no'} | {cell[1]} | {b[0]:.2f} | {b[1]:.2f} | {a[0]:.2f} | {a[1]:.2f} |"
              f" {a[1] / b[1]:.2f} |")
    print("| command | -o | chance level / plain, before (wall, CPU) | after (wall, CPU) |")
    print("|---|---|---|---|")
    for command in args.commands.split(","):
        for o in outputs:
            ratio = {}
            for side in tools:
                plain, full = med[(side, (command, 0, o))], med[(side, (command, K, o))]
                ratio[side] = f"{full[0] / plain[0]:.2f}x, {full[1] / plain[1]:.2f}x"
            print(f"| {command} | {'yes' if o else 'no'} | {ratio['before']} | {ratio['after']} |")


if __name__ == "__main__":
    main()
