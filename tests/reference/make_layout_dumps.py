"""Writes valid activation dumps in layouts data/FORMAT.md advises against, for tests/test_layout_warnings.cpp.

usage: make_layout_dumps.py OUT_DIR
advised.h5: the advised layout (no warning). per_sample.h5: chunks (1, L, T, D), the natural order
of a hook, with fletcher32. rows_per_sample.h5: advised pos / neg, rows chunked (1, L, T, R, D).
vlen_strings.h5: the advised chunks, but h5py's default variable-length strings for its attributes.
"""
import os
import sys

import h5py
import numpy as np

out = sys.argv[1]
os.makedirs(out, exist_ok=True)
rng = np.random.default_rng(13)
L, T, D, N, R = 3, 2, 16, 6, 4


def dump(name, *, chunks, rows_chunks=None, text=np.bytes_):
    with h5py.File(os.path.join(out, name + ".h5"), "w", libver=("v110", "v110")) as f:
        f.attrs["format_version"] = 1
        f.attrs["model"] = text("m")
        f.attrs["module"] = text("action")
        f.create_dataset("layers", data=np.arange(L), fletcher32=True)
        f.create_dataset("timesteps", data=np.arange(T, dtype=np.float64), fletcher32=True)
        for task in ("task_0", "task_1"):
            g = f.create_group(f"perturbations/camera/{task}")
            g.attrs["prompt"] = text("put the bowl on the plate")
            for side in ("pos", "neg"):
                g.create_dataset(side, data=rng.normal(size=(N, L, T, D)).astype(np.float32), chunks=chunks,
                                 fletcher32=True)
                if rows_chunks:
                    g.create_dataset(side + "_rows", data=rng.normal(size=(N, L, T, R, D)).astype(np.float32),
                                     chunks=rows_chunks, fletcher32=True)


dump("advised", chunks=(N, 1, 1, D), rows_chunks=(1, 1, 1, R, D))
dump("per_sample", chunks=(1, L, T, D))
dump("rows_per_sample", chunks=(N, 1, 1, D), rows_chunks=(1, L, T, R, D))
dump("vlen_strings", chunks=(N, 1, 1, D), text=str)
