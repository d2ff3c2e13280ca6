"""`wam-separability dynamics` and `overlap` end to end on dumps written here with h5py.

dynamics: a dump whose layer l + 1 is a planted linear map of layer l inside the bases' spans
(x_{l+1} = V_{l+1} M_l V_l' x_l + c_{l+1} + noise, noise s.d. NOISE per coordinate on every side
and layer) must give back A~ = V~_{l+1}' G_l V~_l in the coordinates of the `basis` output V~
(relative Frobenius error below the bounds printed), with R^2 near 1, for both --samples pairs
and centred; a quadratic layer (V_{l+1} ((M z)^2 - 1)) must be reported as a poor fit (R^2 and
leave-one-out R^2 low, a warning); the file goes through `lqr`; an underdetermined fit is
refused naming the dump and the stage, and accepted with --ridge; a task without its basis is
refused naming the basis file.
overlap: per-input maps that share their top-r right singular subspace overlap 1, random maps
about r/k; every value equals numpy's mean squared cosine of scipy's principal angles (1e-10),
in the latent coordinates and lifted by two tasks' bases; mismatched files are refused.

usage: dynamics_command_check.py CLI WORK_DIR
"""
import csv
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np
import scipy.linalg

cli, work = sys.argv[1], sys.argv[2]
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
D, K, LAYERS, T, NOISE = 16, 4, 4, 2, 0.01


def run(*args, expect=0):
    result = subprocess.run([cli, *map(str, args)], capture_output=True, text=True, timeout=120)
    assert result.returncode == expect, (args, result.returncode, result.stdout, result.stderr)
    return result


def path(name):
    return os.path.join(work, name)


def orthonormal(rng, rows, cols):
    q, _ = np.linalg.qr(rng.standard_normal((rows, cols)))
    return q


def write_dump(name, layer_map, *, tasks=1, n=300, seed=0, offset=1.0):
    """pos / neg [n, L, T, D] per task: x_l = s_l + c_l, s_0 = V_0 a (pos), minus V_0 b (neg); s_{l+1} =
    layer_map(s_l) + noise. Returns the planted (V, maps) per (task, t)."""
    rng = np.random.default_rng(seed)
    planted = {}
    with h5py.File(path(name), "w") as f:
        f.attrs["format_version"] = 1
        f.attrs["model"] = "planted"
        f.attrs["module"] = "action"
        f["layers"] = np.arange(LAYERS)
        f["timesteps"] = np.array([0.75, 0.25])[:T]
        for task in range(tasks):
            pos, neg = np.zeros((n, LAYERS, T, D)), np.zeros((n, LAYERS, T, D))
            for t in range(T):
                V = [orthonormal(rng, D, K) for _ in range(LAYERS)]
                M = [orthonormal(rng, K, K) * rng.uniform(0.7, 1.3, K) for _ in range(LAYERS - 1)]
                planted[(task, t)] = (V, M)
                c = rng.standard_normal((LAYERS, D))
                a, b = rng.standard_normal((n, K)), rng.standard_normal((n, K)) + offset
                s_pos, s_neg = a @ V[0].T, (a - b) @ V[0].T  # the states less the constant c_l each stage adds
                for l in range(LAYERS):
                    if l > 0:
                        s_pos = layer_map(V, M, l - 1, s_pos) + NOISE * rng.standard_normal((n, D))
                        s_neg = layer_map(V, M, l - 1, s_neg) + NOISE * rng.standard_normal((n, D))
                    pos[:, l, t], neg[:, l, t] = s_pos + c[l], s_neg + c[l]
            g = f.create_group(f"perturbations/camera/task_{task}")
            g["pos"], g["neg"] = pos.astype(np.float32), neg.astype(np.float32)
    return planted


def linear(V, M, l, x):
    return x @ V[l] @ M[l].T @ V[l + 1].T


def quadratic(V, M, l, x):
    return ((x @ V[l] @ M[l].T) ** 2 - 1.0) @ V[l + 1].T


def basis_V(basis_file, task="task_0"):
    """V~[(layer, timestep)] of the basis output."""
    with h5py.File(basis_file, "r") as f:
        out = {}
        for p, tk, ts in zip(f["index/path"][()], f["index/task"][()], f["index/timestep"][()]):
            if tk.decode() == task:
                group = f[p.decode()]
                out[(int(group["layers"][0]), float(ts))] = group["V"][()].astype(np.float64)
        return out


def text(value):
    return value.decode() if isinstance(value, bytes) else value


