"""read_gains / GainsFile: the `lqr` command's GAINS.h5 (README.md, "lqr: WA-LQR gains") by name.

    gains = wamsep.read_gains("gains.h5")
    gains.K[t, tau, l]          # [d_u, d_z]: delta u_l = K alpha_l v_l, from stage l, added at stage l + 1
    gains.layers, gains.timesteps, gains.r, gains.vz, gains.beta_target, gains.basis_path

The file is read whole (it is small) and closed. What the runtime needs is required (K, vz,
beta_target, layers, timesteps, r); the rest is read when present.
"""
import os
from typing import Any, Callable, Dict, List, Optional, Tuple, Union
from dataclasses import dataclass, field

import h5py
import numpy as np

from . import _formats
from .bases import _text

F = _formats.gains  # the file's names (io/gains_format.hpp)


@dataclass
class GainsFile:
    """The gains of one `lqr` output (read_gains): per timestep, action chunk and stage, K and the setpoints."""

    path: str
    model: str
    perturbation: str
    task: str
    setpoint: str               # "absolute" or "nominal" (lqr --setpoint)
    control: str                # "subspace" (B~ = I: u = V delta u) or "dynamics"
    layers: np.ndarray          # [L + 1] the stages' block indices
    timesteps: np.ndarray       # [T]
    r: np.ndarray               # [H] the control penalty of each action chunk
    K: np.ndarray               # [T, H, L, d_u, d_z]
    vz: np.ndarray              # [T, L + 1, d_z]
    beta_target: np.ndarray     # [T, L + 1] the setpoint beta* of v' z
    basis_path: Optional[List[List[str]]] = None     # [T][L + 1] the basis file's group of each stage
    basis_file: str = ""
    attributes: Dict[str, Any] = field(default_factory=dict)

    @property
    def chunks(self) -> int:
        """H: the action chunks the file holds gains for (lqr --chunks)."""
        return int(self.K.shape[1])

    @property
    def dz(self) -> int:
        """d_z: the subspace dimension of the gains' state."""
        return int(self.K.shape[4])


def _finite(path: str, name: str, array: np.ndarray) -> np.ndarray:
    if not np.isfinite(array).all():
        where = [int(i) for i in np.argwhere(~np.isfinite(array))[0]]
        raise ValueError(f"{path}: /{name}: the value at {where} is {array[tuple(where)]}; the gains must be finite "
                         "(a file `lqr` wrote from bad input?)")
    return array


def _numbers(path: str, name: str, value: Any) -> np.ndarray:
    value = np.asarray(value)
    if value.dtype.kind not in "fiub":
        raise ValueError(f"{path}: /{name}: holds {value.dtype} values; expected numbers")
    return value


def read_gains(path: Union[str, "os.PathLike[str]"], *, trusted: bool = False, timeout: float = 5.0) -> GainsFile:
    """The gains of a `wam-separability lqr -o GAINS.h5` output (GainsFile); a ValueError naming the
    file and object when it is not one, or incomplete, or its shapes disagree, or a value is not
    finite, or HDF5 cannot read it. The file is first read in a child process (wamsep._contained:
    a damaged file that crashes or hangs HDF5 is a ValueError, `timeout` seconds without progress a
    hang); trusted=True skips the child, for files you made."""
    from ._contained import read_file

    return read_file("gains", _read_gains, path, trusted=trusted, timeout=timeout)


