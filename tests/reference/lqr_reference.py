"""References for tests/test_wa_lqr.cpp, from scipy and Python's math.

usage: lqr_reference.py dare PROBLEM ANSWER
         PROBLEM: "d du r", then A (d x d), B (d x du), Q (d x d) as whitespace-separated rows.
         ANSWER: K (du x d) then P (d x d) of the infinite-horizon LQR, from
         scipy.linalg.solve_discrete_are with R = r I, K = (R + B'PB)^-1 B'PA.
       lqr_reference.py schedule R_INIT R_FINAL TAU_R CHUNKS ANSWER
         ANSWER: r(tau) = min(R_final, R_init exp(tau / tau_R)) for tau = 0 .. CHUNKS - 1, one repr a line.
"""
import math
import sys

import numpy as np


def dare(problem_path, answer_path):
    import scipy.linalg

    values = open(problem_path).read().split()
    d, du, r = int(values[0]), int(values[1]), float(values[2])
    numbers = np.array([float(v) for v in values[3:]])
    A = numbers[: d * d].reshape(d, d)
    B = numbers[d * d : d * d + d * du].reshape(d, du)
    Q = numbers[d * d + d * du : 2 * d * d + d * du].reshape(d, d)
    assert numbers.size == 2 * d * d + d * du, numbers.size
    R = r * np.eye(du)
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    # The residual of the Riccati equation, so a bad scipy answer cannot pass for a reference.
    residual = A.T @ P @ A - P - A.T @ P @ B @ K + Q
    assert np.abs(residual).max() <= 1e-9 * max(1.0, np.abs(P).max()), np.abs(residual).max()
    with open(answer_path, "w") as out:
        for value in np.concatenate([K.ravel(), P.ravel()]):
            out.write(repr(float(value)) + "\n")


def schedule(r_init, r_final, tau_r, chunks, answer_path):
    with open(answer_path, "w") as out:
        for tau in range(int(chunks)):
            out.write(repr(min(float(r_final), float(r_init) * math.exp(tau / float(tau_r)))) + "\n")


if __name__ == "__main__":
    {"dare": dare, "schedule": schedule}[sys.argv[1]](*sys.argv[2:])
