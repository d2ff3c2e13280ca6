"""End-to-end check of `wam-separability lqr` against an independent numpy Riccati recursion.

A real basis output (synth -> basis, k = 4, four layers, two timesteps), a dynamics file written
here with h5py as docs/dynamics-format.md says (random A~, half of them unstable, and a nominal
latent trajectory), then `lqr` with every option away from its default: the gains file's K, r(tau),
beta*, v^z, costs, norms and spectral radii must equal numpy's (relative 1e-10); a bad dynamics
file is refused in one line naming /A, with no output file.

usage: lqr_command_check.py CLI WORK_DIR
"""
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

cli, work = sys.argv[1], sys.argv[2]
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)


def run(*args, expect=0):
    result = subprocess.run([cli, *args], capture_output=True, text=True, timeout=120)
    assert result.returncode == expect, (args, result.returncode, result.stdout, result.stderr)
    return result


dump, basis, dynamics, gains = (os.path.join(work, name) for name in ("dump.h5", "basis.h5", "dynamics.h5", "gains.h5"))
run("synth", "-o", dump, "--tasks", "1", "--layers", "4", "--timesteps", "2", "--pairs", "8", "--rows", "4", "--dim", "32", "--groups", "none")
run("basis", dump, "-k", "4", "-o", basis)

with h5py.File(basis, "r") as f:
    index = {name: f["index"][name][()] for name in ("perturbation", "task", "timestep", "path")}
    perturbation = index["perturbation"][0].decode()
    task = index["task"][0].decode()
    stage_basis = {}
    for path, timestep in zip(index["path"], index["timestep"]):
        group = f[path.decode()]
        for layer in group["layers"][()]:
            stage_basis[(int(layer), float(timestep))] = (group["vz"][()], float(group["ez_norm"][()]))
layers = sorted({layer for layer, _ in stage_basis})
timesteps = sorted({t for _, t in stage_basis}, reverse=True)
T, L, dz = len(timesteps), len(layers) - 1, 4
assert L == 3 and T == 2, (layers, timesteps)

rng = np.random.default_rng(7)
A = np.empty((T, L, dz, dz))
for t in range(T):
    for l in range(L):
        m = rng.standard_normal((dz, dz))
        A[t, l] = m * ((0.6 if (t + l) % 2 == 0 else 1.6) / np.abs(np.linalg.eigvals(m)).max())
z_nominal = rng.standard_normal((T, L + 1, dz))


def write_dynamics(path, a):
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "wam-separability dynamics"
        f.attrs["format_version"] = 1
        f.attrs["model"] = "synthetic"
        f.attrs["perturbation"] = perturbation
        f.attrs["task"] = task
        f.attrs["source"] = "test"
        f["layers"] = np.array(layers, dtype=np.int64)
        f["timesteps"] = np.array(timesteps)
        f["A"] = a
        f["z_nominal"] = z_nominal


write_dynamics(dynamics, A)
q, q_feature, q_terminal, r_init, r_final, tau_r, chunks, lam = 0.5, 2.0, 3.0, 0.1, 5.0, 1.5, 4, 0.7
out = run("lqr", basis, dynamics, "--q", str(q), "--q-feature", str(q_feature), "--q-terminal", str(q_terminal),
          "--r-init", str(r_init), "--r-final", str(r_final), "--tau-r", str(tau_r), "--chunks", str(chunks),
          "--lambda", str(lam), "--setpoint", "nominal", "-o", gains).stdout
assert "rho(A~ - B~K)" in out and "cost v'P_0 v" in out, out


def close(got, want, what):
    error = np.abs(np.asarray(got) - np.asarray(want)).max() / max(np.abs(want).max(), 1e-300)
    assert error <= 1e-10, (what, error)


