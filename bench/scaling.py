"""Scaling of the sweeps with the data: wam-separability against scikit-learn, in one run.

usage: /usr/bin/python3 bench/scaling.py [--build build] [--quick] [--threads 2] [--dir /tmp/wam-bench/scaling]
                                         [--sizes 30,100,300,1000,3000] [--dims 2048,4096] [--dtypes float32,float16]
                                         [--commands separability,pairwise] [--check-hinge 1e-3]
Per (command, dtype, D, N pairs a task): a `synth` dump of 2 tasks (each its own planted group), no
checksums, settled in the page cache, with as many (layer, timestep) cells as keep it near 256 MB
(16 at most, 1 at least); then
  * the read floor: bench_read over every pooled slab (first line, the plain read), per row;
  * `wam-separability COMMAND --permutations 0 --trusted` on --threads threads: seconds per row
    (the whole run, reads and writes included, divided by its rows) and peak RSS; and the marginal
    seconds per row: the same command on the first (layer, timestep) alone, its time taken off and
    the rest divided by the other rows. The whole run holds a fixed cost (process start, opening,
    planning, writing CSV / HDF5 / JSON: ~15-25 ms) that scikit-learn's time leaves out (it is taken
    inside Python, after the imports, and writes one small CSV); the marginal time leaves it out too.
    Both are the best of 3 runs where a run takes under 2 s;
  * scikit-learn on the same rows (bench/sklearn_separability.py: numpy's exact SVD of d, or
    PCA(svd_solver="full") with --center, + SVC(kernel="linear", C=10)), with OPENBLAS_CORETYPE /
    OPENBLAS_L2_SIZE unset so that numpy runs its best kernels; on the first --ref-rows rows only
    at the larger sizes; timed at libsvm's default tol, compared at tol = 1e-8 (tight);
  * the ratio of the times per row, the largest |delta hinge| over the compared rows, and which
    PCA route each row took (column pca_method).
--baseline BINARY: a second wam-separability (e.g. the one before a change) timed the same way on
the same dumps in the same run, right after ours, with its own columns (ms/row, marginal, ratios)
and the largest |delta hinge| between the two; scikit-learn runs once for both.
Where the CSV has pca_gap, the column "flat" counts the rows it flags (pca_gap < 1 / sqrt(n_pairs)).
Exits 1 if any |delta hinge| exceeds --check-hinge. --quick: tiny sizes (a smoke run; CTest runs it).
Benchmarks are not tests: timings are from the same run, so ratios hold on a loaded machine; the
load average is printed with the table.
"""
import argparse
import collections
import csv
import os
import sys

from bench_util import best_of, peer_env, run, settle_page_cache

here = os.path.dirname(os.path.abspath(__file__))
parser = argparse.ArgumentParser()
parser.add_argument("--build", default=os.path.join(here, "..", "build"))
parser.add_argument("--dir", default="/tmp/wam-bench/scaling")
parser.add_argument("--quick", action="store_true", help="tiny sizes: N = 30, 350; D = 256; both dtypes and commands")
parser.add_argument("--threads", type=int, default=2)
parser.add_argument("--sizes", default="30,100,300,1000,3000")
parser.add_argument("--dims", default="2048,4096")
parser.add_argument("--dtypes", default="float32,float16")
parser.add_argument("--commands", default="separability,pairwise")
parser.add_argument("--ref-rows", type=int, default=4, help="rows scikit-learn computes at N >= 1000 (all rows below)")
parser.add_argument("--target-mb", type=float, default=256.0, help="dump size the number of cells aims at")
parser.add_argument("--check-hinge", type=float, default=1e-3)
parser.add_argument("--openblas-dir", help="as bench/separability_bench.py")
parser.add_argument("--baseline", help="a second wam-separability binary, timed on the same dumps in the same run")
args = parser.parse_args()
if args.quick:
    # N = 350: the pooled rows (700) take the Krylov route, the task rows (350 > D) the covariance one,
    # N = 30 the Gram one, at a quarter of N = 700's sign flips (O(N^2) each).
    args.sizes, args.dims, args.ref_rows, args.target_mb = "30,350", "256", 4, 8.0
tool = os.path.join(args.build, "cli", "wam-separability")
bench_read = os.path.join(args.build, "bench", "bench_read")
os.makedirs(args.dir, exist_ok=True)
sizes = [int(x) for x in args.sizes.split(",")]
dims = [int(x) for x in args.dims.split(",")]
dtypes = args.dtypes.split(",")
commands = args.commands.split(",")


