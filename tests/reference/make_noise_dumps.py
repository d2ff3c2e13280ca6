#!/usr/bin/env python3
"""Same-distribution dumps for the chance-level tests (tests/test_chance_calibration.cpp).

Usage: make_noise_dumps.py OUTDIR

Writes noise_N{N}_s{seed}.h5 for N = 3, 5, 10, 30 pairs per side and seeds 1, 2, 3: 4 tasks,
3 layers, 2 timesteps, D = 64, pos and neg drawn independently from ONE distribution (no
perturbation at all): a shared task mean, isotropic noise, and 3 "massive" coordinates with
s.d. 100 as real DiTs have. Also unpaired_s1.h5 (N+ = 12, N- = 9: cyclic pairing). Layout as in
data/FORMAT.md (format_version 1, pooled [N, L, T, D] float32).
"""
import os
import sys

import h5py
import numpy as np

L, T, D, TASKS = 3, 2, 64, 4


def write(path, rng, n_pos, n_neg):
    with h5py.File(path, "w") as f:
        f.attrs["format_version"] = 1
        f.attrs["model"] = "noise-wam"
        f.attrs["module"] = "action"
        f["layers"] = np.arange(L)
        f["timesteps"] = np.arange(T, dtype=np.float64)
        for task in range(TASKS):
            mean = rng.normal(size=(1, L, T, D))
            scale = np.ones(D)
            scale[:3] = 100.0
            g = f.create_group(f"perturbations/camera/task_{task}")
            for side, n in (("pos", n_pos), ("neg", n_neg)):
                values = mean + rng.normal(size=(n, L, T, D)) * scale
                g.create_dataset(side, data=values.astype(np.float32), chunks=(n, 1, 1, D))


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    for n in (3, 5, 10, 30):
        for seed in (1, 2, 3):
            write(os.path.join(out, f"noise_N{n}_s{seed}.h5"), np.random.default_rng(1000 * n + seed), n, n)
    write(os.path.join(out, "unpaired_s1.h5"), np.random.default_rng(7), 12, 9)


if __name__ == "__main__":
    main()
