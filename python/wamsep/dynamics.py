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
from __future__ import annotations

import io
import itertools
import os
from typing import Any, Callable, Dict, Optional, Sequence, Tuple, Union

import numpy as np

from . import _formats
from .tokens import TokenSelection, TokenSpec

#: stage_map(l, x): the blocks from stage l to stage l + 1 applied to x [B, S, D].
StageMap = Callable[[int, Any], Any]

_temporary_numbers = itertools.count()


def _torch() -> Any:
    import torch

    return torch


def _selection(tokens: Any) -> TokenSelection:
    return tokens if isinstance(tokens, TokenSelection) else TokenSelection(tokens)


def _spread(x: Any, vector: Any, tokens: TokenSelection) -> Any:
    """A tangent of x's shape that adds `vector` [D] (or [B, D]) to each selected token (as steering does)."""
    return tokens.add(_torch().zeros_like(x), vector.to(x.dtype))


def _pool(x: Any, tokens: TokenSelection) -> Any:
    """The mean over the selected tokens [B, D] (as capture pools)."""
    return tokens.pool(x)


def _jvp(function: Callable[[Any], Any], x: Any, tangent: Any) -> Any:
    """The Jacobian-vector product J(x) tangent: forward mode (torch.func.jvp, torch 2.x) where it
    exists, with PyTorch's math attention kernel (its fused CPU kernels have no derivative of their
    backward, and some no forward-mode rule); torch 1.13: torch.autograd.functional.jvp (double backward)."""
    torch = _torch()
    func = getattr(torch, "func", None)
    if func is None or not hasattr(func, "jvp"):
        return torch.autograd.functional.jvp(function, (x,), (tangent,))[1]
    try:
        from torch.nn.attention import SDPBackend, sdpa_kernel
        kernel: Any = sdpa_kernel(SDPBackend.MATH)
    except ImportError:  # torch 2.0 - 2.2
        import contextlib

        kernel = contextlib.nullcontext()
    with kernel:
        return func.jvp(function, (x,), (tangent,))[1]


def latent_jacobians(stage_map: StageMap, states: Sequence[Any], V: Sequence[Any],
                     tokens: Union[TokenSelection, TokenSpec]) -> Tuple[np.ndarray, np.ndarray]:
    """Every sample's latent maps A~_l = V_{l+1}' pool(J_l spread(V_l)), by JVPs.

    Args:
        stage_map: stage_map(l, x), the blocks from stage l to stage l + 1 applied to x [B, S, D]
            (l = 0 .. L - 1); wamsep.Trajectory.stage_map makes one for any block sequence.
        states: the L + 1 nominal stage outputs [B, S, D].
        V: the L + 1 bases [D, k] (numpy or torch).
        tokens: the tokens pooled and spread: a TokenSelection or its spec (as Recorder's).

    Returns:
        (A [B, L, k, k] float64 per sample, z [B, L + 1, k] float64: the nominal latent states).

    Raises:
        ValueError: a token selection that does not fit the states (as Recorder's, which it is).

    Example:
        >>> import numpy as np
        >>> import wamsep
        >>> from wamsep.tinydit import TinyDiT, episodes
        >>> model = TinyDiT(seed=0)  # 6 blocks, D = 32, DDIM over 999, 749, 500, 250, 0
        >>> with wamsep.ForwardTimesteps(model, "t"), wamsep.Trajectory(model.blocks) as trajectory:
        ...     actions = model.sample(episodes(model, 0, 4, seed=3))  # the model's own loop
        >>> layers = [1, 2, 4]  # stages: the outputs of blocks 1, 2 and 4
        >>> V = [np.linalg.qr(np.random.default_rng(l).standard_normal((32, 3)))[0] for l in range(3)]
        >>> A, z = wamsep.latent_jacobians(trajectory.stage_map(0, layers), trajectory.states(0, layers), V,
        ...                                model.action_tokens)  # at the first step, t = 999
        >>> A.shape, z.shape
        ((4, 2, 3, 3), (4, 3, 3))
    """
    torch = _torch()
    tokens = _selection(tokens)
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
            out = _jvp(lambda h: stage_map(l, h), x, tangent)
            A[:, l, :, i] = (_pool(out, tokens).double() @ bases[l + 1].double()).detach().numpy()
    return A, z


