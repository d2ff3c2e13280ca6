#!/usr/bin/env python3
"""Reference for tests/test_chance_level.cpp: checks the permutation null, p-values, q-values and the
held-out (CV) loss of `wam-separability separability DUMP -o OUT --permutations K --cv F --save-null`
against a straightforward numpy / scikit-learn re-implementation of the metric.

Usage:
  chance_reference.py make-dump DUMP.h5      writes a small float32 dump whose tasks take the
                                             label-permutation null (N+ != N-, cyclic pairing;
                                             explicit pairs reusing a sample) and the sign-flip
                                             null with shuffled explicit pairs
  chance_reference.py check DUMP.h5 OUT      compares OUT.csv / OUT.h5 with the reference
  chance_reference.py self-test DUMP.h5 OUT  the check must fail on every deliberate error (in a
                                             copy of the tool's outputs, or in the reference)

For every row (perturbation x task x layer x timestep) of OUT.csv, from the raw pooled pos / neg of
DUMP (pairing per data/FORMAT.md: explicit /pairs, else by index if N+ = N-, else cyclic):
  * each permutation j is rebuilt from OUT.h5's null_labels: sign-flip (every sample in at most one
    pair): pair k's members are swapped iff their labels are; label permutation: the +1 points
    (sorted) are the new pos, the -1 points (sorted) the new neg, and pair (p, n) pairs the p-th new
    pos with the n-th new neg;
  * the metric is recomputed: d_k = pos - neg over the pairs, top-3 right singular vectors of the
    (uncentred) d_k by numpy SVD, projection of every point, centring on the centroid and division by
    the RMS distance to it, linear SVM C = 10 (sklearn SVC, tol 1e-12; b then re-optimised exactly for
    the returned w) and the mean hinge loss;
  * null_hinge[r, j] is compared with it (|diff| <= HINGE_TOL), null_hinge_median / null_hinge_q05
    with numpy.quantile of the reference null, p_value with (1 + #{null <= observed + 1e-9}) / (K + 1)
    (exactly on the tool's own null; on the reference null within the counts that HINGE_TOL leaves
    ambiguous), q_value with Benjamini-Hochberg over all rows, beats_chance with q <= alpha;
  * the observed hinge_loss and points (up to the sign of each direction) are compared too;
  * the CV loss is recomputed with OUT.h5's cv_fold: for each fold f, PCA on the pairs with neither
    member in f, scaling fitted on the points outside f, SVM on them, hinge and accuracy on the points
    in f, pooled over folds.

Tolerances: the tool certifies its SVM by a relative duality gap of 1e-7 and then polishes the KKT
system; the reference's own error in the mean hinge is bounded from its duality gap
(|H - H*| <= gap/C + sqrt(2 gap) (|w| + sqrt(2 gap)) / C, over N) and required below 1e-6. Both are
far inside HINGE_TOL = 1e-4 absolute on a mean hinge of order 0.1-1, while a wrong label, pair,
direction or scaling moves it by 1e-2 or more. Prints one line per problem and exits 1 if there are
any; prints "ok ..." and exits 0 otherwise.
"""
import csv
import math
import sys
import warnings

import h5py
import numpy as np
from sklearn.svm import SVC

C = 10.0
K_PCA = 3
HINGE_TOL = 1e-4
TIE = 1e-9  # the tool's kNullTieTolerance
REFERENCE_BOUND = 1e-6


def natural_key(name):
    import re
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


def pairs_of(group):
    n_pos, n_neg = group["pos"].shape[0], group["neg"].shape[0]
    if "pairs" in group:
        return [(int(p), int(n)) for p, n in group["pairs"][()]]
    if n_pos == n_neg:
        return [(i, i) for i in range(n_pos)]
    return [(k % n_pos, k % n_neg) for k in range(max(n_pos, n_neg))]


# ---------------------------------------------------------------------------------------------
# The metric, straightforwardly.

def optimal_b(s, y):
    """Exact minimiser of sum max(0, 1 - y (s + b)) over b (convex, piecewise linear: a breakpoint)."""
    candidates = y - s
    totals = np.array([np.maximum(0.0, 1.0 - y * (s + b)).sum() for b in candidates])
    return float(candidates[np.argmin(totals)]), float(totals.min())


