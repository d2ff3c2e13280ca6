"""Cost of the permutation chance level (--permutations K): against the plain sweep and against scikit-learn, in one run.

usage: /usr/bin/python3 bench/permutation_bench.py [--build build] [--dump PATH] [--threads 2] [--repeats 3]
           [--budget 40] [--rows 20] [--commands separability,pairwise] [--openblas-dir DIR]
On the paper-scale dump of bench_util.paper_dump (10 tasks x 28 layers x 5 timesteps x 30 pairs, D = 2048,
made once, settled in the page cache), times (best of --repeats runs each, taken round robin over the K so
that each meets the same spells of load, fewer rounds where they pass --budget seconds per K; wall and CPU
time (user + system) of the child, on --threads threads)
  * `separability` and `pairwise` (10 tasks -> 10 + 45 sets) with --permutations 0 (the plain sweep), with
    the tool's default K (read from its --help) and with K = 100, each with -o to a temporary prefix (as a
    user runs it) and without -o; a K equal to one already measured is not run again (its line stays, so a
    later change of the default shows). Ratios are to the plain sweep with the same output.
  * scikit-learn doing the same permutations on --rows (task, layer, timestep) rows of `separability`
    (drawn with numpy's default_rng(0)): d = pos - neg, numpy SVD of the uncentred d (the default PCA),
    projection, centring and RMS scaling, SVC(kernel="linear", C=10) and its mean hinge, on the observed
    labels and on K = 100 sign-flip relabellings (pos and neg swapped inside random pairs). The relabellings
    are wam-separability's own (--save-null), so every null hinge can be compared with ours; drawing them
    costs a naive user microseconds. Two variants: "naive" re-runs the SVD on every relabelled copy; "reuse"
    keeps the SVD, projection and scaling (a sign flip leaves the uncentred subspace and the point set
    unchanged) and re-fits only the SVC. The peer runs in its own process with OPENBLAS_CORETYPE /
    OPENBLAS_L2_SIZE unset (its best kernels; threadpoolctl says which ran), on one BLAS thread (its fastest
    for a 30 x 2048 SVD), and with MALLOC_MMAP_THRESHOLD_ / MALLOC_TRIM_THRESHOLD_ at 1 GiB, so that its
    fresh arrays reuse freed memory instead of first-touching new pages (slow here, SPEC.md).
Per row: ours = the K = 100 run with -o / rows (wall time on --threads threads), and the marginal cost
(K = 100 run - plain run) / rows; scikit-learn = its time per row (reading the row included, tiny), single
core; the ratio is also given per core-second (ours x --threads).
Targets (the issue): the default K costs at most 5x the plain sweep; per row, K = 100 is at least 50x
faster than scikit-learn doing the same permutations (naive variant). PASS / MISS is printed beside each.
"""
import argparse
import csv
import json
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

from bench_util import PAPER_DUMP, paper_dump, peer_env, run, run_usage

here = os.path.dirname(os.path.abspath(__file__))
K_PEER = 100
MAX_DEFAULT_RATIO = 5.0
MIN_PEER_RATIO = 50.0
# glibc keeps the peer's freed arrays for reuse instead of unmapping them: first-touching fresh pages is very
# slow on these machines (SPEC.md), and without these the naive variant ran ~3x slower (1.7 s a row, not 0.58).
PEER_HEAP = ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_")


def verdict(ok):
    return "PASS" if ok else "MISS"


def default_permutations(tool):
    text = subprocess.run([tool, "separability", "--help"], capture_output=True, text=True, check=True).stdout
    return int(re.search(r"--permutations arg \(=(\d+)\)", text).group(1))