# --- dynamics: a planted linear map is recovered --------------------------------------------
planted = write_dump("linear.h5", linear)
run("basis", path("linear.h5"), "-k", K, "-o", path("linear_basis.h5"))
V_file = basis_V(path("linear_basis.h5"))
bounds = {"pairs": 0.01, "centred": 0.01}
for samples, bound in bounds.items():
    out = path(f"linear_{samples}.h5")
    result = run("dynamics", path("linear.h5"), path("linear_basis.h5"), "--samples", samples, "-o", out)
    assert "LOO R^2" in result.stdout and "poorly" not in result.stderr, (result.stdout, result.stderr)
    with h5py.File(out, "r") as f:
        assert text(f.attrs["format"]) == "wam-separability dynamics" and f.attrs["format_version"] == 1
        assert text(f.attrs["source"]) == "least-squares" and text(f.attrs["samples_kind"]) == samples
        assert f.attrs["ridge"] == 0.0 and f.attrs["complete"] == True  # noqa: E712
        assert (f["layers"][()] == np.arange(LAYERS)).all()
        timesteps = f["timesteps"][()]
        A = f["A"][()]
        assert A.shape == (T, LAYERS - 1, K, K), A.shape
        r2, r2_loo = f["fit/r2"][()], f["fit/r2_loo"][()]
        for name in ("r2", "r2_loo", "residual", "rank", "samples"):
            assert "description" in f["fit"][name].attrs, name
        worst = 0.0
        for t, timestep in enumerate(timesteps):
            V, M = planted[(0, t)]
            for l in range(LAYERS - 1):
                G = V[l + 1] @ M[l] @ V[l].T
                truth = V_file[(l + 1, timestep)].T @ G @ V_file[(l, timestep)]
                worst = max(worst, np.linalg.norm(A[t, l] - truth) / np.linalg.norm(truth))
            pos = f["z_nominal"][t, 0]
        assert worst < bound, (samples, worst)
        assert r2.min() > 0.99 and r2_loo.min() > 0.99, (r2, r2_loo)
        print(f"dynamics --samples {samples}: planted linear map recovered, max relative Frobenius error {worst:.2e} "
              f"(noise s.d. {NOISE} per coordinate, 300 samples, d_z = {K}); R^2 >= {r2.min():.5f}, LOO R^2 >= {r2_loo.min():.5f}")
# z_nominal: V_l' times the clean samples' mean.
with h5py.File(path("linear.h5"), "r") as d, h5py.File(path("linear_pairs.h5"), "r") as f:
    clean = d["perturbations/camera/task_0/pos"][()].astype(np.float64).mean(0)  # [L, T, D]
    for t, timestep in enumerate(f["timesteps"][()]):
        for l in range(LAYERS):
            assert np.allclose(f["z_nominal"][t, l], V_file[(l, timestep)].T @ clean[l, t], rtol=1e-9, atol=1e-9)

# The file goes through lqr.
result = run("lqr", path("linear_basis.h5"), path("linear_pairs.h5"), "--setpoint", "nominal", "-o", path("linear_gains.h5"))
with h5py.File(path("linear_gains.h5"), "r") as f:
    assert f["K"].shape == (T, 1, LAYERS - 1, K, K) and text(f.attrs["dynamics_source"]) == "least-squares"

# --- a quadratic layer is a poor fit ---------------------------------------------------------
write_dump("quadratic.h5", quadratic, seed=1, offset=0.0)  # symmetric states: no linear part to find
run("basis", path("quadratic.h5"), "-k", K, "-o", path("quadratic_basis.h5"))
for samples in ("pairs", "centred"):
    result = run("dynamics", path("quadratic.h5"), path("quadratic_basis.h5"), "--samples", samples, "-o", path(f"quadratic_{samples}.h5"))
    assert "fit poorly (R^2 < 0.5" in result.stderr, result.stderr
    with h5py.File(path(f"quadratic_{samples}.h5"), "r") as f:
        r2, r2_loo, residual = f["fit/r2"][()], f["fit/r2_loo"][()], f["fit/residual"][()]
    # Stage 0 -> 1 is quadratic in a symmetric state: no linear part at all. The later maps are quadratics of
    # skewed states, which have one (R^2 up to ~0.8 in sample, far less left out: heavy tails).
    assert r2[:, 0].max() < 0.1 and r2_loo[:, 0].max() < 0.1 and residual[:, 0].min() > 0.9, (samples, r2, r2_loo, residual)
    assert (r2_loo < 0.7).all(), (samples, r2_loo)
    print(f"dynamics --samples {samples} on a quadratic layer: map 0->1 R^2 at most {r2[:, 0].max():.3f} "
          f"(LOO {r2_loo[:, 0].max():.3f}, relative residual >= {residual[:, 0].min():.3f}); later maps R^2 "
          f"{r2[:, 1:].min():.2f} to {r2[:, 1:].max():.2f}, LOO {r2_loo[:, 1:].min():.2f} to {r2_loo[:, 1:].max():.2f}: reported as a poor fit")

