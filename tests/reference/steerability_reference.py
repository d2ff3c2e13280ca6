"""Reference statistics for tests/test_steerability.cpp, with numpy and scipy.

usage: steerability_reference.py OUT_DIR
Writes outcome tables (case_<i>.txt: hinge gain per line) and their reference statistics
(case_<i>.ref: pearson spearman slope intercept loo_rmse pearson_p spearman_p), for generated data with ties.
"""
import os
import sys

import numpy as np
from scipy import stats

out = sys.argv[1]
os.makedirs(out, exist_ok=True)
rng = np.random.default_rng(3)
for case in range(20):
    n = int(rng.integers(3, 40))
    hinge = rng.uniform(0, 1, n)
    if case % 4 == 0:
        hinge = np.round(hinge, 1)  # ties
    gain = -0.4 * hinge + rng.normal(0, 0.1 + 0.05 * case, n)
    if case % 5 == 0:
        gain = np.round(gain, 1)
    r, r_p = stats.pearsonr(hinge, gain)
    rho, rho_p = stats.spearmanr(hinge, gain)
    fit = stats.linregress(hinge, gain)
    errors = []
    for i in range(n):
        keep = np.arange(n) != i
        line = stats.linregress(hinge[keep], gain[keep])
        errors.append(gain[i] - (line.intercept + line.slope * hinge[i]))
    loo = np.sqrt(np.mean(np.square(errors)))
    np.savetxt(os.path.join(out, f"case_{case}.txt"), np.column_stack([hinge, gain]), fmt="%.17g")
    with open(os.path.join(out, f"case_{case}.ref"), "w") as f:
        f.write(" ".join(repr(float(v)) for v in (r, rho, fit.slope, fit.intercept, loo, r_p, rho_p)) + "\n")