def _read_objects(path: str, trace: Callable[[str], None]) -> Tuple[Dict[str, Any], Dict[str, np.ndarray], Optional[List[Any]]]:
    """The gains file's root attributes, its required datasets' values and its basis paths (or
    None), with the checks of the attributes and the value types."""
    trace("/")
    with h5py.File(path, "r") as f:
        attributes: Dict[str, Any] = {}
        for name in f.attrs:
            trace(f"/ attribute {name}")
            attributes[name] = _text(f.attrs[name])
        if attributes.get(F.format) != F.kind:
            raise ValueError(f"{path}: /: attribute {F.format} is {attributes.get(F.format)!r}, not {F.kind!r}: "
                             "not an output of `wam-separability lqr`")
        version = attributes.get(F.format_version, 0)
        if not (np.ndim(version) == 0 and np.asarray(version).dtype.kind in "iu" and int(version) == F.version):
            raise ValueError(f"{path}: /: attribute {F.format_version} is {attributes.get(F.format_version)!r}, not {F.version}")
        complete = attributes.get(F.complete)
        if not (isinstance(complete, (bool, np.bool_)) and complete):
            raise ValueError(f"{path}: /: attribute complete is {complete!r}; the file is not a complete gains output")
        for name in (F.model, F.perturbation, F.task, F.setpoint, F.control, F.basis_file):
            if name in attributes and not isinstance(attributes[name], str):
                raise ValueError(f"{path}: /: attribute {name} is {attributes[name]!r}; expected a string")
        values: Dict[str, np.ndarray] = {}
        for name in (F.layers, F.timesteps, F.r, F.K, F.vz, F.beta_target):
            trace(f"/{name}")
            if name not in f or not isinstance(f[name], h5py.Dataset):
                raise ValueError(f"{path}: no dataset /{name}")
            values[name] = _numbers(path, name, f[name][()])
        basis_path: Optional[List[Any]] = None
        if F.basis_path in f:
            trace(f"/{F.basis_path}")
            raw = np.asarray(f[F.basis_path][()])
            if raw.ndim != 1 or raw.dtype.kind not in "SUO":
                raise ValueError(f"{path}: /basis_path is {raw.dtype} {list(raw.shape)}; expected a list of group paths")
            basis_path = [_text(p) for p in raw]
            if not all(isinstance(p, str) for p in basis_path):
                raise ValueError(f"{path}: /basis_path: expected strings")
    return attributes, values, basis_path


def _read_gains(path: str, trace: Callable[[str], None]) -> GainsFile:
    """read_gains without the child: trace(object) before each object it touches."""
    path = str(path)
    attributes, values, basis_path = _read_objects(path, trace)
    layers, timesteps = values[F.layers], values[F.timesteps]
    if layers.ndim != 1 or layers.size < 2 or layers.dtype.kind not in "iu" or (layers < 0).any():
        raise ValueError(f"{path}: /layers is {layers.dtype} {list(layers.shape)}; expected L + 1 >= 2 block indices")
    if timesteps.ndim != 1 or timesteps.size < 1:
        raise ValueError(f"{path}: /timesteps is {list(timesteps.shape)}; expected T >= 1 timesteps")
    layers = layers.astype(np.int64)
    timesteps = _finite(path, F.timesteps, timesteps.astype(np.float64))
    if np.unique(layers).size != layers.size or np.unique(timesteps).size != timesteps.size:
        raise ValueError(f"{path}: /layers or /timesteps: a value appears twice")
    T, L1 = len(timesteps), len(layers)
    r = _finite(path, F.r, values[F.r].astype(np.float64))
    if r.ndim != 1 or r.size < 1 or not (r > 0).all():
        raise ValueError(f"{path}: /r is {r.tolist() if r.size < 9 else list(r.shape)}; expected H >= 1 penalties > 0")
    K = values[F.K].astype(np.float64)
    if K.ndim != 5 or K.shape[0] != T or K.shape[2] != L1 - 1 or K.shape[1] != len(r) or K.shape[3] < 1 or K.shape[4] < 1:
        raise ValueError(f"{path}: /K is {list(K.shape)}; expected [T, H, L, d_u, d_z] = [{T}, {len(r)}, {L1 - 1}, d_u, d_z]")
    _finite(path, F.K, K)
    dz = K.shape[4]
    vz = values[F.vz].astype(np.float64)
    if vz.shape != (T, L1, dz):
        raise ValueError(f"{path}: /vz is {list(vz.shape)}; expected [T, L + 1, d_z] = [{T}, {L1}, {dz}]")
    _finite(path, F.vz, vz)
    beta_target = values[F.beta_target].astype(np.float64)
    if beta_target.shape != (T, L1):
        raise ValueError(f"{path}: /beta_target is {list(beta_target.shape)}; expected [T, L + 1] = [{T}, {L1}]")
    _finite(path, F.beta_target, beta_target)
    if basis_path is not None:
        if len(basis_path) != T * L1:
            raise ValueError(f"{path}: /basis_path holds {len(basis_path)} paths; expected T x (L + 1) = {T * L1}")
        by_step = [basis_path[t * L1:(t + 1) * L1] for t in range(T)]
    return GainsFile(path=path, model=str(attributes.get(F.model, "")), perturbation=str(attributes.get(F.perturbation, "")),
                     task=str(attributes.get(F.task, "")), setpoint=str(attributes.get(F.setpoint, "")),
                     control=str(attributes.get(F.control, "subspace")), layers=layers, timesteps=timesteps,
                     r=r, K=K, vz=vz, beta_target=beta_target,
                     basis_path=None if basis_path is None else by_step,
                     basis_file=str(attributes.get(F.basis_file, "")), attributes=attributes)
