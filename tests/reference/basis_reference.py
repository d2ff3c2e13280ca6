#!/usr/bin/env python3
"""Reference for tests/test_subspace_basis.cpp: checks a `wam-separability basis -o OUT.h5` file
against numpy (float64 SVD of the contrast rows rebuilt from the dump with h5py).

Usage: basis_reference.py DUMP.h5 BASES.h5 K

For every basis listed in /index: the rows d = x+ - x- of its (task(s), layer(s), timestep) are
rebuilt (pairing: explicit /pairs, else by index when N+ = N-, else cyclic), and V, singular values,
cumulative explained variance, e^z, v^z, |e^z|, ActAdd vector, n_rows and rank are compared. Prints one
line per problem and exits 1 if there is any; prints "ok N" and exits 0 otherwise.
"""
import sys

import h5py
import numpy as np

DATASETS = ["V", "singular_values", "explained_variance_cumulative", "ez", "vz", "ez_norm", "actadd", "n_rows", "rank", "layers",
            "tasks"]
ROOT_ATTRS = ["k", "oversampling", "power_iterations", "seed", "memory", "memory_bytes", "layer_groups", "rank_tolerance", "warnings", "complete"]


def pairs_of(group):
    n_pos, n_neg = group["pos"].shape[0], group["neg"].shape[0]
    if "pairs" in group:
        return [tuple(p) for p in group["pairs"][()]]
    if n_pos == n_neg:
        return [(i, i) for i in range(n_pos)]
    return [(k % n_pos, k % n_neg) for k in range(max(n_pos, n_neg))]


def contrast_rows(dump, perturbation, task, layer_position, timestep_position):
    group = dump[f"perturbations/{perturbation}/{task}"]
    pairs = pairs_of(group)
    if "pos_rows" in group:
        pos = group["pos_rows"][:, layer_position, timestep_position].astype(np.float32)
        neg = group["neg_rows"][:, layer_position, timestep_position].astype(np.float32)
        return np.concatenate([pos[i] - neg[j] for i, j in pairs])
    pos = group["pos"][:, layer_position, timestep_position].astype(np.float32)
    neg = group["neg"][:, layer_position, timestep_position].astype(np.float32)
    return np.stack([pos[i] - neg[j] for i, j in pairs])


def main():
    dump_path, bases_path, k = sys.argv[1], sys.argv[2], int(sys.argv[3])
    problems = []
    with h5py.File(dump_path, "r") as dump, h5py.File(bases_path, "r") as out:
        tolerance = float(out.attrs.get("rank_tolerance", 0.0))
        layers = list(dump["layers"][()])
        timesteps = list(dump["timesteps"][()])
        for name in ROOT_ATTRS:
            if name not in out.attrs:
                problems.append(f"root attribute {name} missing")
        # Typed: numbers as numbers, complete the enum boolean (numpy's bool through h5py).
        for name in ["k", "oversampling", "power_iterations", "seed", "memory_bytes"]:
            if not isinstance(out.attrs.get(name), (np.integer, int)):
                problems.append(f"root attribute {name} is {out.attrs.get(name)!r}, not an integer")
        if not isinstance(out.attrs.get("rank_tolerance"), (np.floating, float)):
            problems.append("root attribute rank_tolerance is not a number")
        if out.attrs.get("complete") is not np.True_:
            problems.append(f"root attribute complete is {out.attrs.get('complete')!r}, not True")
        index = out["index"]
        paths = [p.decode() if isinstance(p, bytes) else p for p in index["path"][()]]
        for row, path in enumerate(paths):
            basis = out[path]
            for name in DATASETS:
                if name not in basis:
                    problems.append(f"{path}: dataset {name} missing")
            if problems:
                break
            perturbation = basis.attrs["perturbation"].decode()
            tasks = [t.decode() for t in basis["tasks"][()]]
            t = timesteps.index(basis.attrs["timestep"])
            d = np.concatenate([contrast_rows(dump, perturbation, task, layers.index(layer), t)
                                for task in tasks for layer in basis["layers"][()]]).astype(np.float64)
            _, s, vt = np.linalg.svd(d, full_matrices=False)
            s = np.pad(s, (0, max(0, k - len(s))))  # fewer rows than k: the rest are zero
            V = basis["V"][()].astype(np.float64)
            sv = basis["singular_values"][()]
            a = d.mean(axis=0)
            ez = V.T @ a
            # The numerical rank (at most k); V's columns past it are arbitrary, so only the first
            # `rank` span the data's subspace.
            rank = min(k, int(np.sum(s > tolerance * s[0])))
            checks = {
                "V shape": V.shape == (d.shape[1], k),
                "V orthonormal": np.abs(V.T @ V - np.eye(k)).max() < 1e-5,
                "n_rows": int(basis["n_rows"][()]) == d.shape[0] == int(index["n_rows"][row]),
                "singular values": np.abs(sv - s[:k]).max() <= 1e-3 * s[:k].max(),
                "rank": int(basis["rank"][()]) == rank == int(index["rank"][row]),
                "subspace": np.mean(np.linalg.svd(V[:, :rank].T @ vt[:rank].T, compute_uv=False) ** 2) > 1 - 1e-3,
                "explained variance": np.allclose(basis["explained_variance_cumulative"][()],
                                                  np.cumsum(sv ** 2) / (d ** 2).sum(), rtol=1e-6, atol=1e-9),
                "actadd": np.abs(basis["actadd"][()] - a).max() <= 1e-5 * max(1.0, np.abs(a).max()),
                "ez": np.allclose(basis["ez"][()], ez, rtol=1e-5, atol=1e-6 * max(1.0, np.abs(ez).max())),
                "ez_norm": np.isclose(basis["ez_norm"][()], np.linalg.norm(ez), rtol=1e-5),
                "vz": np.allclose(basis["vz"][()], ez / np.linalg.norm(ez), atol=1e-5),
            }
            problems += [f"{path} ({perturbation}, {'+'.join(tasks)}, layers {basis.attrs['layer_group'].decode()}, t {t}): {name}"
                         for name, ok in checks.items() if not ok]
    for problem in problems:
        print(problem)
    if problems:
        sys.exit(1)
    print(f"ok {len(paths)}")


if __name__ == "__main__":
    main()
