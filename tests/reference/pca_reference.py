#!/usr/bin/env python3
"""Reference for tests/test_top_directions.cpp: exact SVD (numpy, float64) of random float32 matrices.

Usage: pca_reference.py OUTFILE

Writes a little-endian binary file:
  b"WAMPCA01", int32 case_count, then per case:
  int32 name_length, name bytes, int32 P, D, k, center,
  float32 d[P * D] (row-major: the exact input the C++ side decomposes),
  float64 singular_values[min(P, D)] (of d, centred by its column mean in float64 when center),
  float64 total_squared_norm, float64 V[D * k] (row-major: top-k right singular vectors).
"""
import struct
import sys

import numpy as np


def cases(rng):
    yield "gaussian", rng.standard_normal((30, 2048)), 3, 0
    yield "gaussian_centred", rng.standard_normal((30, 2048)), 3, 1
    # Residual streams carry a few "massive activation" dimensions, orders of magnitude larger.
    massive = rng.standard_normal((40, 2048))
    massive[:, [7, 300, 1999, 1024]] *= np.array([3000.0, 1000.0, 500.0, 100.0])
    yield "massive_columns", massive, 6, 0
    yield "massive_columns_centred", massive + 50.0 * rng.standard_normal(2048), 6, 1
    offset = 10.0 * rng.standard_normal(2048) + rng.standard_normal((30, 2048))
    yield "common_offset", offset, 3, 0
    yield "common_offset_centred", offset, 3, 1
    low_rank = (rng.standard_normal((20, 3)) * [30.0, 10.0, 3.0]) @ rng.standard_normal((3, 512))
    yield "low_rank_plus_noise", low_rank + 0.01 * rng.standard_normal((20, 512)), 3, 1
    decaying = rng.standard_normal((100, 300)) * (1.0 / (1.0 + np.arange(300)))
    yield "many_rows", decaying, 5, 0
    yield "more_rows_than_columns", rng.standard_normal((50, 16)), 4, 1
    # Two tasks pooled (pairwise): 60 contrastive directions, two offsets; above 40 rows the top
    # eigenpairs come from Spectra's Lanczos.
    pooled = np.concatenate([offset, 8.0 * rng.standard_normal(2048) + rng.standard_normal((30, 2048))])
    yield "two_tasks_pooled", pooled, 3, 0
    yield "two_tasks_pooled_centred", pooled, 3, 1
    # Above kKrylovRows rows (the matrix-free route): wide (P < D) and tall (P > D, the covariance
    # route by default), a planted decaying spectrum over noise plus a common offset.
    wide = (rng.standard_normal((400, 6)) * [40.0, 25.0, 12.0, 6.0, 3.0, 2.0]) @ rng.standard_normal((6, 1024))
    wide += rng.standard_normal((400, 1024)) + 2.0 * rng.standard_normal(1024)
    yield "wide_many_pairs", wide, 3, 0
    yield "wide_many_pairs_centred", wide, 3, 1
    tall = (rng.standard_normal((900, 5)) * [30.0, 20.0, 10.0, 5.0, 2.0]) @ rng.standard_normal((5, 256))
    tall += rng.standard_normal((900, 256)) + 3.0 * rng.standard_normal(256)
    yield "tall_more_pairs_than_columns", tall, 3, 0
    yield "tall_more_pairs_than_columns_centred", tall, 3, 1


def main():
    rng = np.random.default_rng(20260101)
    out = bytearray(b"WAMPCA01")
    records = []
    for name, data, k, center in cases(rng):
        d = np.ascontiguousarray(data, dtype=np.float32)
        x = d.astype(np.float64)
        if center:
            x = x - x.mean(axis=0)
        _, s, vt = np.linalg.svd(x, full_matrices=False)
        rec = bytearray()
        rec += struct.pack("<i", len(name)) + name.encode()
        rec += struct.pack("<iiii", d.shape[0], d.shape[1], k, center)
        rec += d.astype("<f4").tobytes()
        rec += s.astype("<f8").tobytes()
        rec += struct.pack("<d", float(np.sum(x * x)))
        rec += np.ascontiguousarray(vt[:k].T).astype("<f8").tobytes()
        records.append(rec)
    out += struct.pack("<i", len(records))
    for rec in records:
        out += rec
    with open(sys.argv[1], "wb") as f:
        f.write(out)


if __name__ == "__main__":
    main()
