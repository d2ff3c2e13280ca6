"""Paper-scale separability benchmark: wam-separability against scikit-learn, in one run.

usage: /usr/bin/python3 bench/separability_bench.py [--build build] [--dump PATH] [--pairwise]
Makes (once) a synth dump of 10 tasks x 28 layers x 5 timesteps x 30 pairs, D = 2048, stored
without checksums (the read floor of SPEC.md is an uncompressed, unfiltered dump), drops it from
the page cache and reads it back sequentially (every run then finds it cached alike), then times
  * reading every pooled slab (bench_read: the floor),
  * `wam-separability separability` (or `pairwise` with --pairwise) on 2 threads,
  * the same computation in scikit-learn (bench/sklearn_separability.py), run with
    OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE unset so that numpy uses its best kernels,
and prints both times, their ratio, the largest |delta hinge| per row, and peak RSS of each.
"""
import argparse
import csv
import os
import subprocess
import time

from bench_util import PAPER_DUMP, best_of, paper_dump, peer_env, run

here = os.path.dirname(os.path.abspath(__file__))
parser = argparse.ArgumentParser()
parser.add_argument("--build", default=os.path.join(here, "..", "build"))
parser.add_argument("--dump", default=PAPER_DUMP)
parser.add_argument("--pairwise", action="store_true")
parser.add_argument("--threads", type=int, default=2)
parser.add_argument("--modes", default="default,center", help="PCA modes to compare: default, center or both")
parser.add_argument("--openblas-dir", help="folder with OpenBLAS's libblas.so.3 / liblapack.so.3 for the reference's numpy "
                    "(LD_LIBRARY_PATH), where the system has only the reference BLAS (see bench/basis_bench.py)")
args = parser.parse_args()
tool = os.path.join(args.build, "cli", "wam-separability")
command = "pairwise" if args.pairwise else "separability"


size, _ = paper_dump(tool, args.dump)
_, _, read_out = run([os.path.join(args.build, "bench", "bench_read"), args.dump])
read_seconds = float(read_out.split(" in ")[1].split(" s")[0])
print(f"dump {args.dump}: {size:.0f} MB; {read_out.strip()}")

def task_groups(rows, threshold=0.25):
    """wam-separability's rule (analysis/task_grouping.cpp), per perturbation: the best-layer summary
    (min over layers of the mean over timesteps), complete linkage among tasks whose own loss is at
    most the threshold, merging the closest pair of clusters while its linkage is <= threshold."""
    cells = {}
    for (perturbation, task_set, layer, timestep), hinge in rows.items():
        cells.setdefault((perturbation, task_set), {}).setdefault(layer, []).append(hinge)
    summary = {key: min(sum(v) / len(v) for v in by_layer.values()) for key, by_layer in cells.items()}
    result = {}
    for perturbation in sorted({p for p, _ in summary}):
        tasks = sorted({t for p, t in summary if p == perturbation and "+" not in t}, key=lambda t: (len(t), t))

        def pooled(a, b):
            return summary[(perturbation, a)] if a == b else summary.get((perturbation, f"{a}+{b}"),
                                                                         summary.get((perturbation, f"{b}+{a}")))
        clusters = [[t] for t in tasks]
        while True:
            best = None
            for i in range(len(clusters)):
                for j in range(i + 1, len(clusters)):
                    if any(pooled(t, t) > threshold for t in clusters[i] + clusters[j]):
                        continue
                    d = max(pooled(a, b) for a in clusters[i] for b in clusters[j])
                    if best is None or d < best[0]:
                        best = (d, i, j)
            if best is None or not best[0] <= threshold:
                break
            _, i, j = best
            clusters[i] += clusters.pop(j)
        result[perturbation] = {frozenset(c) for c in clusters}
    return result


def read_bytes_of(cmd):
    """Bytes the command read through read(2)/pread(2) (rchar of /proc/PID/io, sampled until it exits)."""
    child = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rchar = 0
    while child.poll() is None:
        try:
            with open(f"/proc/{child.pid}/io") as f:
                rchar = max(rchar, int(next(line for line in f if line.startswith("rchar")).split()[1]))
        except (OSError, StopIteration, ValueError):
            pass
        time.sleep(0.002)
    return rchar


