"""read_gains / GainsFile: the `lqr` command's GAINS.h5 (README.md, "lqr: WA-LQR gains") by name.

    gains = wamsep.read_gains("gains.h5")
    gains.K[t, tau, l]          # [d_u, d_z]: delta u_l = K alpha_l v_l, from stage l, added at stage l + 1
    gains.layers, gains.timesteps, gains.r, gains.vz, gains.beta_target, gains.basis_path

The file is read whole (it is small) and closed. What the runtime needs is required (K, vz,
beta_target, layers, timesteps, r); the rest is read when present.
"""
from dataclasses import dataclass, field

import h5py
import numpy as np

from .bases import _text


@dataclass
class GainsFile:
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
    basis_path: list = None     # [T][L + 1] the basis file's group of each stage
    basis_file: str = ""
    attributes: dict = field(default_factory=dict)

    @property
    def chunks(self):
        return self.K.shape[1]

    @property
    def dz(self):
        return self.K.shape[4]


def read_gains(path):
    """The gains of a `wam-separability lqr -o GAINS.h5` output (GainsFile); a ValueError naming the
    file and object when it is not one, or incomplete, or its shapes disagree."""
    path = str(path)
    with h5py.File(path, "r") as f:
        attributes = {name: _text(value) for name, value in f.attrs.items()}
        if attributes.get("format") != "wam-separability gains":
            raise ValueError(f"{path}: /: attribute format is {attributes.get('format')!r}, not 'wam-separability gains': "
                             "not an output of `wam-separability lqr`")
        if int(np.asarray(attributes.get("format_version", 0))) != 1:
            raise ValueError(f"{path}: /: attribute format_version is {attributes.get('format_version')!r}, not 1")
        complete = attributes.get("complete")
        if not (isinstance(complete, (bool, np.bool_)) and complete):
            raise ValueError(f"{path}: /: attribute complete is {complete!r}; the file is not a complete gains output")
        values = {}
        for name in ("layers", "timesteps", "r", "K", "vz", "beta_target"):
            if name not in f:
                raise ValueError(f"{path}: no dataset /{name}")
            values[name] = np.asarray(f[name][()])
        basis_path = [_text(p) for p in f["basis_path"][()]] if "basis_path" in f else None
    layers = values["layers"].astype(np.int64)
    timesteps = values["timesteps"].astype(np.float64)
    T, L1 = len(timesteps), len(layers)
    K = values["K"].astype(np.float64)
    if K.ndim != 5 or K.shape[0] != T or K.shape[2] != L1 - 1 or K.shape[1] != len(values["r"]):
        raise ValueError(f"{path}: /K is {list(K.shape)}; expected [T, H, L, d_u, d_z] = [{T}, {len(values['r'])}, {L1 - 1}, d_u, d_z]")
    dz = K.shape[4]
    if values["vz"].shape != (T, L1, dz):
        raise ValueError(f"{path}: /vz is {list(values['vz'].shape)}; expected [T, L + 1, d_z] = [{T}, {L1}, {dz}]")
    if values["beta_target"].shape != (T, L1):
        raise ValueError(f"{path}: /beta_target is {list(values['beta_target'].shape)}; expected [T, L + 1] = [{T}, {L1}]")
    if basis_path is not None:
        if len(basis_path) != T * L1:
            raise ValueError(f"{path}: /basis_path holds {len(basis_path)} paths; expected T x (L + 1) = {T * L1}")
        basis_path = [basis_path[t * L1:(t + 1) * L1] for t in range(T)]
    return GainsFile(path=path, model=str(attributes.get("model", "")), perturbation=str(attributes.get("perturbation", "")),
                     task=str(attributes.get("task", "")), setpoint=str(attributes.get("setpoint", "")),
                     control=str(attributes.get("control", "subspace")), layers=layers, timesteps=timesteps,
                     r=values["r"].astype(np.float64), K=K, vz=values["vz"].astype(np.float64),
                     beta_target=values["beta_target"].astype(np.float64), basis_path=basis_path,
                     basis_file=str(attributes.get("basis_file", "")), attributes=attributes)
