"""Subspace-basis benchmark: `wam-separability basis` against scikit-learn and the exact route, in one run.

usage: /usr/bin/python3 bench/basis_bench.py [--build build] [--dir /tmp/wam-bench] [--rows-scale 1] [--threads 2]
Makes (once) a synth dump of 1 task x 1 layer x 1 timestep x 100 pairs x 1000 rows, D = 2048 (float32,
no checksum): 100 000 contrast rows (--rows-scale 10: 1 000 000 rows, 16 GB, for the flat-RSS check;
the peers are skipped there unless --peers), dropped from the page cache and read back sequentially
so that every run finds it cached alike. Then times, each in its own process (time, peak RSS):
  * reading every row of the file (h5py read_direct into one reused buffer): the read floor,
  * `wam-separability basis` (k = 64, p = 10, the library's default power iterations),
  * sklearn.utils.extmath.randomized_svd (k = 64, n_oversamples = 10, n_iter = our q, and its
    default n_iter) on the rows read with read_direct,
  * the exact one-pass route: float32 Gram A'A, then numpy.linalg.eigh, top 64,
and, for accuracy, a float64 Gram A'A + eigh (untimed truth). Peers run with OPENBLAS_CORETYPE and
OPENBLAS_L2_SIZE removed from the environment (their best kernels; threadpoolctl says which ran).
Debian's numpy links whatever libblas.so.3 the system has; where that is the reference BLAS (no
kernel listed by threadpoolctl, ~2 GFLOP/s), give the peers OpenBLAS without installing it:
  apt-get download libopenblas0-pthread && dpkg -x libopenblas0-pthread_*.deb /tmp/wam-openblas/root
  ... --openblas-dir /tmp/wam-openblas/root/usr/lib/x86_64-linux-gnu/openblas-pthread
Machine floor = max(passes x 2 m D (k + p) flops at the float32 GEMM rate of (4096 x 2048)(2048 x 74)
measured now with numpy, the read floor).
"""
import argparse
import json
import os
import sys
import time

import numpy as np

from bench_util import peer_env, run, settle_page_cache

here = os.path.dirname(os.path.abspath(__file__))
K, P = 64, 10


def rows_of(path):
    import h5py
    f = h5py.File(path, "r")
    g = f["perturbations/camera/task_0"]
    return f, g["pos_rows"], g["neg_rows"]


def load_contrast_rows(path):
    """d = pos - neg, by index, into one (m, D) float32 array, with read_direct."""
    f, pos, neg = rows_of(path)
    n, _, _, R, D = pos.shape
    A = np.empty((n * R, D), np.float32)
    buffer = np.empty((R, D), np.float32)
    for i in range(n):
        pos.read_direct(A, np.s_[i, 0, 0], np.s_[i * R:(i + 1) * R])
        neg.read_direct(buffer, np.s_[i, 0, 0])
        A[i * R:(i + 1) * R] -= buffer
    f.close()
    return A


