#!/usr/bin/env python3
"""Reference optima for the linear soft-margin SVM (tests/test_linear_svm.cpp).

Usage: svm_reference.py OUTFILE

Generates random problems from a fixed seed (separable, overlapping, degenerate, very
large and very small scales; d = 3, N in [2, 300]), solves each with libsvm through
sklearn.svm.SVC(kernel='linear'), and writes a plain-text file:

    problems K
    problem NAME N D C PRIMAL DUAL OK   (once per problem, followed by N lines)
    x_1 ... x_D y                        (full-precision repr floats)

PRIMAL is the primal objective 0.5 w'w + C sum max(0, 1 - y (w'x + b)) evaluated at
libsvm's coef_ / intercept_ (an upper bound on the optimum: libsvm may stop slightly
early); DUAL is the dual objective of libsvm's alphas (a lower bound, by weak duality);
OK is 0 where libsvm hit its iteration cap.
"""
import sys
import warnings

import numpy as np
from sklearn.svm import SVC

C = 10.0
D = 3
# libsvm needs ~C * scale^2 iterations on overlapping points at large scales, and cycles on a
# few degenerate problems (its kernel cache is single precision): cap it (its primal is then
# a looser upper bound, flagged in the output) to keep the run to seconds.
MAX_ITER = 200_000


def gaussian_pair(rng, n_pos, n_neg, separation):
    direction = rng.normal(size=D)
    direction /= np.linalg.norm(direction)
    centre = rng.normal(size=D) * rng.uniform(0.0, 2.0)
    spread = np.diag(rng.uniform(0.2, 1.5, size=D))  # anisotropic clouds
    pos = centre + 0.5 * separation * direction + rng.normal(size=(n_pos, D)) @ spread
    neg = centre - 0.5 * separation * direction + rng.normal(size=(n_neg, D)) @ spread
    return np.vstack([pos, neg]), np.concatenate([np.ones(n_pos), -np.ones(n_neg)])


def class_sizes(rng, low=1, high=150):
    return int(rng.integers(low, high + 1)), int(rng.integers(low, high + 1))


def make_problem(rng, kind):
    if kind == "separable":
        X, y = gaussian_pair(rng, *class_sizes(rng), separation=rng.uniform(6.0, 12.0))
    elif kind == "overlapping":
        X, y = gaussian_pair(rng, *class_sizes(rng), separation=rng.uniform(0.0, 3.0))
    elif kind == "identical_opposite":  # some points repeated with the opposite label
        X, y = gaussian_pair(rng, *class_sizes(rng, 2, 100), separation=rng.uniform(0.5, 4.0))
        picks = rng.choice(len(y), size=max(1, len(y) // 5), replace=False)
        X, y = np.vstack([X, X[picks]]), np.concatenate([y, -y[picks]])
    elif kind == "collapsed_class":  # every positive at one point
        X, y = gaussian_pair(rng, *class_sizes(rng, 1, 120), separation=rng.uniform(0.5, 6.0))
        X[y > 0] = X[y > 0][0]
    elif kind == "single_per_class":
        X, y = gaussian_pair(rng, 1, 1, separation=rng.choice([0.05, 0.3, 1.0, 3.0]))
    elif kind == "duplicates":  # a few distinct points, each repeated many times
        X, y = gaussian_pair(rng, *class_sizes(rng, 1, 6), separation=rng.uniform(0.0, 4.0))
        reps = rng.integers(1, 30, size=len(y))
        X, y = np.repeat(X, reps, axis=0), np.repeat(y, reps)
    elif kind == "planar":  # all points on a plane through an offset origin
        X, y = gaussian_pair(rng, *class_sizes(rng), separation=rng.uniform(0.5, 5.0))
        X[:, 2] = 0.3 * X[:, 0] - 0.7 * X[:, 1] + 5.0
    else:
        raise ValueError(kind)
    return X, y


def solve(X, y):
    # The bias is unregularised, so translating the points changes only b: centre them for
    # libsvm, which caches the kernel in single precision (offsets would swamp it).
    centre = X.mean(axis=0)
    model = SVC(kernel="linear", C=C, tol=1e-10, max_iter=MAX_ITER, shrinking=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model.fit(X - centre, y)
    converged = not any("terminated early" in str(w.message) for w in caught)
    assert list(model.classes_) == [-1.0, 1.0]
    w = model.coef_[0]  # decision_function = x w + b > 0 -> +1
    b = model.intercept_[0] - centre @ w
    primal = 0.5 * w @ w + C * np.maximum(0.0, 1.0 - y * (X @ w + b)).sum()
    alpha = np.abs(model.dual_coef_[0])
    u = model.dual_coef_[0] @ X[model.support_]
    dual = alpha.sum() - 0.5 * u @ u
    return primal, dual, converged


def main():
    rng = np.random.default_rng(20240611)
    kinds = ["separable", "overlapping", "identical_opposite", "collapsed_class",
             "single_per_class", "duplicates", "planar"]
    scales = [("unit", lambda: 1.0), ("large", lambda: 10.0 ** rng.uniform(4, 6)),
              ("small", lambda: 10.0 ** -rng.uniform(4, 6))]
    problems = []
    for repeat in range(12):
        for kind in kinds:
            for scale_name, scale in scales:
                if scale_name != "unit" and repeat >= 5:
                    continue
                X, y = make_problem(rng, kind)
                X, y = X[:300], y[:300]
                if len(np.unique(y)) < 2:  # the cut removed a class: use one pair instead
                    X, y = gaussian_pair(rng, 1, 1, separation=1.0)
                X = X * scale()
                problems.append((f"{kind}_{scale_name}_{repeat}", X, y))
    with open(sys.argv[1], "w") as out:
        out.write(f"problems {len(problems)}\n")
        for name, X, y in problems:
            primal, dual, converged = solve(X, y)
            out.write(f"problem {name} {len(y)} {D} {C!r} {primal!r} {dual!r} {int(converged)}\n")
            for row, label in zip(X, y):
                out.write(" ".join(repr(float(v)) for v in row) + f" {float(label)!r}\n")


if __name__ == "__main__":
    main()
