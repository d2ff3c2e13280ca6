#!/usr/bin/env python3
"""What `analyze --figures` costs: times `wam-separability analyze DUMP -o DIR` without and with
`--figures`, RUNS times each, alternating, for one or more builds of the tool, and prints per build
the median wall-clock time and CPU time (user + sys of the process and its children) of both and
their difference (issue 31 item 4; docs/scaling.md, "Figures").

usage: figures_bench.py [--runs 3] [--dump data/example.h5] LABEL=CLI[,runs=N][,VAR=VALUE] ...

VAR=VALUE settings go to the build's environment (e.g. WAM_NOTEBOOK_DIR); runs=N overrides --runs
for that build. Every run is printed as it ends, so a cut-short invocation still says what it measured.

e.g. before / after in one invocation, on the same machine:
  bench/figures_bench.py before=/tmp/old/wam-separability,WAM_NOTEBOOK_DIR=/tmp/old/notebooks \\
                         after=build/cli/wam-separability
Jupyter's, IPython's and matplotlib's state go to a temporary folder, not the user's.
"""
import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def build(text):
    label, _, rest = text.partition("=")
    cli, *settings = rest.split(",")
    if not label or not cli or not all("=" in setting for setting in settings):
        raise argparse.ArgumentTypeError(f"{text}: expected LABEL=CLI[,runs=N][,VAR=VALUE]")
    env = dict(setting.split("=", 1) for setting in settings)
    runs = env.pop("runs", None)
    return label, cli, env, None if runs is None else int(runs)


def timed(command, env):
    """(wall seconds, CPU seconds of the command and its children) of one run; fails on a non-zero exit."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    run = subprocess.run(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if run.returncode != 0:
        sys.exit(f"{' '.join(map(str, command))}: exit {run.returncode}: {run.stderr.strip()}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("builds", nargs="+", type=build, metavar="LABEL=CLI[,runs=N][,VAR=VALUE]")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--dump", default=str(ROOT / "data/example.h5"))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="figures-bench-") as work:
        state = {"MPLCONFIGDIR": f"{work}/mpl", "IPYTHONDIR": f"{work}/ipython", "JUPYTER_RUNTIME_DIR": f"{work}/runtime",
                 "JUPYTER_DATA_DIR": f"{work}/data", "JUPYTER_CONFIG_DIR": f"{work}/config", "PYDEVD_DISABLE_FILE_VALIDATION": "1"}
        print(f"{args.dump}, {args.runs} runs each, alternating; {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} at the start")
        results = {}
        for run in range(max(runs or args.runs for *_, runs in args.builds)):
            for label, cli, settings, runs in args.builds:
                if run >= (runs or args.runs):
                    continue
                env = dict(os.environ, **state, **settings)
                for figures in (False, True):
                    command = [cli, "analyze", args.dump, "-o", f"{work}/{label}_{run}_{int(figures)}"] + (["--figures"] if figures else [])
                    wall, cpu = timed(command, env)
                    results.setdefault((label, figures), []).append((wall, cpu))
                    print(f"  {label} run {run + 1} {'--figures' if figures else 'plain    '}: {wall:.2f} s wall, {cpu:.2f} s CPU, "
                          f"load {os.getloadavg()[0]:.1f}", flush=True)
        print(f"{'build':<12} {'plain wall':>10} {'figures wall':>12} {'difference':>10}   {'plain CPU':>9} {'figures CPU':>11} {'difference':>10}")
        for label, *_ in args.builds:
            plain, drawn = results[(label, False)], results[(label, True)]
            wall = [statistics.median(w for w, _ in runs) for runs in (plain, drawn)]
            cpu = [statistics.median(c for _, c in runs) for runs in (plain, drawn)]
            print(f"{label:<12} {wall[0]:>9.2f}s {wall[1]:>11.2f}s {wall[1] - wall[0]:>9.2f}s   "
                  f"{cpu[0]:>8.2f}s {cpu[1]:>10.2f}s {cpu[1] - cpu[0]:>9.2f}s")
        print(f"load average {os.getloadavg()[0]:.1f} at the end; medians of the runs above")


if __name__ == "__main__":
    main()