def linearity(stage_map: StageMap, states: Sequence[Any], V: Sequence[Any], tokens: Union[TokenSelection, TokenSpec],
              A: np.ndarray, *, scale: float = 0.1, probes: int = 4, seed: int = 0) -> Tuple[np.ndarray, np.ndarray]:
    """Fig. 6a's check per block: for `probes` random eps per sample with |eps| = scale |pool(x_l)|,
    the true latent response d = V_{l+1}'(pool(phi(x + spread(V_l eps))) - pool(phi(x))) against the
    linear prediction A~ eps (A: latent_jacobians' per-sample maps). Returns (cosine [L], ratio [L]):
    the means over samples and probes of cos(d, A~ eps) and |d| / |A~ eps|. tokens: as latent_jacobians'."""
    torch = _torch()
    tokens = _selection(tokens)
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


def _checked(name: str, value: Any, dims: Optional[int] = None) -> np.ndarray:
    """value as float64, refused (ValueError naming it) when it holds a value that is not finite."""
    array = np.asarray(value, dtype=np.float64)
    if dims is not None and array.ndim != dims:
        raise ValueError(f"{name}: expected {dims} dimensions, got shape {list(array.shape)}")
    if not np.isfinite(array).all():
        where = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
        raise ValueError(f"{name}: the value at {list(where)} is {array[where]}; every value must be finite")
    return array


def _dataset(f: Any, name: str, data: Any) -> None:
    """A dataset with its values checksummed (fletcher32, one chunk: the files are small), as the dump
    writer stores its samples: a flipped bit in a value is a read error, not a different number."""
    data = np.ascontiguousarray(data)
    if data.size == 0 or data.nbytes >= 1 << 31:  # HDF5 chunks hold at most 4 GiB; no chunk for nothing
        f.create_dataset(name, data=data)
    else:
        f.create_dataset(name, data=data, chunks=data.shape, fletcher32=True)


def _write_new_file(path: Union[str, "os.PathLike[str]"], image: Any) -> None:
    """Writes bytes to a temporary in path's folder (created with the umask's mode, as open() does),
    fsyncs it and renames it to path: path is either its earlier file or the whole new one. A full
    disk or any other write error is an OSError, and the temporary is removed."""
    folder = os.path.dirname(os.path.abspath(path))
    for attempt in range(100):
        temporary = os.path.join(folder, f".{os.path.basename(path)}.partial-{os.getpid()}-{next(_temporary_numbers)}")
        try:
            fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
            break
        except FileExistsError:
            continue
    else:
        raise FileExistsError(f"{path}: no free temporary name in {folder}")
    try:
        try:
            view = memoryview(image)
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(temporary, path)
    except BaseException:
        try:
            os.unlink(temporary)
        except FileNotFoundError:
            pass
        raise
    from .dump_writer import _fsync  # h5py is loaded by then (write_dynamics built the image with it)

    try:
        _fsync(folder)
    except OSError:
        pass


def _checked_optional(A: np.ndarray, z_nominal: Any, B: Any, A_inputs: Any,
                      linearity: Any) -> Tuple[Optional[np.ndarray], Optional[np.ndarray], Optional[np.ndarray], Any]:
    """write_dynamics' optional arguments as float64 of the shapes A [T, L, k, k] fixes, finite
    (a ValueError naming the argument otherwise); linearity as (cosine, ratio, scale)."""
    T, L, k = A.shape[0], A.shape[1], A.shape[2]
    if z_nominal is not None:
        z_nominal = _checked("z_nominal", z_nominal)
        if z_nominal.shape != (T, L + 1, k):
            raise ValueError(f"z_nominal: expected [T, L + 1, k] = [{T}, {L + 1}, {k}], got {list(z_nominal.shape)}")
    if B is not None:
        B = _checked("B", B, 4)
        if B.shape[:3] != (T, L, k) or B.shape[3] < 1:
            raise ValueError(f"B: expected [T, L, k, d_u] = [{T}, {L}, {k}, d_u], got {list(B.shape)}")
    if A_inputs is not None:
        A_inputs = _checked("A_inputs", A_inputs)
        if A_inputs.ndim != 5 or A_inputs.shape[1:] != A.shape or A_inputs.shape[0] < 1:
            raise ValueError(f"A_inputs: expected [N, T, L, k, k] = [N, {T}, {L}, {k}, {k}], got {list(A_inputs.shape)}")
    if linearity is not None:
        cosine, ratio, scale = linearity
        cosine, ratio, scale = _checked("linearity cosine", cosine), _checked("linearity ratio", ratio), float(_checked("linearity scale", scale))
        for name, value in (("cosine", cosine), ("ratio", ratio)):
            if value.shape != (T, L):
                raise ValueError(f"linearity {name}: expected [T, L] = [{T}, {L}], got {list(value.shape)}")
        linearity = (cosine, ratio, scale)
    return z_nominal, B, A_inputs, linearity


