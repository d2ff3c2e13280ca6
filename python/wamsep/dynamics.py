"""Latent dynamics of a model's blocks for WA-LQR (docs/dynamics-format.md, paper Sec. 4.2, Fig. 6a).

Stage l is the output of block layers[l]; the activation there is a token tensor [B, S, D], the
basis sees its mean over the steered tokens (what capture pools and what steering moves: adding a
vector to each selected token moves that mean by exactly the vector). So the latent map from stage l
to stage l + 1 is

    A~_l = V_{l+1}' pool( J_l spread(V_l) ),   J_l the Jacobian of the blocks between the stages,

one Jacobian-vector product per column of V_l (d_z per (l, t)), never a D x D matrix. The products
are exact per sample (the samples of a batch do not interact), so one JVP gives every sample's column.

  latent_jacobians(stage_map, states, V, tokens)   per-sample A~ [B, L, k, k] and z = V' pool(x) [B, L+1, k]
  linearity(stage_map, states, V, tokens, A, ...)  Fig. 6a: cosine and magnitude ratio of the true
                                                   latent response to random eps against A~ eps
  write_dynamics(path, ...)                        the dynamics file, atomically (optionally with the
                                                   per-input maps /A_inputs that `overlap` compares)
"""
import os
import tempfile

import numpy as np


def _torch():
    import torch

    return torch


def _spread(x, vector, tokens):
    """A tangent of x's shape that adds `vector` [D] (or [B, D]) to each selected token."""
    tangent = _torch().zeros_like(x)
    tangent[:, tokens, :] = vector.reshape(-1, 1, x.shape[-1]).to(x.dtype) if vector.dim() > 1 else vector.to(x.dtype)
    return tangent


def _pool(x, tokens):
    return x[:, tokens, :].mean(dim=1)


def latent_jacobians(stage_map, states, V, tokens):
    """stage_map(l, x): the blocks from stage l to stage l + 1 applied to x [B, S, D] (l = 0 .. L - 1).
    states: the L + 1 nominal stage outputs [B, S, D]; V: the L + 1 bases [D, k] (numpy or torch).
    Returns (A [B, L, k, k] float64 per sample, z [B, L + 1, k] float64: the nominal latent states)."""
    torch = _torch()
    L = len(states) - 1
    bases = [torch.as_tensor(np.asarray(v), dtype=states[0].dtype) for v in V]
    k = bases[0].shape[1]
    B = states[0].shape[0]
    A = np.zeros((B, L, k, k))
    z = np.stack([(_pool(s, tokens).double() @ b.double()).detach().numpy() for s, b in zip(states, bases)], axis=1)
    for l in range(L):
        x = states[l].detach()
        for i in range(k):
            tangent = _spread(x, bases[l][:, i], tokens)
            _, out = torch.autograd.functional.jvp(lambda h: stage_map(l, h), (x,), (tangent,))
            A[:, l, :, i] = (_pool(out, tokens).double() @ bases[l + 1].double()).detach().numpy()
    return A, z