def certified(Z, y, alpha):
    """For a dual point alpha (clipped to [0, C]): w(alpha), the best b, mean hinge, and the duality gap."""
    alpha = np.clip(alpha, 0.0, C)
    w = (alpha * y) @ Z
    b, hinge_sum = optimal_b(Z @ w, y)
    primal = 0.5 * w @ w + C * hinge_sum
    dual = alpha.sum() - 0.5 * w @ w
    # the equality constraint sum alpha y = 0 holds to rounding; its violation is charged to the gap
    gap = max(primal - dual, 0.0) + abs(alpha @ y) * (1 + abs(b))
    return w, b, hinge_sum, gap


def svm_mean_hinge(Z, y):
    """Linear SVM (C = 10, unregularised bias): libsvm's dual solution, polished by solving the KKT
    system on its free support vectors. Returns (w, b, mean hinge, bound on the mean hinge's error)."""
    n = len(y)
    model = SVC(kernel="linear", C=C, tol=1e-9, max_iter=10**6, shrinking=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # an early stop shows in the certified gap below
        model.fit(Z, y)
    alpha = np.zeros(n)
    alpha[model.support_] = np.abs(model.dual_coef_.ravel())
    best = certified(Z, y, alpha)
    free = np.flatnonzero((alpha > 1e-8 * C) & (alpha < C * (1 - 1e-8)))
    bounded = np.flatnonzero(alpha >= C * (1 - 1e-8))
    for _ in range(4):  # polish, then re-read the active set off the polished margins
        if len(free) == 0:
            break
        # unknowns alpha_free, b: y_i (w x_i + b) = 1 on the free set, sum alpha y = 0
        G = Z @ Z.T
        m = len(free)
        A = np.zeros((m + 1, m + 1))
        rhs = np.zeros(m + 1)
        A[:m, :m] = (y[free, None] * y[None, free]) * G[np.ix_(free, free)]
        A[:m, m] = y[free]
        rhs[:m] = 1.0 - y[free] * (C * (y[bounded] @ G[np.ix_(bounded, free)]) if len(bounded) else 0.0)
        A[m, :m] = y[free]
        rhs[m] = -C * y[bounded].sum()
        solution = np.linalg.lstsq(A, rhs, rcond=None)[0]
        polished = np.zeros(n)
        polished[bounded] = C
        polished[free] = solution[:m]
        candidate = certified(Z, y, polished)
        if candidate[3] < best[3]:
            best = candidate
        margin = y * (Z @ candidate[0] + candidate[1])
        free = np.flatnonzero(np.abs(margin - 1) <= 1e-9)
        bounded = np.flatnonzero(margin < 1 - 1e-9)
    w, b, hinge_sum, gap = best
    wn = math.sqrt(w @ w)
    # P(w, b) - P* <= gap and P is 1-strongly convex in w: |w - w*| <= sqrt(2 gap), so
    # |H - H*| <= (gap + |(|w|^2 - |w*|^2)| / 2) / C
    bound = (gap + math.sqrt(2 * gap) * (wn + math.sqrt(2 * gap))) / C / n
    return w, b, hinge_sum / n, bound


def directions(D, norms_of_pairs):
    """Top-3 right singular vectors of the uncentred d_k, only the numerically real ones."""
    _, S, Vt = np.linalg.svd(D, full_matrices=False)
    floor = 2.0**-23 * math.sqrt(norms_of_pairs)
    rank = int(np.sum(S[:K_PCA] > max(floor, 8 * D.shape[0] * np.finfo(float).eps * S[0])))
    return Vt[:rank].T


def fit_scaling(Z, rows):
    centre = Z[rows].mean(axis=0)
    rms = math.sqrt(((Z[rows] - centre) ** 2).sum() / len(rows))
    return centre, (rms if rms > 1e-300 else 1.0)


def metric(X, y, pairs, mutate=None):
    """X [n, D] float64 points, y labels, pairs (pos point, neg point). Returns (scaled Z, hinge, bound)."""
    D = np.stack([X[a] - X[b] for a, b in pairs])
    if mutate == "center":
        D = D - D.mean(axis=0)
    sq = float(sum(X[a] @ X[a] + X[b] @ X[b] for a, b in pairs))
    V = directions(D, sq)
    Z = X @ V
    if mutate != "no-scaling":
        centre, rms = fit_scaling(Z, np.arange(len(y)))
        Z = (Z - centre) / rms
    _, _, hinge, bound = svm_mean_hinge(Z, y)
    return Z, hinge, bound


def optimal_b_interval(s, y):
    """Every b minimising sum max(0, 1 - y (s + b)) for this w: [low, high] (one point unless no
    free support vector pins b; then any b in it is an optimum of the training problem)."""
    candidates = y - s
    totals = np.array([np.maximum(0.0, 1.0 - y * (s + b)).sum() for b in candidates])
    best = candidates[totals <= totals.min() + 1e-9 * max(1.0, totals.min())]
    return float(best.min()), float(best.max())


def held_out_range(t, y, low, high):
    """Range of the held-out hinge sum and of the correct count over b in [low, high]."""
    points = [low, high] + [b for b in (y - t).tolist() + (-t).tolist() if low < b < high]
    points = np.sort(np.array(points))
    points = np.concatenate([points, (points[1:] + points[:-1]) / 2])
    hinge = np.array([np.maximum(0.0, 1.0 - y * (t + b)).sum() for b in points])
    correct = np.array([(y * (t + b) > 0).sum() for b in points])
    return hinge.min(), hinge.max(), correct.min(), correct.max()


def held_out(X, y, pairs, fold, mutate=None):
    """Pooled held-out hinge and accuracy: (hinge, accuracy, [hinge low, high], [accuracy low, high],
    error bound). Where a fold's SVM has a non-unique bias the ranges cover every optimal b."""
    hinge = correct = tested = 0.0
    hinge_range = np.zeros(2)
    correct_range = np.zeros(2)
    bounds = 0.0
    for f in sorted(set(fold.tolist())):
        train_pairs = [(a, b) for a, b in pairs if fold[a] != f and fold[b] != f]
        test = np.flatnonzero(fold == f)
        train = np.flatnonzero(fold != f)
        if not train_pairs or len(test) == 0:
            continue
        D = np.stack([X[a] - X[b] for a, b in train_pairs])
        sq = float(sum(X[a] @ X[a] + X[b] @ X[b] for a, b in train_pairs))
        V = directions(D, sq)
        Z = X @ V
        centre, rms = fit_scaling(Z, train if mutate != "cv-scale-all" else np.arange(len(y)))
        Z = (Z - centre) / rms
        w, b, _, bound = svm_mean_hinge(Z[train], y[train])
        bounds = max(bounds, bound)
        t = Z[test] @ w
        margin = y[test] * (t + b)
        hinge += np.maximum(0.0, 1.0 - margin).sum()
        correct += (margin > 0).sum()
        low, high = optimal_b_interval(Z[train] @ w, y[train])
        h_low, h_high, c_low, c_high = held_out_range(t, y[test], min(low, b), max(high, b))
        # a test point within 1e-6 of the boundary may go either way
        near = int((np.abs(margin) < 1e-6).sum())
        hinge_range += (h_low, h_high)
        correct_range += (c_low - near, c_high + near)
        tested += len(test)
    return hinge / tested, correct / tested, hinge_range / tested, correct_range / tested, bounds


def quantile(values, q):
    return float(np.quantile(np.asarray(values, dtype=np.float64), q))


def p_value(null, observed):
    return (1 + int(np.sum(np.asarray(null) <= observed + TIE))) / (len(null) + 1)


def benjamini_hochberg(p):
    p = np.asarray(p, dtype=np.float64)
    m = len(p)
    order = np.argsort(p, kind="stable")
    q = np.empty(m)
    running = 1.0
    for rank in range(m - 1, -1, -1):
        running = min(running, m * p[order[rank]] / (rank + 1))
        q[order[rank]] = running
    return q


# ---------------------------------------------------------------------------------------------
# Reading the tool's outputs.

def read_csv(path):
    with open(path, newline="") as handle:  # a plain table: the header row first
        return list(csv.DictReader(handle))


def read_outputs(prefix):
    rows = read_csv(prefix + ".csv")
    with h5py.File(prefix + ".h5", "r") as f:
        arrays = {name: f[name][()] for name in ("points", "labels", "point_offsets", "null_hinge", "null_labels", "cv_fold")}
        table = {name: f["rows"][name][()] for name in f["rows"]}
        alpha = float(f.attrs["alpha"])
    return rows, arrays, table, alpha


class FirstProblem(Exception):
    pass


class StopAtFirst(list):
    def append(self, item):
        super().append(item)
        raise FirstProblem()


def check(dump_path, rows, arrays, table, alpha, mutate=None, stop_early=False):
    if stop_early:
        problems = StopAtFirst()
        try:
            return check_rows(dump_path, rows, arrays, table, alpha, mutate, problems)
        except FirstProblem:
            return list(problems), "stopped at the first problem"
    return check_rows(dump_path, rows, arrays, table, alpha, mutate, [])


def check_rows(dump_path, rows, arrays, table, alpha, mutate, problems):
    K = arrays["null_hinge"].shape[1]
    offsets = arrays["point_offsets"]
    if len(offsets) != len(rows) + 1 or arrays["null_hinge"].shape[0] != len(rows):
        return [f"{len(rows)} CSV rows, point_offsets {offsets.shape}, null_hinge {arrays['null_hinge'].shape}"], "layout"
    if arrays["null_labels"].shape != (K * offsets[-1],) or arrays["cv_fold"].shape != (offsets[-1],):
        return [f"null_labels {arrays['null_labels'].shape} / cv_fold {arrays['cv_fold'].shape} for {offsets[-1]} points, K = {K}"], "layout"
    # q-values and beats_chance over all rows.
    tool_p = np.array([float(row["p_value"]) for row in rows])
    tool_q = np.array([float(row["q_value"]) for row in rows])
    want_q = benjamini_hochberg(tool_p)
    if mutate == "bh":
        want_q = np.minimum(1.0, tool_p * len(tool_p))  # Bonferroni, not BH
    for r, row in enumerate(rows):
        if abs(tool_q[r] - want_q[r]) > 1e-12:
            problems.append(f"row {r}: q_value {tool_q[r]!r}, Benjamini-Hochberg {want_q[r]!r}")
        if row["beats_chance"] != ("true" if tool_q[r] <= alpha else "false"):
            problems.append(f"row {r}: beats_chance {row['beats_chance']} with q = {tool_q[r]!r}, alpha = {alpha}")
    worst = {"null": 0.0, "observed": 0.0, "points": 0.0, "cv_hinge": 0.0, "quantile": 0.0, "bound": 0.0}
    kinds = {}
    ref_p = []
    degenerate = []  # rows whose CV fits have a non-unique bias
    with h5py.File(dump_path, "r") as dump:
        layers = [int(v) for v in dump["layers"][()]]
        timesteps = [float(v) for v in dump["timesteps"][()]]
        for r, row in enumerate(rows):
            name = f"row {r} ({row['perturbation']}/{row['task']} L{row['layer']} t{row['timestep']})"
            # The CSV and rows/ in OUT.h5 hold the same numbers.
            for column in ("hinge_loss", "null_hinge_median", "null_hinge_q05", "p_value", "q_value", "cv_hinge_loss", "cv_accuracy"):
                if float(row[column]) != float(table[column][r]):
                    problems.append(f"{name}: {column} CSV {row[column]} != OUT.h5 rows/{column} {table[column][r]!r}")
            group = dump[f"perturbations/{row['perturbation']}/{row['task']}"]
            l, t = layers.index(int(row["layer"])), timesteps.index(float(row["timestep"]))
            pos = group["pos"][:, l, t].astype(np.float32).astype(np.float64)
            neg = group["neg"][:, l, t].astype(np.float32).astype(np.float64)
            n_pos, n_neg = len(pos), len(neg)
            X = np.concatenate([pos, neg])
            n = n_pos + n_neg
            pairs = [(p, n_pos + q) for p, q in pairs_of(group)]
            begin, end = int(offsets[r]), int(offsets[r + 1])
            y = np.array([1.0] * n_pos + [-1.0] * n_neg)
            if end - begin != n or not np.array_equal(arrays["labels"][begin:end], y):
                problems.append(f"{name}: labels in OUT.h5 are not {n_pos} x +1 then {n_neg} x -1")
                continue
            members = [i for pair in pairs for i in pair]
            paired = len(members) == len(set(members))
            kind = "sign-flip" if paired else "label-permutation"
            kinds[kind] = kinds.get(kind, 0) + 1
            if row["null"] != kind:
                problems.append(f"{name}: null '{row['null']}', expected '{kind}'")

            # Observed metric and points.
            Z, observed, bound = metric(X, y, pairs, mutate)
            worst["bound"] = max(worst["bound"], bound)
            tool_observed = float(row["hinge_loss"])
            worst["observed"] = max(worst["observed"], abs(observed - tool_observed))
            if abs(observed - tool_observed) > HINGE_TOL:
                problems.append(f"{name}: hinge_loss {tool_observed:.9f}, reference {observed:.9f}")
            P = arrays["points"][begin:end, :Z.shape[1]].astype(np.float64)
            signs = np.sign(np.sum(P * Z, axis=0))
            dev = float(np.abs(P - Z * signs).max())
            worst["points"] = max(worst["points"], dev)
            if dev > 1e-4:
                problems.append(f"{name}: points differ from the reference by {dev:.3g} (up to sign)")

            # The null, permutation by permutation.
            null = []
            tool_null = arrays["null_hinge"][r]
            for j in range(K):
                start = K * begin + j * n
                labels = arrays["null_labels"][start:start + n].astype(np.float64)
                if mutate == "offset":
                    labels = arrays["null_labels"][start + 1:start + 1 + n].astype(np.float64)
                    if len(labels) < n:
                        labels = np.concatenate([labels, [1.0]])
                if paired:
                    new_pairs = []
                    for a, b in pairs:
                        if labels[a] == labels[b]:
                            problems.append(f"{name} perm {j}: pair ({a}, {b}) has labels {labels[a]}, {labels[b]}")
                        new_pairs.append((b, a) if labels[a] < 0 else (a, b))
                else:
                    new_pos, new_neg = np.flatnonzero(labels > 0), np.flatnonzero(labels < 0)
                    if len(new_pos) != n_pos or len(new_neg) != n_neg:
                        problems.append(f"{name} perm {j}: {len(new_pos)} +1 and {len(new_neg)} -1 labels")
                        continue
                    new_pairs = [(int(new_pos[p]), int(new_neg[q - n_pos])) for p, q in pairs]
                    if mutate == "old-pairs":
                        new_pairs = pairs
                if mutate == "unpermuted":
                    labels = y
                _, hinge, bound = metric(X, labels, new_pairs, mutate)
                worst["bound"] = max(worst["bound"], bound)
                null.append(hinge)
                worst["null"] = max(worst["null"], abs(hinge - tool_null[j]))
                if abs(hinge - tool_null[j]) > HINGE_TOL:
                    problems.append(f"{name} perm {j}: null_hinge {tool_null[j]:.9f}, reference {hinge:.9f}")
            if len(null) != K:
                continue

            # Median, q05, p-value.
            for column, q in (("null_hinge_median", 0.5), ("null_hinge_q05", 0.05)):
                tool_value = float(row[column])
                if abs(tool_value - quantile(tool_null, q)) > 1e-12:
                    problems.append(f"{name}: {column} {tool_value!r} is not numpy.quantile of its null_hinge ({quantile(tool_null, q)!r})")
                worst["quantile"] = max(worst["quantile"], abs(tool_value - quantile(null, q)))
                if abs(tool_value - quantile(null, q)) > HINGE_TOL:
                    problems.append(f"{name}: {column} {tool_value:.9f}, reference {quantile(null, q):.9f}")
            tool_p = float(row["p_value"])
            if abs(tool_p - p_value(tool_null, tool_observed)) > 1e-15:
                problems.append(f"{name}: p_value {tool_p!r}, from its own null and hinge_loss {p_value(tool_null, tool_observed)!r}")
            null = np.asarray(null)
            low = (1 + int(np.sum(null <= observed - HINGE_TOL))) / (K + 1)
            high = (1 + int(np.sum(null <= observed + TIE + HINGE_TOL))) / (K + 1)
            if not low - 1e-15 <= tool_p <= high + 1e-15:
                problems.append(f"{name}: p_value {tool_p!r}, reference [{low}, {high}] (observed {observed:.9f})")
            ref_p.append(p_value(null, observed))

            # Held-out loss with the tool's folds.
            fold = arrays["cv_fold"][begin:end].astype(np.int64)
            if mutate == "fold":
                fold = np.roll(fold, 1)
            if paired and any(fold[a] != fold[b] for a, b in pairs):
                problems.append(f"{name}: the members of a pair are in different folds")
            cv_hinge, cv_accuracy, hinge_range, accuracy_range, bound = held_out(X, y, pairs, fold, mutate)
            worst["bound"] = max(worst["bound"], bound)
            tool_cv, tool_accuracy = float(row["cv_hinge_loss"]), float(row["cv_accuracy"])
            if hinge_range[1] - hinge_range[0] > 1e-6:
                degenerate.append(f"{name}: cv_hinge_loss {tool_cv:.9f}, reference {cv_hinge:.9f}, "
                                  f"[{hinge_range[0]:.9f}, {hinge_range[1]:.9f}] over the optimal biases")
            outside = max(hinge_range[0] - tool_cv, tool_cv - hinge_range[1], 0.0)
            worst["cv_hinge"] = max(worst["cv_hinge"], outside)
            if outside > HINGE_TOL:
                problems.append(f"{name}: cv_hinge_loss {tool_cv:.9f}, reference {cv_hinge:.9f} "
                                f"(range [{hinge_range[0]:.9f}, {hinge_range[1]:.9f}] over the optimal biases)")
            if not accuracy_range[0] - 1e-12 <= tool_accuracy <= accuracy_range[1] + 1e-12:
                problems.append(f"{name}: cv_accuracy {tool_accuracy!r}, reference {cv_accuracy:.9f} "
                                f"(range [{accuracy_range[0]:.9f}, {accuracy_range[1]:.9f}])")

    if len(ref_p) == len(rows) and np.abs(benjamini_hochberg(ref_p) - tool_q).max() > 1e-12:
        print(f"note: q-values from the reference p-values differ by up to {np.abs(benjamini_hochberg(ref_p) - tool_q).max():.3g} "
              "(p-values within the tolerance's ambiguity)")
    if worst["bound"] > REFERENCE_BOUND:
        problems.append(f"the reference SVM's own error bound {worst['bound']:.3g} exceeds {REFERENCE_BOUND}")
    for line in degenerate:
        print("note (non-unique SVM bias in a CV fold):", line)
    summary = (f"{len(rows)} rows x {K} permutations ({', '.join(f'{v} {k}' for k, v in sorted(kinds.items()))}); max |diff|: "
               + ", ".join(f"{k} {v:.2e}" for k, v in worst.items()))
    return problems, summary


# ---------------------------------------------------------------------------------------------

def make_dump(path):
    """Float32 dump: task_0 N+ = 10, N- = 14 (cyclic pairs: label permutation); task_1 N+ = N- = 10
    with shuffled explicit pairs, a matching (sign flip); task_2 explicit pairs reusing samples
    (label permutation). Signal along one direction grows with the layer."""
    rng = np.random.default_rng(11)
    L, T, D = 2, 2, 32
    direction = rng.standard_normal(D)
    direction /= np.linalg.norm(direction)
    with h5py.File(path, "w", libver=("v110", "v110")) as f:
        f.attrs["format_version"] = 1
        f.attrs["model"] = np.bytes_("ref-model")
        f.attrs["module"] = np.bytes_("action")
        f.create_dataset("layers", data=np.array([0, 3], dtype=np.int64))
        f.create_dataset("timesteps", data=np.array([0.0, 0.5]))
        specs = {"task_0": (10, 14, None),
                 "task_1": (10, 10, np.stack([rng.permutation(10), rng.permutation(10)], axis=1)),
                 "task_2": (9, 8, np.array([[0, 0], [1, 1], [2, 2], [3, 3], [4, 4], [5, 5], [6, 6], [7, 7], [8, 0], [0, 5], [4, 7]]))}
        for task, (n_pos, n_neg, pairs) in specs.items():
            g = f.create_group(f"perturbations/camera/{task}")
            base = rng.standard_normal((max(n_pos, n_neg), L, T, D))
            pos = base[:n_pos] + 0.3 * rng.standard_normal((n_pos, L, T, D))
            neg = base[:n_neg] + 0.3 * rng.standard_normal((n_neg, L, T, D))
            for l in range(L):
                for t in range(T):
                    neg[:, l, t] -= (0.05 + 2.0 * l) * (1 - 0.5 * t) * direction
            for name, x in (("pos", pos), ("neg", neg)):
                x = (x * (1 + 2 * np.arange(L))[None, :, None, None]).astype(np.float32)
                g.create_dataset(name, data=x, chunks=(x.shape[0], 1, 1, D), fletcher32=True)
            if pairs is not None:
                g.create_dataset("pairs", data=pairs.astype(np.int64))


def main(argv):
    if len(argv) == 3 and argv[1] == "make-dump":
        make_dump(argv[2])
        return 0
    if len(argv) != 4 or argv[1] not in ("check", "self-test"):
        print(__doc__)
        return 2
    dump_path, prefix = argv[2], argv[3]
    rows, arrays, table, alpha = read_outputs(prefix)
    if argv[1] == "check":
        problems, summary = check(dump_path, rows, arrays, table, alpha)
        for p in problems[:40]:
            print(p)
        if problems:
            print(f"FAILED: {len(problems)} problems; {summary}")
            return 1
        print(f"ok {summary}")
        return 0
    # self-test: every deliberate error is caught (the unmodified check passing is the check mode's job).
    escaped = []

    def expect_failure(label, rows_, arrays_, mutate=None):
        found, _ = check(dump_path, rows_, arrays_, table, alpha, mutate, stop_early=True)
        print(f"self-test {label}: {len(found)} problems" + (f" (first: {found[0]})" if found else ""))
        if not found:
            escaped.append(label)

    for mutate in ("center", "no-scaling", "unpermuted", "old-pairs", "offset", "fold", "cv-scale-all", "bh"):
        expect_failure(f"reference mutated ({mutate})", rows, arrays, mutate)
    # Wrong tool outputs: one null value off by 3e-4, a p-value off by one count, a median from
    # another quantile rule, a CV loss off by 3e-4, two folds swapped.
    import copy
    a = copy.deepcopy(arrays)
    a["null_hinge"][0, 7] += 3e-4
    expect_failure("tool null_hinge + 3e-4", rows, a)
    K = arrays["null_hinge"].shape[1]
    for column, change in (("p_value", lambda v: v + 1 / (K + 1)),
                           ("null_hinge_median", lambda v: v + 3e-4),
                           ("cv_hinge_loss", lambda v: v + 3e-4),
                           ("cv_accuracy", lambda v: v + 1 / 24)):
        r2 = copy.deepcopy(rows)
        r2[1][column] = repr(change(float(r2[1][column])))
        t2 = {k: v.copy() for k, v in table.items()}
        t2[column][1] = float(r2[1][column])
        found, _ = check(dump_path, r2, arrays, t2, alpha, stop_early=True)
        print(f"self-test tool {column} changed: {len(found)} problems")
        if not found:
            escaped.append(column)
    a = copy.deepcopy(arrays)
    f = a["cv_fold"][a["point_offsets"][0]:a["point_offsets"][1]]
    f[:] = np.where(f == 0, 1, np.where(f == 1, 0, f))[np.r_[1:len(f), 0]]
    expect_failure("tool cv_fold shifted", rows, a)
    if escaped:
        print("self-test FAILED: not caught:", ", ".join(escaped))
        return 1
    print("self-test ok")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