with h5py.File(gains, "r") as f:
    text = lambda value: value.decode() if isinstance(value, bytes) else value  # fixed-length strings read as bytes
    assert f.attrs["complete"] == True and text(f.attrs["command"]) == "lqr" and text(f.attrs["setpoint"]) == "nominal"  # noqa: E712
    assert f.attrs["lambda"] == lam and f.attrs["chunks"] == chunks  # typed: numbers, not text
    K = f["K"][()]
    assert K.shape == (T, chunks, L, dz, dz), K.shape
    r = np.minimum(r_final, r_init * np.exp(np.arange(chunks) / tau_r))
    close(f["r"][()], r, "r")
    assert (f["layers"][()] == layers).all()
    for t, timestep in enumerate(timesteps):
        v = [stage_basis[(layer, timestep)][0] for layer in layers]
        ez = [stage_basis[(layer, timestep)][1] for layer in layers]
        close(f["vz"][t], np.array(v), "vz")
        close(f["beta_target"][t], [v[l] @ z_nominal[t, l] + lam * ez[l] for l in range(L + 1)], "beta_target")
        Q = [q * np.eye(dz) + q_feature * np.outer(v[l], v[l]) for l in range(L + 1)]
        Q[L] = q_terminal * Q[L]
        close(f["open_loop_spectral_radius"][t], [np.abs(np.linalg.eigvals(A[t, l])).max() for l in range(L)], "open rho")
        for tau in range(chunks):
            P = Q[L]
            gains_numpy = [None] * L
            for l in reversed(range(L)):
                a = A[t, l]
                k = np.linalg.solve(r[tau] * np.eye(dz) + P, P @ a)  # B~ = I
                P = Q[l] + a.T @ P @ (a - k)
                gains_numpy[l] = k
            for l in range(L):
                close(K[t, tau, l], gains_numpy[l], f"K t={t} tau={tau} l={l}")
                close(f["gain_norm"][t, tau, l], np.linalg.norm(gains_numpy[l], 2), "gain norm")
                close(f["spectral_radius"][t, tau, l], np.abs(np.linalg.eigvals(A[t, l] - gains_numpy[l])).max(), "rho")
            close(f["feature_cost"][t, tau], v[0] @ P @ v[0], "feature cost")
    # The penalty grows with tau: the gains shrink.
    norms = f["gain_norm"][()]
    assert (np.diff(norms, axis=1) <= 1e-12).all(), norms

# A dynamics file whose A is not T x L x d_z x d_z: one line naming the file and /A, exit 1, no output.
bad, bad_gains = os.path.join(work, "bad_dynamics.h5"), os.path.join(work, "bad_gains.h5")
write_dynamics(bad, A[:, :2])
result = run("lqr", basis, bad, "-o", bad_gains, expect=1)
assert result.stderr.count("\n") == 1 and f"{bad}: /A: is 2 x 2 x 4 x 4" in result.stderr, result.stderr
assert not os.path.exists(bad_gains)
# The nominal setpoint without z_nominal is refused the same way.
with h5py.File(bad, "w") as f:
    pass
write_dynamics(bad, A)
with h5py.File(bad, "a") as f:
    del f["z_nominal"]
result = run("lqr", basis, bad, "--setpoint", "nominal", "-o", bad_gains, expect=1)
assert "/z_nominal: missing" in result.stderr and result.stderr.count("\n") == 1, result.stderr
assert not os.path.exists(bad_gains)
# Files swapped (the dynamics file is no basis output), and a task the basis file does not hold.
result = run("lqr", dynamics, dynamics, "-o", bad_gains, expect=1)
assert result.stderr.count("\n") == 1 and f"{dynamics}: /: attribute 'command' is not 'basis'" in result.stderr, result.stderr
result = run("lqr", basis, dynamics, "--task", "task_9", "-o", bad_gains, expect=1)
assert result.stderr.count("\n") == 1 and "/index: no basis for perturbation" in result.stderr and "task 'task_9'" in result.stderr, result.stderr
assert not os.path.exists(bad_gains)
print(f"lqr: K of {T} timesteps x {chunks} chunks x {L} blocks equal numpy's Riccati recursion within 1e-10")
