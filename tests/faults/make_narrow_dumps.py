#!/usr/bin/env python3
"""Writes narrow_d1.h5 and narrow_d2.h5 (tests/faults/): valid dumps with D = 1 and D = 2, below
the metric's k = 3, two tasks (so that pairwise pools a pair), 2 layers x 2 timesteps, N = 8
paired by index; task_0's pos is shifted along the first axis. Deterministic.
Usage: make_narrow_dumps.py DIR"""
import sys

import h5py
import numpy as np

out = sys.argv[1] if len(sys.argv) > 1 else "."
for dim in (1, 2):
    rng = np.random.default_rng(dim)
    with h5py.File(f"{out}/narrow_d{dim}.h5", "w") as f:
        f.attrs["format_version"] = 1
        f.attrs["model"] = "m"
        f.attrs["module"] = "action"
        f["layers"] = np.array([0, 1], dtype=np.int64)
        f["timesteps"] = np.array([0.0, 1.0])
        for t in range(2):
            g = f.create_group(f"perturbations/camera/task_{t}")
            neg = rng.normal(size=(8, 2, 2, dim)).astype(np.float32)
            pos = rng.normal(size=(8, 2, 2, dim)).astype(np.float32)
            pos[..., 0] += 3.0 if t == 0 else 0.5
            g["pos"] = pos
            g["neg"] = neg
