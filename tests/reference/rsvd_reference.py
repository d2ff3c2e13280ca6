#!/usr/bin/env python3
"""Reference for tests/test_randomized_svd.cpp: exact SVD (numpy, float64) of a float32 matrix
with a harmonic spectrum, sigma_i ~ 1/(1+i).

Usage: rsvd_reference.py OUTFILE

The matrix is G diag(1/(1+i)) H with G Gaussian / sqrt(rows) (near-orthonormal columns, so the
spectrum stays close to 1/(1+i)) and H a product of three Householder reflections (dense right
singular vectors); cheap to build even with the reference BLAS this numpy uses.

Writes a little-endian binary file:
  b"WAMRSVD1", int32 case_count, then per case:
  int32 name_length, name bytes, int32 rows, cols, k,
  float32 A[rows * cols] (row-major: the exact matrix the C++ side streams),
  float64 singular_values[k] (of A as float64), float64 total_squared_norm,
  float64 V[cols * k] (row-major: top-k right singular vectors).
"""
import struct
import sys

import numpy as np


def harmonic_matrix(rng, rows, cols):
    a = rng.standard_normal((rows, cols)) / np.sqrt(rows) / (1.0 + np.arange(cols))
    for _ in range(3):
        v = rng.standard_normal(cols)
        v /= np.linalg.norm(v)
        a -= 2.0 * np.outer(a @ v, v)
    return a


def main():
    rng = np.random.default_rng(20260102)
    rows, cols, k = 5000, 512, 64
    cases = [("harmonic_decay", harmonic_matrix(rng, rows, cols))]
    out = bytearray(b"WAMRSVD1") + struct.pack("<i", len(cases))
    for name, a in cases:
        a = np.ascontiguousarray(a, dtype=np.float32)
        x = a.astype(np.float64)
        _, s, vt = np.linalg.svd(x, full_matrices=False)
        out += struct.pack("<i", len(name)) + name.encode()
        out += struct.pack("<iii", rows, cols, k)
        out += a.astype("<f4").tobytes()
        out += s[:k].astype("<f8").tobytes()
        out += struct.pack("<d", float(np.sum(x * x)))
        out += np.ascontiguousarray(vt[:k].T).astype("<f8").tobytes()
    with open(sys.argv[1], "wb") as f:
        f.write(out)


if __name__ == "__main__":
    main()