def linearity(stage_map, states, V, tokens, A, *, scale=0.1, probes=4, seed=0):
    """Fig. 6a's check per block: for `probes` random eps per sample with |eps| = scale |pool(x_l)|,
    the true latent response d = V_{l+1}'(pool(phi(x + spread(V_l eps))) - pool(phi(x))) against the
    linear prediction A~ eps (A: latent_jacobians' per-sample maps). Returns (cosine [L], ratio [L]):
    the means over samples and probes of cos(d, A~ eps) and |d| / |A~ eps|."""
    torch = _torch()
    L = len(states) - 1
    bases = [torch.as_tensor(np.asarray(v), dtype=states[0].dtype) for v in V]
    rng = np.random.default_rng(seed)
    cosine, ratio = np.zeros(L), np.zeros(L)
    with torch.no_grad():
        for l in range(L):
            x = states[l]
            base = _pool(stage_map(l, x), tokens).double() @ bases[l + 1].double()
            norms = _pool(x, tokens).double().norm(dim=1).numpy()
            cos_l, ratio_l = [], []
            for _ in range(probes):
                eps = rng.standard_normal((x.shape[0], bases[l].shape[1]))
                eps *= (scale * norms / np.linalg.norm(eps, axis=1))[:, None]
                shift = torch.as_tensor(eps, dtype=torch.float64) @ bases[l].double().T
                moved = _pool(stage_map(l, x + _spread(x, shift, tokens)), tokens).double() @ bases[l + 1].double()
                d = (moved - base).numpy()
                predicted = np.einsum("bij,bj->bi", A[:, l], eps)
                cos_l.append(np.sum(d * predicted, axis=1) / (np.linalg.norm(d, axis=1) * np.linalg.norm(predicted, axis=1)))
                ratio_l.append(np.linalg.norm(d, axis=1) / np.linalg.norm(predicted, axis=1))
            cosine[l], ratio[l] = np.mean(cos_l), np.mean(ratio_l)
    return cosine, ratio


def write_dynamics(path, *, layers, timesteps, A, z_nominal=None, B=None, model="", perturbation="", task="",
                   source="jvp", inputs=None, linearity=None, A_inputs=None):
    """The dynamics file (docs/dynamics-format.md): A [T, L, k, k], z_nominal [T, L + 1, k], B
    [T, L, k, d_u] optional; linearity: optional (cosine [T, L], ratio [T, L], scale) stored under
    /linearity; A_inputs: optional per-input maps [N, T, L, k, k] (latent_jacobians' per-sample A,
    stacked over timesteps: `wam-separability overlap` compares them, Fig. 6b). Written to a
    temporary in the same folder and renamed: a file under `path` is complete."""
    import h5py

    A = np.asarray(A, dtype=np.float64)
    T, L = len(timesteps), len(layers) - 1
    if A.shape[:2] != (T, L) or A.shape[2] != A.shape[3]:
        raise ValueError(f"A: expected [T, L, k, k] = [{T}, {L}, k, k], got {list(A.shape)}")
    if A_inputs is not None:
        A_inputs = np.asarray(A_inputs, dtype=np.float64)
        if A_inputs.ndim != 5 or A_inputs.shape[1:] != A.shape:
            raise ValueError(f"A_inputs: expected [N, T, L, k, k] = [N, {T}, {L}, {A.shape[2]}, {A.shape[2]}], got {list(A_inputs.shape)}")
    folder = os.path.dirname(os.path.abspath(path))
    handle, temporary = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.partial-", dir=folder)
    os.close(handle)
    try:
        with h5py.File(temporary, "w") as f:
            f.attrs["format"] = "wam-separability dynamics"
            f.attrs["format_version"] = 1
            for name, value in (("model", model), ("perturbation", perturbation), ("task", task), ("source", source)):
                f.attrs[name] = value
            if inputs is not None:
                f.attrs["inputs"] = int(inputs)
            f["layers"] = np.asarray(layers, dtype=np.int64)
            f["timesteps"] = np.asarray(timesteps, dtype=np.float64)
            f["A"] = A
            if z_nominal is not None:
                f["z_nominal"] = np.asarray(z_nominal, dtype=np.float64)
            if B is not None:
                f["B"] = np.asarray(B, dtype=np.float64)
            if A_inputs is not None:
                f["A_inputs"] = A_inputs
                f["A_inputs"].attrs["description"] = "per-input maps A~[n, t, l] of the nominal inputs (their mean is /A)"
            if linearity is not None:
                cosine, ratio, scale = linearity
                f["linearity/cosine"] = np.asarray(cosine, dtype=np.float64)
                f["linearity/magnitude_ratio"] = np.asarray(ratio, dtype=np.float64)
                f["linearity"].attrs["scale"] = float(scale)
        os.replace(temporary, path)
    except BaseException:
        os.unlink(temporary)
        raise