def peer(mode, path, out, n_iter):
    """Runs in a child process: one peer computation, results to out (.npz)."""
    from threadpoolctl import threadpool_info
    start = time.perf_counter()
    result = {}
    if mode == "read":
        f, pos, neg = rows_of(path)
        buffer = np.empty(pos.shape[3:], np.float32)
        for _ in range(2):  # the second pass is timed: page cache warm, as for the others
            start = time.perf_counter()
            for dset in (pos, neg):
                for i in range(dset.shape[0]):
                    dset.read_direct(buffer, np.s_[i, 0, 0])
        f.close()
    elif mode == "gemm":
        a, b = np.ones((4096, 2048), np.float32), np.ones((2048, K + P), np.float32)
        a @ b
        best = 1e30
        for _ in range(20):
            t = time.perf_counter()
            a @ b
            best = min(best, time.perf_counter() - t)
        result["gflops"] = 2 * 4096 * 2048 * (K + P) / best / 1e9
    else:
        A = load_contrast_rows(path)
        loaded = time.perf_counter()
        if mode == "sklearn":
            from sklearn.utils.extmath import randomized_svd
            _, s, vt = randomized_svd(A, K, n_oversamples=P, n_iter=n_iter if n_iter >= 0 else "auto", random_state=0)
            result.update(s=s, V=vt.T)
        else:  # exact route (float32 Gram) or the float64 truth
            if mode == "exact":
                G = (A.T @ A).astype(np.float64)
            else:
                G = np.zeros((A.shape[1], A.shape[1]))
                for first in range(0, A.shape[0], 8192):
                    block = A[first:first + 8192].astype(np.float64)
                    G += block.T @ block
            w, v = np.linalg.eigh(G)
            result.update(s=np.sqrt(np.maximum(w[::-1][:K], 0)), V=v[:, ::-1][:, :K])
        result["compute_seconds"] = time.perf_counter() - loaded
    result["seconds"] = time.perf_counter() - start
    blas = [f"{i.get('internal_api')} {i.get('architecture')} x{i.get('num_threads')}" for i in threadpool_info() if i.get("user_api") == "blas"]
    result["kernels"] = ", ".join(blas) or "no BLAS found by threadpoolctl (reference BLAS?)"
    np.savez(out, **result)