def load_rows(path):
    """The rows of a -o CSV (a plain table), as dicts, in the order of the HDF5 arrays."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def peer(job_path, out_path):
    """Runs in a child process: the scikit-learn pipeline on the rows of the job, both variants."""
    import h5py
    from sklearn.svm import SVC
    from threadpoolctl import threadpool_info, threadpool_limits

    # One BLAS thread: a 30 x 2048 SVD has nothing to share out, and OpenBLAS's two spinning threads on a loaded
    # machine took 208 ms per SVD here against 11 ms on one.
    threadpool_limits(limits=1, user_api="blas")

    with open(job_path) as f:
        job = json.load(f)

    def hinge(points, labels):
        points = points - points.mean(axis=0)
        rms = np.sqrt((points ** 2).sum() / len(points))
        if rms > 1e-300:
            points = points / rms
        svc = SVC(kernel="linear", C=10.0).fit(points, labels)
        return np.maximum(0.0, 1.0 - labels * svc.decision_function(points)).mean()

    def top3(d):
        return np.linalg.svd(d, full_matrices=False)[2][:3].T

    results = {"naive": [], "reuse": []}
    with h5py.File(job["dump"], "r") as f:
        layers, timesteps = list(f["layers"][...]), list(f["timesteps"][...])
        for variant in ("naive", "reuse"):
            for row in job["rows"]:
                group = f["perturbations"][row["perturbation"]][row["task"]]
                index = np.s_[:, layers.index(row["layer"]), timesteps.index(row["timestep"]), :]
                null_labels = np.asarray(row["null_labels"], dtype=np.float64)  # (K, 2n): pos then neg
                start = time.perf_counter()
                pos = np.empty((group["pos"].shape[0], group["pos"].shape[3]), np.float32)
                neg = np.empty_like(pos)
                group["pos"].read_direct(pos, index)
                group["neg"].read_direct(neg, index)
                pos, neg = pos.astype(np.float64), neg.astype(np.float64)
                n = len(pos)
                labels = np.concatenate([np.ones(n), -np.ones(n)])
                points = np.concatenate([pos, neg]) @ top3(pos - neg)
                observed = hinge(points, labels)
                observed_seconds = time.perf_counter() - start
                null = []
                for relabelled in null_labels:
                    if variant == "reuse":  # same points, swapped labels
                        null.append(hinge(points, relabelled))
                    else:  # the whole metric on the relabelled copy: pos' and neg' swapped inside flipped pairs
                        keep = (relabelled[:n] > 0)[:, None]
                        pos_j, neg_j = np.where(keep, pos, neg), np.where(keep, neg, pos)
                        null.append(hinge(np.concatenate([pos_j, neg_j]) @ top3(pos_j - neg_j), labels))
                results[variant].append({"seconds": time.perf_counter() - start, "observed_seconds": observed_seconds,
                                         "observed": observed, "null": null})
    blas = [f"{i.get('internal_api')} {i.get('architecture')} x{i.get('num_threads')}" for i in threadpool_info()
            if i.get("user_api") == "blas"]
    results["kernels"] = ", ".join(blas) or "no BLAS found by threadpoolctl (reference BLAS?)"
    with open(out_path, "w") as f:
        json.dump(results, f)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--build", default=os.path.join(here, "..", "build"))
    parser.add_argument("--dump", default=PAPER_DUMP)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3, help="runs per timing; the fastest counts")
    parser.add_argument("--budget", type=float, default=40.0,
                        help="seconds per K after which no further round starts (keeps a loaded machine's run short)")
    parser.add_argument("--rows", type=int, default=20, help="separability rows the scikit-learn peer computes")
    parser.add_argument("--commands", default="separability,pairwise")
    parser.add_argument("--openblas-dir", help="folder with OpenBLAS's libblas.so.3 / liblapack.so.3 for the peer's numpy "
                        "(LD_LIBRARY_PATH), where the system has only the reference BLAS (see bench/basis_bench.py)")
    parser.add_argument("--peer", nargs=2, metavar=("JOB", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.peer:
        return peer(*args.peer)
    tool = os.path.join(args.build, "cli", "wam-separability")
    print(f"uptime at start: {subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()} "
          f"({os.cpu_count()} CPUs; others' work skews every time below)", flush=True)
    size, _ = paper_dump(tool, args.dump)
    k_default = default_permutations(tool)
    print(f"dump {args.dump}: {size:.0f} MB; default --permutations {k_default}; best of {args.repeats} runs, "
          f"--threads {args.threads}", flush=True)
    settings = [("plain (--permutations 0)", 0), (f"default (K = {k_default})", k_default), ("K = 100", 100)]

    with tempfile.TemporaryDirectory(prefix="wam-permutation-bench-") as scratch:
        times, cpu, counts = {}, {}, {}  # (command, K, with -o) -> best wall s, best CPU s, runs
        for command in args.commands.split(","):
            print(f"\n[{command}] {'permutations':<26}{'output':>8}{'wall s':>9}{'/ plain':>9}{'CPU s':>9}{'/ plain':>9}"
                  f"{'runs':>5}   target (wall)", flush=True)
            for with_output in (True, False):
                # Round robin over the distinct K, so that every K meets the same spells of load.
                ks = sorted({k for _, k in settings})
                started, rounds = time.perf_counter(), 0
                while rounds < args.repeats and (rounds == 0 or time.perf_counter() - started < args.budget * len(ks)):
                    for k in ks:
                        cmd = [tool, command, args.dump, "--threads", str(args.threads), "--permutations", str(k)]
                        if with_output:
                            cmd += ["-o", os.path.join(scratch, f"{command}_{k}")]
                        wall, cpu_seconds, _, _ = run_usage(cmd)
                        key = (command, k, with_output)
                        times[key] = min(times.get(key, wall), wall)
                        cpu[key] = min(cpu.get(key, cpu_seconds), cpu_seconds)
                        counts[key] = rounds + 1
                    rounds += 1
                shown = set()
                for label, k in settings:
                    key, plain = (command, k, with_output), (command, 0, with_output)
                    ratio = times[key] / times[plain]
                    target = f"<= {MAX_DEFAULT_RATIO:g}x: {verdict(ratio <= MAX_DEFAULT_RATIO)}" if label.startswith("default") else ""
                    print(f"  {label:<35}{'-o' if with_output else 'none':>8}{times[key]:>9.3f}{ratio:>8.2f}x{cpu[key]:>9.3f}"
                          f"{cpu[key] / cpu[plain]:>8.2f}x{counts[key]:>5}   {target}"
                          f"{'  (= the line above: same K, measured once)' if k in shown else ''}", flush=True)
                    shown.add(k)

        # Our rows and relabellings (untimed), then the peer on a deterministic subset of them.
        prefix = os.path.join(scratch, "separability_null")
        run([tool, "separability", args.dump, "--threads", str(args.threads), "--permutations", str(K_PEER),
             "--save-null", "-o", prefix])
        import h5py
        rows = load_rows(prefix + ".csv")
        with h5py.File(prefix + ".h5", "r") as f:
            null_hinge = f["null_hinge"][...]
            offsets = f["point_offsets"][...]
            null_labels = f["null_labels"][...]
        chosen = sorted(np.random.default_rng(0).choice(len(rows), size=min(args.rows, len(rows)), replace=False))
        job = {"dump": args.dump, "rows": []}
        for r in chosen:
            n = int(offsets[r + 1] - offsets[r])
            start = K_PEER * int(offsets[r])
            job["rows"].append({"perturbation": rows[r]["perturbation"], "task": rows[r]["task"],
                                "layer": int(rows[r]["layer"]), "timestep": float(rows[r]["timestep"]),
                                "null_labels": null_labels[start:start + K_PEER * n].reshape(K_PEER, n).tolist()})
        job_path, out_path = os.path.join(scratch, "peer_job.json"), os.path.join(scratch, "peer_out.json")
        with open(job_path, "w") as f:
            json.dump(job, f)
        env = peer_env(args.openblas_dir)
        env.update({name: str(1 << 30) for name in PEER_HEAP})
        run([sys.executable, os.path.abspath(__file__), "--peer", job_path, out_path], env)
        with open(out_path) as f:
            peer_out = json.load(f)

    n_rows = len(rows)
    ours_row = times[("separability", 100, True)] / n_rows
    ours_cores = ours_row * args.threads  # per row in core-seconds, against the peer's one core
    ours_marginal = (times[("separability", 100, True)] - times[("separability", 0, True)]) / n_rows
    print(f"\n[per row: separability, K = {K_PEER} sign-flip relabellings, {len(chosen)} of {n_rows} rows for scikit-learn "
          f"(default_rng(0)); its BLAS: {peer_out['kernels']}]")
    print(f"  wam-separability (--threads {args.threads}, with -o): {ours_row * 1e3:.3f} ms per row in all "
          f"(K = {K_PEER} run / rows), {ours_marginal * 1e3:.3f} ms per row for the permutations "
          f"((K = {K_PEER} run - plain run) / rows)")
    for variant, text in (("naive", "re-runs the SVD per relabelling"), ("reuse", "SVD once, SVC per relabelling")):
        runs = peer_out[variant]
        per_row = sum(r["seconds"] for r in runs) / len(runs)
        marginal = sum(r["seconds"] - r["observed_seconds"] for r in runs) / len(runs)
        delta_observed = max(abs(run_["observed"] - float(rows[r]["hinge_loss"])) for run_, r in zip(runs, chosen))
        delta_null = max(float(np.max(np.abs(np.asarray(run_["null"]) - null_hinge[r]))) for run_, r in zip(runs, chosen))
        ratio = per_row / ours_row
        target = f">= {MIN_PEER_RATIO:g}x: {verdict(ratio >= MIN_PEER_RATIO)}" if variant == "naive" else \
            f"(the target is on the naive variant; this one would {verdict(ratio >= MIN_PEER_RATIO)})"
        print(f"  scikit-learn, {variant} ({text}): {per_row * 1e3:.2f} ms per row, {marginal * 1e3:.2f} ms per row for "
              f"the permutations")
        print(f"    sklearn / ours per row: {ratio:.1f}x   {target}; per core-second (ours x {args.threads} threads): "
              f"{per_row / ours_cores:.1f}x")
        print(f"    marginal (permutations only) sklearn / ours: {marginal / ours_marginal:.1f}x")
        print(f"    max |delta hinge| vs ours (SVC tol 1e-3): observed {delta_observed:.2e}, null {delta_null:.2e}")
    print(f"\nuptime at end: {subprocess.run(['uptime'], capture_output=True, text=True).stdout.strip()}")
    print(json.dumps({"rows": n_rows, "times": {f"{c} K={k} {'-o' if o else 'no -o'}": t for (c, k, o), t in times.items()},
                      "ours_ms_per_row": ours_row * 1e3, "load_average_end": os.getloadavg()[0]}))


if __name__ == "__main__":
    main()