# --- underdetermined fits and missing bases ---------------------------------------------------
write_dump("few.h5", linear, n=3, seed=2)
run("basis", path("few.h5"), "-k", K, "-o", path("few_basis.h5"))
result = run("dynamics", path("few.h5"), path("few_basis.h5"), "-o", path("few_dynamics.h5"), expect=1)
assert result.stderr.count("\n") == 1 and path("few.h5") in result.stderr and "underdetermined" in result.stderr, result.stderr
assert "layers 0->1, timestep 0.75" in result.stderr and "a ridge > 0" in result.stderr, result.stderr
assert not os.path.exists(path("few_dynamics.h5"))
result = run("dynamics", path("few.h5"), path("few_basis.h5"), "--ridge", "0.1", "-o", path("few_dynamics.h5"))
assert "fewer than 2 per unknown" in result.stderr and "span fewer than d_z" in result.stderr, result.stderr
assert "(few)" in result.stdout, result.stdout

write_dump("two_tasks.h5", linear, tasks=2, seed=3)
run("basis", path("two_tasks.h5"), "-k", K, "-o", path("two_tasks_basis.h5"))
result = run("dynamics", path("two_tasks.h5"), path("two_tasks_basis.h5"), "-o", path("pooled.h5"), expect=1)
assert result.stderr.count("\n") == 1 and f"{path('two_tasks_basis.h5')}: /index: no basis for" in result.stderr, result.stderr
assert "task 'task_0+task_1'" in result.stderr, result.stderr
run("basis", path("two_tasks.h5"), "-k", K, "--pool-tasks", "-o", path("pooled_basis.h5"))
run("dynamics", path("two_tasks.h5"), path("pooled_basis.h5"), "-o", path("pooled.h5"))
result = run("dynamics", path("two_tasks.h5"), path("linear_pairs.h5"), "--tasks", "task_0", "-o", path("bad.h5"), expect=1)
assert result.stderr.count("\n") == 1 and "attribute 'command' is not 'basis'" in result.stderr, result.stderr
assert not os.path.exists(path("bad.h5"))

# --- overlap ------------------------------------------------------------------------------------
def numpy_overlap(a, b, r):
    wa = np.linalg.svd(a)[2][:r].T
    wb = np.linalg.svd(b)[2][:r].T
    return np.mean(np.cos(scipy.linalg.subspace_angles(wa, wb)) ** 2)


def write_dynamics(name, A_inputs, *, task="task_0", layers=LAYERS, timesteps=(0.75, 0.25), k=K):
    with h5py.File(path(name), "w") as f:
        f.attrs["format"] = "wam-separability dynamics"
        f.attrs["format_version"] = 1
        f.attrs["model"] = "planted"
        f.attrs["perturbation"] = "camera"
        f.attrs["task"] = task
        f.attrs["source"] = "test"
        f["layers"] = np.arange(layers)
        f["timesteps"] = np.array(timesteps)
        f["A"] = A_inputs.mean(0)
        f["A_inputs"] = A_inputs


rng = np.random.default_rng(11)
N, R, KO = 6, 2, 8
shared = np.zeros((N, T, LAYERS - 1, KO, KO))
W = orthonormal(rng, KO, KO)  # the shared input directions: the first R columns carry the large singular values
for n in range(N):
    for t in range(T):
        for l in range(LAYERS - 1):
            U = orthonormal(rng, KO, KO)
            rest = orthonormal(rng, KO - R, KO - R)
            Wn = np.concatenate([W[:, :R] @ orthonormal(rng, R, R), W[:, R:] @ rest], axis=1)
            shared[n, t, l] = U @ np.diag(np.r_[[10.0, 8.0], rng.uniform(0.1, 1.0, KO - R)]) @ Wn.T