def accuracy(s, V, truth):
    rel = float(np.max(np.abs(s[:K] - truth["s"]) / truth["s"]))
    cos2 = float(np.mean(np.linalg.svd(V[:, :K].T @ truth["V"], compute_uv=False) ** 2))
    return rel, cos2


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--build", default=os.path.join(here, "..", "build"))
    parser.add_argument("--dir", default="/tmp/wam-bench")
    parser.add_argument("--rows-scale", type=int, default=1)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--memory", default="512M")
    parser.add_argument("--peers", action="store_true", help="run the peers at --rows-scale > 1 too")
    parser.add_argument("--openblas-dir", help="folder with OpenBLAS's libblas.so.3 for the peers' numpy (LD_LIBRARY_PATH)")
    parser.add_argument("--peer", nargs=4, metavar=("MODE", "DUMP", "OUT", "N_ITER"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.peer:
        return peer(args.peer[0], args.peer[1], args.peer[2], int(args.peer[3]))
    tool = os.path.join(args.build, "cli", "wam-separability")
    os.makedirs(args.dir, exist_ok=True)
    pairs = 100 * args.rows_scale
    dump = os.path.join(args.dir, f"basis_{pairs}x1000x2048.h5")
    if not os.path.exists(dump):
        print(f"making {dump} ...", flush=True)
        run([tool, "synth", "-o", dump, "--n-tasks", "1", "--n-layers", "1", "--n-timesteps", "1", "--pairs", str(pairs),
             "--rows", "1000", "--dim", "2048", "--groups", "0", "--no-checksum"])
    m, D = pairs * 1000, 2048
    settle_page_cache(dump)
    print(f"dump {dump}: {os.path.getsize(dump) / 1e9:.2f} GB, {m} x {D} contrast rows; "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} (others' work skews every time below)")
    env = peer_env(args.openblas_dir)

    def child(mode, n_iter=-1):
        out = os.path.join(args.dir, f"peer_{mode}_{n_iter}.npz")
        seconds, rss, _ = run([sys.executable, os.path.abspath(__file__), "--peer", mode, dump, out, str(n_iter)], env)
        return dict(np.load(out)), seconds, rss

    read, _, read_rss = child("read")
    gemm, _, _ = child("gemm")
    out_h5 = os.path.join(args.dir, "bases.h5")
    ours_runs = [run([tool, "basis", dump, "-k", str(K), "--oversampling", str(P), "--threads", str(args.threads),
                      "--memory", args.memory, "-o", out_h5]) for _ in range(2)]
    ours_seconds, ours_rss, ours_out = min(ours_runs, key=lambda r: r[0])
    import h5py
    with h5py.File(out_h5, "r") as f:
        path = f["index/path"][0]
        b = f[path.decode() if isinstance(path, bytes) else path]
        ours = {"s": b["singular_values"][()], "V": b["V"][()].astype(np.float64)}
        passes, block_rows = int(b.attrs["passes"]), int(b.attrs["block_rows"])
        q = f.attrs["power_iterations"]
    print(ours_out.strip().splitlines()[-1])
    flops = passes * 2.0 * m * D * (K + P)
    gemm_seconds = flops / (float(gemm["gflops"]) * 1e9)
    floor = max(gemm_seconds, float(read["seconds"]))
    print(f"read floor {float(read['seconds']):.3f} s ({2 * m * D * 4 / float(read['seconds']) / 1e9:.1f} GB/s, peak RSS {read_rss:.0f} MiB); "
          f"float32 GEMM {float(gemm['gflops']):.0f} GFLOP/s ({gemm['kernels']}) -> {passes} passes x 2mD(k+p) = {gemm_seconds:.3f} s; "
          f"machine floor {floor:.3f} s")
    print(f"  (each of our passes applies A'A, two products with A of 2mD(k+p) flops each: "
          f"{2 * passes} products = {2 * gemm_seconds:.3f} s at that rate)")
    print(f"ours: {passes} passes, block rows {block_rows}, power iterations {q}, --memory {args.memory}, --threads {args.threads}")
    rows = [("wam-separability basis", ours_seconds, None, ours_rss, ours)]
    if args.rows_scale == 1 or args.peers:
        truth, _, _ = child("truth")
        our_q = passes - 1  # q power iterations = q + 1 applications of A'A, as ours
        peers = [(f"sklearn randomized_svd n_iter={n}", "sklearn", n) for n in range(our_q, 7)]
        peers += [("sklearn randomized_svd n_iter=auto", "sklearn", -1), ("exact: float32 Gram + eigh", "exact", -1)]
        for label, mode, n_iter in peers:
            result, seconds, rss = child(mode, n_iter)
            rows.append((label, seconds, float(result["compute_seconds"]), rss, result))
        print(f"peers' BLAS: {result['kernels']}; accuracy vs float64 Gram + eigh (top {K})")
    else:
        truth = None
    print(f"\n{'method':<40}{'wall s':>9}{'compute s':>11}{'peak RSS MiB':>14}{'max rel err s':>15}{'mean cos2':>11}{'/ ours':>8}{'/ floor':>9}")
    for label, seconds, compute, rss, result in rows:
        rel, cos2 = accuracy(result["s"], result["V"], truth) if truth is not None else (float("nan"), float("nan"))
        c = f"{compute:.3f}" if compute is not None else "-"
        print(f"{label:<40}{seconds:>9.3f}{c:>11}{rss:>14.0f}{rel:>15.2e}{cos2:>11.6f}{seconds / ours_seconds:>8.2f}{seconds / floor:>9.2f}")
    if truth is not None:
        ours_rel, _ = accuracy(ours["s"], ours["V"], truth)
        matching = [(compute, label) for label, seconds, compute, rss, result in rows[1:]
                    if label.startswith("sklearn") and accuracy(result["s"], result["V"], truth)[0] <= ours_rel]
        if matching:
            compute, label = min(matching)
            print(f"speed-up at equal or better accuracy (max rel err <= ours, {ours_rel:.2e}): {label}: "
                  f"{compute / ours_seconds:.2f}x its compute time")
        else:
            print(f"no scikit-learn run reached our accuracy ({ours_rel:.2e})")
    print(json.dumps({"rows": m, "ours_seconds": ours_seconds, "ours_rss_mib": ours_rss, "floor_seconds": floor,
                      "load_average_end": os.getloadavg()[0]}))


if __name__ == "__main__":
    main()