out_dir = os.path.dirname(args.dump)
for center in [mode == "center" for mode in args.modes.split(",")]:
    mode = "--center" if center else "default (uncentred)"
    prefix = os.path.join(out_dir, f"{command}{'_center' if center else ''}")
    # --permutations 0: the reference computes no chance level (bench/permutation_bench.py times that).
    cmd = [tool, command, args.dump, "--threads", str(args.threads), "--permutations", "0", "-o", prefix] + (["--center"] if center else [])
    ours = best_of(cmd)
    ours_read_bytes = read_bytes_of(cmd) if args.pairwise else 0
    env = peer_env(args.openblas_dir)
    ref_csv, tight_csv = prefix + "_sklearn.csv", prefix + "_sklearn_tight.csv"

    def reference(out_csv, tol):
        cmd = ["/usr/bin/python3", os.path.join(here, "sklearn_separability.py"), args.dump, out_csv, "--tol", tol]
        return run(cmd + (["--center"] if center else []) + (["--pairs-of-tasks"] if args.pairwise else []), env)

    ref_seconds, ref_rss, ref_out = reference(ref_csv, "1e-3")
    ref_compute = float(ref_out.split("elapsed ")[1].split()[0])
    kernels = ref_out.split("kernels ")[1].strip()
    # Accuracy against a tightly converged SVC (libsvm's default tol = 1e-3 stops early).
    reference(tight_csv, "1e-8")

    def load(path, key_cols):
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
        for r in rows:  # pairwise's task_a, task_b: the reference's "a+b" (a task alone: "a")
            if "task" not in r:
                r["task"] = r["task_a"] if r["task_a"] == r["task_b"] else f"{r['task_a']}+{r['task_b']}"
        return {(r[key_cols[0]], r[key_cols[1]], int(r[key_cols[2]]), float(r[key_cols[3]])): float(r["hinge_loss"]) for r in rows}

    keys = ["perturbation", "task", "layer", "timestep"]
    mine = load(prefix + ".csv", keys)
    tight = load(tight_csv, keys)
    loose = load(ref_csv, keys)
    # pairwise also reports each task alone (the matrix diagonal); compare the reference's rows.
    assert set(tight) <= set(mine), "reference rows missing from wam-separability's output"
    delta = max(abs(mine[k] - tight[k]) for k in tight)
    delta_loose = max(abs(mine[k] - loose[k]) for k in tight)
    print(f"\n[{command}, {mode}] {len(mine)} rows ({len(tight)} in the reference)")
    print(f"  wam-separability ({args.threads} threads): {ours[0]:.3f} s wall, peak RSS {ours[1]:.0f} MiB")
    print(f"  scikit-learn (SVC tol 1e-3, BLAS {kernels}): {ref_compute:.3f} s compute, {ref_seconds:.3f} s wall, peak RSS {ref_rss:.0f} MiB")
    print(f"  speed-up vs scikit-learn: {ref_compute / ours[0]:.1f}x (wall {ref_seconds / ours[0]:.1f}x)")
    print(f"  sweep / read-only time: {ours[0] / read_seconds:.2f}x (read {read_seconds:.3f} s)")
    print(f"  max |delta hinge| vs SVC(tol=1e-8): {delta:.2e}; vs SVC(tol=1e-3): {delta_loose:.2e}")
    if args.pairwise:
        for name, rows in (("scikit-learn (tol 1e-8)", tight), ("scikit-learn (tol 1e-3)", loose)):
            same = task_groups(mine) == task_groups(rows)
            print(f"  task groups (complete linkage <= 0.25, best-layer summary) from {name}: "
                  f"{'identical to ours' if same else 'DIFFERENT'}")
        for perturbation, groups in sorted(task_groups(mine).items()):
            print(f"    {perturbation}: " + "; ".join("{" + ", ".join(sorted(g, key=lambda t: (len(t), t))) + "}"
                                                   for g in sorted(groups, key=lambda g: sorted(g))))
        print(f"  dump read once: {ours_read_bytes / 1e6:.1f} MB read by the sweep (rchar) for a "
              f"{size:.1f} MB dump")
