"""The SVM problems of a run's chance level, for bench/null_svm_bench.cpp.

usage: /usr/bin/python3 bench/null_svm_problems.py OUT.h5 PROBLEMS.bin
OUT.h5 is what `separability ... --save-null -o OUT` writes: per row its points as given to the SVM
(`points`, float32, `point_offsets`) and every permutation's labels (`null_labels`). A sign-flip null
of the default (uncentred) PCA keeps the row's points, so each (row, permutation) is one SVM on those
points with new labels. PROBLEMS.bin: int32 rows, then per row int32 n, d, K, n * d float32 points
(row-major), K * n int8 labels.
"""
import struct
import sys

import h5py
import numpy as np


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    with h5py.File(sys.argv[1], "r") as f:
        points = f["points"][...].astype(np.float32)
        offsets = f["point_offsets"][...]
        null_labels = f["null_labels"][...].astype(np.int8)
        K = f["null_hinge"].shape[1]
    rows = len(offsets) - 1
    with open(sys.argv[2], "wb") as out:
        out.write(struct.pack("<i", rows))
        at = 0
        for r in range(rows):
            n = int(offsets[r + 1] - offsets[r])
            out.write(struct.pack("<iii", n, points.shape[1], K))
            out.write(np.ascontiguousarray(points[offsets[r]:offsets[r + 1]]).tobytes())
            out.write(np.ascontiguousarray(null_labels[at:at + K * n]).tobytes())
            at += K * n
    print(f"{rows} rows, {rows * K} problems -> {sys.argv[2]}")


if __name__ == "__main__":
    main()