def _dynamics_image(text: Dict[str, str], inputs: Optional[int], layers: np.ndarray, timesteps: np.ndarray, A: np.ndarray,
                    z_nominal: Optional[np.ndarray], B: Optional[np.ndarray], A_inputs: Optional[np.ndarray],
                    linearity: Any) -> io.BytesIO:
    """The dynamics file in memory (io.BytesIO), from write_dynamics' checked arguments; the names
    are the C++ headers' (wamsep._formats.dynamics)."""
    import h5py

    F = _formats.dynamics
    buffer = io.BytesIO()  # the file is built in memory: HDF5 never meets the disk (nor a full one)
    with h5py.File(buffer, "w", libver=("v110", "v110")) as f:
        f.attrs[F.format] = np.bytes_(F.kind.encode("utf-8"))
        f.attrs[F.format_version] = np.int64(F.version)
        for name, value in text.items():
            f.attrs[name] = np.bytes_(value.encode("utf-8"))
        if inputs is not None:
            f.attrs[F.inputs] = np.int64(int(inputs))
        _dataset(f, F.layers, layers.astype(np.int64))
        _dataset(f, F.timesteps, timesteps)
        _dataset(f, F.A, A)
        if z_nominal is not None:
            _dataset(f, F.z_nominal, z_nominal)
        if B is not None:
            _dataset(f, F.B, B)
        if A_inputs is not None:
            _dataset(f, F.A_inputs, A_inputs)
            f[F.A_inputs].attrs[F.description] = np.bytes_(b"per-input maps A~[n, t, l] of the nominal inputs (their mean is /A)")
        if linearity is not None:
            cosine, ratio, scale = linearity
            g = f.create_group(F.linearity)
            _dataset(g, F.linearity_cosine, cosine)
            _dataset(g, F.linearity_ratio, ratio)
            g.attrs[F.linearity_scale] = np.float64(scale)
        f.attrs[F.complete] = np.bool_(True)  # last, as the C++ writers do
    return buffer


def write_dynamics(path: Union[str, "os.PathLike[str]"], *, layers: Any, timesteps: Any, A: Any, z_nominal: Any = None, B: Any = None,
                   model: str = "", perturbation: str = "", task: str = "", source: str = "jvp", inputs: Optional[int] = None,
                   linearity: Optional[Tuple[Any, Any, float]] = None, A_inputs: Any = None) -> None:
    """The dynamics file (docs/dynamics-format.md; the names: wamsep._formats.dynamics): A [T, L, k, k], z_nominal [T, L + 1, k], B
    [T, L, k, d_u] optional; linearity: optional (cosine [T, L], ratio [T, L], scale) stored under
    /linearity; A_inputs: optional per-input maps [N, T, L, k, k] (latent_jacobians' per-sample A,
    stacked over timesteps: `wam-separability overlap` compares them, Fig. 6b). Every value must be
    finite (a ValueError naming the argument otherwise).

    The file is in the HDF5 1.10 format (checksummed metadata), with fixed-length string
    attributes, a fletcher32 checksum on every dataset and the root attribute complete = TRUE; it
    is built in memory, then written to a temporary in the same folder (with the umask's mode) and
    renamed: a file under `path` is complete, and a full disk is an OSError that leaves the
    earlier file as it was."""
    A = _checked("A", A, 4)
    layers = np.asarray(layers)
    timesteps = _checked("timesteps", timesteps, 1)
    if layers.ndim != 1 or layers.size < 2 or not np.issubdtype(layers.dtype, np.integer) or (layers < 0).any():
        raise ValueError(f"layers: expected L + 1 >= 2 block indices (integers >= 0), got {layers.tolist()}")
    if np.unique(layers).size != layers.size or np.unique(timesteps).size != timesteps.size:
        raise ValueError("layers / timesteps: a value appears twice")
    T, L = len(timesteps), len(layers) - 1
    if A.shape[:2] != (T, L) or A.shape[2] != A.shape[3] or A.shape[2] < 1:
        raise ValueError(f"A: expected [T, L, k, k] = [{T}, {L}, k, k], got {list(A.shape)}")
    z_nominal, B, A_inputs, linearity = _checked_optional(A, z_nominal, B, A_inputs, linearity)
    text = {name: str(value) for name, value in ((_formats.dynamics.model, model), (_formats.dynamics.perturbation, perturbation),
                                                 (_formats.dynamics.task, task), (_formats.dynamics.source, source))}
    buffer = _dynamics_image(text, inputs, layers, timesteps, A, z_nominal, B, A_inputs, linearity)
    _write_new_file(path, buffer.getbuffer())