def dump_for(n, dim, dtype):
    """The synth dump for (N, D, dtype): 2 tasks, cells = layers x timesteps near --target-mb."""
    value_bytes = 2 if dtype == "float16" else 4
    cell_mb = 2 * 2 * n * dim * value_bytes / 1e6
    cells = max(1, min(16, int(args.target_mb / cell_mb)))
    layers, timesteps = (cells // 2, 2) if cells >= 2 else (1, 1)
    path = os.path.join(args.dir, f"synth_n{n}_d{dim}_{dtype}_{layers}x{timesteps}.h5")
    if not os.path.exists(path):
        run([tool, "synth", "-o", path, "--n-tasks", "2", "--groups", "0;1", "--n-layers", str(layers),
             "--n-timesteps", str(timesteps), "--pairs", str(n), "--dim", str(dim), "--dtype", dtype, "--no-checksum"])
    settle_page_cache(path)
    return path, layers * timesteps


def load_rows(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    keyed = {}
    for r in rows:
        task = r["task"] if "task" in r else (r["task_a"] if r["task_a"] == r["task_b"] else f"{r['task_a']}+{r['task_b']}")
        keyed[(r["perturbation"], task, int(r["layer"]), float(r["timestep"]))] = r
    return keyed


def fmt_ms(value):
    return "n/a" if value is None else f"{value:.2f}"


def load_average():
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


env = peer_env(args.openblas_dir)
table = []
worst_delta = 0.0
print(f"load average before: {load_average()}; threads {args.threads}", flush=True)
for command in commands:
    for dtype in dtypes:
        for dim in dims:
            for n in sizes:
                dump, cells = dump_for(n, dim, dtype)
                _, _, read_out = run([bench_read, dump])
                read_seconds = float(read_out.split(" in ")[1].split(" s")[0])
                prefix = os.path.join(args.dir, f"{command}_n{n}_d{dim}_{dtype}")

                def timed(binary, out):
                    """(whole-run seconds, peak RSS, marginal seconds per row or None, rows) of one binary."""
                    ours_cmd = [binary, command, dump, "--threads", str(args.threads), "--permutations", "0", "--trusted"]
                    seconds, rss, _ = run(ours_cmd + ["-o", out])
                    if seconds < 2.0:
                        seconds, rss, _ = best_of(ours_cmd + ["-o", out])
                    count = len(load_rows(out + ".csv"))
                    one_cmd = ours_cmd + ["--layers", "0", "--timestep-index", "0", "-o", out + "_one_cell"]
                    one_seconds = (best_of(one_cmd) if seconds < 2.0 else run(one_cmd))[0]
                    one_rows = len(load_rows(out + "_one_cell.csv"))
                    margin = (seconds - one_seconds) / (count - one_rows) if count > one_rows else None
                    return seconds, rss, margin, count

                ours_seconds, ours_rss, marginal, rows = timed(tool, prefix)
                ours = load_rows(prefix + ".csv")
                base = timed(args.baseline, prefix + "_baseline") if args.baseline else None
                flat = sum(1 for r in ours.values() if "pca_gap" in r and float(r["pca_gap"]) < float(r["n_pairs"]) ** -0.5
                           and int(r["pca_rank"]) >= 1)
                base_delta = None
                if base:
                    base_rows = load_rows(prefix + "_baseline.csv")
                    base_delta = max(abs(float(ours[key]["hinge_loss"]) - float(r["hinge_loss"])) for key, r in base_rows.items())
                methods = collections.Counter(r["pca_method"] for r in ours.values())
                ref_rows = rows if n < 1000 else min(rows, args.ref_rows)
                ref_cmd = ["/usr/bin/python3", os.path.join(here, "sklearn_separability.py"), dump, prefix + "_sklearn.csv",
                           "--max-rows", str(ref_rows)] + (["--pairs-of-tasks"] if command == "pairwise" else [])
                _, _, ref_out = run(ref_cmd, env)
                ref_seconds = float(ref_out.split("elapsed ")[1].split()[0])
                kernels = ref_out.split("kernels ")[1].strip()
                run(ref_cmd[:3] + [prefix + "_sklearn_tight.csv"] + ref_cmd[4:] + ["--tol", "1e-8"], env)
                tight = load_rows(prefix + "_sklearn_tight.csv")
                delta = max(abs(float(ours[key]["hinge_loss"]) - float(r["hinge_loss"])) for key, r in tight.items())
                worst_delta = max(worst_delta, delta)
                table.append(dict(command=command, dtype=dtype, D=dim, N=n, rows=rows, ms_row=1e3 * ours_seconds / rows,
                                  marginal_ms_row=None if marginal is None else 1e3 * max(marginal, 0.0),
                                  rss=ours_rss, read_ms_row=1e3 * read_seconds / cells, ref_rows=len(tight),
                                  ref_ms_row=1e3 * ref_seconds / len(tight), delta=delta, flat=flat,
                                  methods=" ".join(f"{m}:{c}" for m, c in sorted(methods.items()))))
                if base:
                    table[-1].update(base_ms_row=1e3 * base[0] / base[3],
                                     base_marginal=None if base[2] is None else 1e3 * max(base[2], 0.0), base_delta=base_delta)
                t = table[-1]
                print(f"{command} {dtype} D={dim} N={n}: {t['ms_row']:.2f} ms/row ({fmt_ms(t['marginal_ms_row'])} marginal), "
                      f"{ours_rss:.0f} MiB, sklearn "
                      f"{t['ref_ms_row']:.1f} ms/row over {len(tight)} rows, |dhinge| {delta:.1e} [{t['methods']}], flat {flat}"
                      + (f"; baseline {t['base_ms_row']:.2f} ms/row ({fmt_ms(t['base_marginal'])} marginal), "
                         f"|dhinge| vs baseline {base_delta:.1e}" if base else ""), flush=True)

print()
print(f"load average after: {load_average()}; scikit-learn's BLAS: {kernels}")
print("ms/row = the whole run (reads, outputs, process start) / its rows; marginal = (the whole run - a run of the first\n"
      "(layer, timestep) alone) / the other rows; read floor = bench_read per (layer, timestep) slab of both tasks;\n"
      "sklearn's time is taken inside Python after its imports, so 'sklearn / ours (marginal)' compares like with like")
header = ["command", "dtype", "D", "N", "rows", "ms/row", "marginal ms/row", "peak RSS MiB", "read floor ms/row",
          "sklearn ms/row (rows)", "sklearn / ours", "sklearn / ours (marginal)", "max |dhinge|", "pca_method", "flat"]
if args.baseline:
    header += ["baseline ms/row", "baseline marginal", "sklearn / baseline", "sklearn / baseline (marginal)",
               "max |dhinge| vs baseline"]
lines = [header]
for t in table:
    marginal = t["marginal_ms_row"]
    lines.append([t["command"], t["dtype"], str(t["D"]), str(t["N"]), str(t["rows"]), f"{t['ms_row']:.2f}", fmt_ms(marginal),
                  f"{t['rss']:.0f}", f"{t['read_ms_row']:.2f}", f"{t['ref_ms_row']:.1f} ({t['ref_rows']})",
                  f"{t['ref_ms_row'] / t['ms_row']:.0f}x",
                  f"{t['ref_ms_row'] / marginal:.0f}x" if marginal else "n/a", f"{t['delta']:.1e}", t["methods"], str(t["flat"])])
    if args.baseline:
        bm = t["base_marginal"]
        lines[-1] += [f"{t['base_ms_row']:.2f}", fmt_ms(bm), f"{t['ref_ms_row'] / t['base_ms_row']:.0f}x",
                      f"{t['ref_ms_row'] / bm:.0f}x" if bm else "n/a", f"{t['base_delta']:.1e}"]
widths = [max(len(line[i]) for line in lines) for i in range(len(header))]
for i, line in enumerate(lines):
    print("| " + " | ".join(cell.rjust(w) if j >= 2 and j != 13 else cell.ljust(w) for j, (cell, w) in enumerate(zip(line, widths))) + " |")
    if i == 0:
        print("|" + "|".join("-" * (w + 2) for w in widths) + "|")

print()
print("growth of the time per row (the issue's bounds: N 100 -> 1000 at most 15x, 1000 -> 3000 at most 3.5x):")
by_key = {(t["command"], t["dtype"], t["D"], t["N"]): t for t in table}
for (command, dtype, dim, n), t in sorted(by_key.items()):
    for small, large in ((100, 1000), (1000, 3000)):
        if n == large and (command, dtype, dim, small) in by_key:
            before = by_key[(command, dtype, dim, small)]
            growth = f"  {command} {dtype} D={dim}: N={small} -> {large}: {t['ms_row'] / before['ms_row']:.1f}x"
            if t["marginal_ms_row"] and before["marginal_ms_row"]:
                growth += f" (marginal {t['marginal_ms_row'] / before['marginal_ms_row']:.1f}x)"
            print(growth)
if worst_delta > args.check_hinge:
    sys.exit(f"max |delta hinge| {worst_delta:.2e} > {args.check_hinge}")
print(f"max |delta hinge| over every compared row: {worst_delta:.1e} (<= {args.check_hinge})")