random_maps = rng.standard_normal((N, T, LAYERS - 1, KO, KO))
write_dynamics("shared.h5", shared, k=KO)
write_dynamics("random.h5", random_maps, k=KO)
for name, maps in (("shared", shared), ("random", random_maps)):
    result = run("overlap", path(f"{name}.h5"), "--top", R, "-o", path(f"overlap_{name}"))
    assert f"chance r/n = {R / KO:.4f}" in result.stdout, result.stdout
    with h5py.File(path(f"overlap_{name}.h5"), "r") as f:
        overlap = f["overlap"][()]
        assert overlap.shape == (T, LAYERS - 1, N, N) and f.attrs["complete"] == True  # noqa: E712
        assert [text(a) for a in f["overlap"].attrs["axes"]] == ["timesteps", "maps", "sources", "sources"]
        assert text(f.attrs["sources"]) == "inputs" and f.attrs["top"] == R and f.attrs["chance"] == R / KO
        off = f["mean_off_diagonal"][()]
    for t in range(T):
        for l in range(LAYERS - 1):
            for a in range(N):
                for b in range(N):
                    want = 1.0 if a == b else numpy_overlap(maps[a, t, l], maps[b, t, l], R)
                    assert abs(overlap[t, l, a, b] - want) <= 1e-10, (name, t, l, a, b, overlap[t, l, a, b], want)
    with open(path(f"overlap_{name}.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == T * (LAYERS - 1) * N * N and list(rows[0])[-1] == "run_id", list(rows[0])
    assert {"timestep", "layer", "next_layer", "source_a", "source_b", "overlap", "chance"} <= set(rows[0])
    print(f"overlap ({name} maps, {N} inputs, r = {R}, d_z = {KO}): mean off-diagonal {off.mean():.4f} "
          f"(chance {R / KO:.3f}); equals numpy / scipy.linalg.subspace_angles within 1e-10")
    if name == "shared":
        assert off.min() > 1 - 1e-9, off
    else:
        assert abs(off.mean() - R / KO) < 0.15, off

# Two files, two tasks: refused without bases; with them compared in activation space.
planted_two = write_dump("two_tasks.h5", linear, tasks=2, seed=3)
maps = {task: rng.standard_normal((3, T, LAYERS - 1, K, K)) for task in ("task_0", "task_1")}
for task, m in maps.items():
    write_dynamics(f"{task}.h5", m, task=task)
result = run("overlap", path("task_0.h5"), path("task_1.h5"), "--top", 2, "-o", path("tasks"), expect=1)
assert result.stderr.count("\n") == 1 and f"{path('task_1.h5')}: / attribute 'task': is 'task_1'" in result.stderr, result.stderr
assert "--bases" in result.stderr and not os.path.exists(path("tasks.csv"))
result = run("overlap", path("task_0.h5"), path("task_1.h5"), "--top", 2, "--bases", path("two_tasks_basis.h5"), "-o", path("tasks"))
with h5py.File(path("tasks.h5"), "r") as f:
    overlap = f["overlap"][()]
    assert f.attrs["space_dim"] == D and [text(s) for s in f["sources"][()]] == ["task_0", "task_1"]
for t, timestep in enumerate((0.75, 0.25)):
    for l in range(LAYERS - 1):
        lifted = []
        for task in ("task_0", "task_1"):
            V = basis_V(path("two_tasks_basis.h5"), task)[(l, timestep)]
            lifted.append(V @ np.linalg.svd(maps[task].mean(0)[t, l])[2][:2].T)
        want = np.mean(np.cos(scipy.linalg.subspace_angles(lifted[0], lifted[1])) ** 2)
        assert abs(overlap[t, l, 0, 1] - want) <= 1e-6, (t, l, overlap[t, l, 0, 1], want)  # V is float32 in the basis file
print("overlap --bases: two tasks' maps compared in activation space equal numpy's lifted principal angles")
# Mismatched files and options.
write_dynamics("short.h5", maps["task_0"][:, :, :2], layers=LAYERS - 1)
result = run("overlap", path("task_0.h5"), path("short.h5"), "--top", 2, expect=1)
assert result.stderr.count("\n") == 1 and f"{path('short.h5')}: /layers: differs from" in result.stderr, result.stderr
result = run("overlap", path("task_0.h5"), "--sources", "inputs", "--top", K, "-o", path("trivial"))
assert "every overlap is 1 whatever the maps" in result.stderr, result.stderr
result = run("overlap", path("task_0.h5"), "--top", K + 1, expect=2)
assert result.stderr.count("\n") == 1 and "--top: 5 is more than d_z = 4" in result.stderr, result.stderr
with h5py.File(path("no_inputs.h5"), "w") as f:
    pass
write_dynamics("no_inputs.h5", maps["task_0"])
with h5py.File(path("no_inputs.h5"), "a") as f:
    del f["A_inputs"]
result = run("overlap", path("no_inputs.h5"), "--top", 2, expect=1)
assert result.stderr.count("\n") == 1 and f"{path('no_inputs.h5')}: /A_inputs: missing" in result.stderr, result.stderr
print("dynamics and overlap: all checks passed")
