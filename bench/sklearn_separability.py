"""The separability sweep of wam-separability, done the scikit-learn way, as a reference.

usage: sklearn_separability.py DUMP OUT.csv [--center] [--tol TOL] [--pairs-of-tasks] [--max-rows R]
Per (perturbation, task, and with --pairs-of-tasks also every task pair pooled, layer, timestep): d = pos - neg (by index),
PCA(3) of d (sklearn PCA(svd_solver="full") with --center, else numpy SVD of the uncentred d),
projection of every pos / neg point, centring and division by the RMS distance to the centroid
(wam-separability's default --scale rms), SVC(kernel="linear", C=10), mean hinge loss.
Prints the elapsed seconds of the computation (reading included) and the BLAS kernel in use.
"""
import argparse
import itertools
import time

import h5py
import numpy as np
from sklearn.decomposition import PCA
from sklearn.svm import SVC

parser = argparse.ArgumentParser()
parser.add_argument("dump")
parser.add_argument("out")
parser.add_argument("--center", action="store_true")
parser.add_argument("--tol", type=float, default=1e-3)
parser.add_argument("--pairs-of-tasks", action="store_true")
parser.add_argument("--max-rows", type=int, default=0, help="stop after this many rows (0: all); bench/scaling.py at large sizes")
args = parser.parse_args()

try:
    from threadpoolctl import threadpool_info
    kernels = ", ".join(f"{i.get('internal_api')}:{i.get('architecture')}" for i in threadpool_info())
except Exception as error:  # threadpoolctl missing
    kernels = f"unknown ({error})"


def directions(d):
    if args.center:
        return PCA(n_components=3, svd_solver="full").fit(d).components_.T
    return np.linalg.svd(d, full_matrices=False)[2][:3].T


def hinge(points, labels):
    points = points - points.mean(axis=0)
    rms = np.sqrt((points ** 2).sum() / len(points))
    if rms > 1e-300:
        points = points / rms
    svc = SVC(kernel="linear", C=10.0, tol=args.tol).fit(points, labels)
    margins = labels * svc.decision_function(points)
    return np.maximum(0.0, 1.0 - margins).mean()


start = time.perf_counter()
rows = []
with h5py.File(args.dump, "r") as f:
    layers = f["layers"][...]
    timesteps = f["timesteps"][...]
    for perturbation in f["perturbations"]:
        group = f["perturbations"][perturbation]
        tasks = sorted(group, key=lambda s: (len(s), s))
        shape = group[tasks[0]]["pos"].shape
        buffers = {task: (np.empty((shape[0], 1, 1, shape[3]), np.float32), np.empty((shape[0], 1, 1, shape[3]), np.float32))
                   for task in tasks}
        sets = [(t,) for t in tasks] + (list(itertools.combinations(tasks, 2)) if args.pairs_of_tasks else [])
        for l in range(len(layers)):
            for t in range(len(timesteps)):
                if args.max_rows and len(rows) >= args.max_rows:
                    break
                for task in tasks:
                    group[task]["pos"].read_direct(buffers[task][0], np.s_[:, l:l + 1, t:t + 1, :])
                    group[task]["neg"].read_direct(buffers[task][1], np.s_[:, l:l + 1, t:t + 1, :])
                for task_set in sets:
                    if args.max_rows and len(rows) >= args.max_rows:
                        break
                    pos = np.concatenate([buffers[k][0][:, 0, 0, :] for k in task_set]).astype(np.float64)
                    neg = np.concatenate([buffers[k][1][:, 0, 0, :] for k in task_set]).astype(np.float64)
                    v = directions(pos - neg)
                    points = np.concatenate([pos, neg]) @ v
                    labels = np.concatenate([np.ones(len(pos)), -np.ones(len(neg))])
                    rows.append((perturbation, "+".join(task_set), int(layers[l]), float(timesteps[t]), hinge(points, labels)))
elapsed = time.perf_counter() - start
with open(args.out, "w") as out:
    out.write("perturbation,task,layer,timestep,hinge_loss\n")
    for row in rows:
        out.write(",".join(str(x) for x in row[:4]) + f",{row[4]!r}\n")
print(f"elapsed {elapsed:.3f}")
print(f"kernels {kernels}")
