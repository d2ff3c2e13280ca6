"""read_bases / BasisFile: the `basis` command's OUT.h5 (README.md, "basis: rows, output and memory")
by name, instead of decoding /index by hand.

    bases = wamsep.read_bases("basis.h5")
    b = bases.get(perturbation="noise", task="task_0", layer=3, timestep=0.5)
    b.V, b.ez, b.vz, b.actadd, b.singular_values, b.rank, b.layers

Every basis group /bases/NNNN is read whole (V is D x k float32; the file is small) and the file is
closed. Only what a basis is made of is required (V and actadd); every other dataset and attribute
is read when present, so files with more (or fewer) of them read all the same.
"""
from dataclasses import dataclass, field

import h5py
import numpy as np

from .timesteps import find_timestep


def _text(value):
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    if isinstance(value, (bytes, np.bytes_)):
        return bytes(value).decode("utf-8", errors="surrogateescape")
    return value if isinstance(value, str) else value


def _scalar(value):
    value = np.asarray(value)
    return value.item() if value.shape == () else value


@dataclass
class Basis:
    """One basis: a (model, perturbation, task or pooled tasks, layer group, timestep)."""

    path: str                   # /bases/NNNN
    model: str
    perturbation: str
    task: str                   # a task's name, or the pooled tasks' label
    layer_group: str            # the layer group's label ("3", "0-9")
    layers: np.ndarray          # the real block indices the basis covers
    timestep: float
    V: np.ndarray               # [D, k] float32, orthonormal columns
    actadd: np.ndarray          # [D] a = mean of x+ - x- (the ActAdd vector, paper Eq. 4)
    ez: np.ndarray = None       # [k] V'a
    vz: np.ndarray = None       # [k] ez / |ez|
    ez_norm: float = None
    singular_values: np.ndarray = None
    explained_variance_cumulative: np.ndarray = None
    n_rows: int = None
    rank: int = None
    attributes: dict = field(default_factory=dict)  # every attribute of the group, as read

    @property
    def k(self):
        return self.V.shape[1]

    @property
    def dim(self):
        return self.V.shape[0]


class BasisFile:
    """The bases of one `basis` output file, in the file's order."""

    def __init__(self, path):
        self.path = str(path)
        with h5py.File(self.path, "r") as f:
            complete = f.attrs.get("complete")
            # TRUE (the enum boolean h5py reads as numpy.bool_) since the outputs are typed; "yes" before.
            if complete is not None and not (isinstance(complete, (bool, np.bool_)) and complete) and _text(complete) != "yes":
                raise ValueError(f"{self.path}: /: attribute complete = {_text(complete)!r}; the file is not a complete basis output")
            if "bases" not in f or not isinstance(f["bases"], h5py.Group):
                raise ValueError(f"{self.path}: no group /bases: not an output of `wam-separability basis`")
            self.attributes = {name: _text(value) for name, value in f.attrs.items()}
            if "index" in f and "path" in f["index"]:
                paths = [_text(p) for p in f["index/path"][()]]
            else:
                paths = [f"/bases/{name}" for name in sorted(f["bases"])]
            self.bases = [self._read(f, p) for p in paths]

    def _read(self, f, path):
        if path not in f:
            raise ValueError(f"{self.path}: /index lists {path}, which the file does not hold")
        g = f[path]
        for name in ("V", "actadd"):
            if name not in g:
                raise ValueError(f"{self.path}: {path}: no dataset {name}")
        attributes = {name: _text(value) for name, value in g.attrs.items()}
        optional = {name: _scalar(g[name][()]) for name in ("ez", "vz", "ez_norm", "singular_values",
                                                            "explained_variance_cumulative", "n_rows", "rank")
                    if name in g}
        layers = np.asarray(g["layers"][()], dtype=np.int64).reshape(-1) if "layers" in g else np.array([], np.int64)
        layer_group = attributes.get("layer_group", ",".join(map(str, layers)))
        return Basis(path=path, model=str(attributes.get("model", "")), perturbation=str(attributes.get("perturbation", "")),
                     task=str(attributes.get("task", "")), layer_group=str(layer_group), layers=layers,
                     timestep=float(attributes.get("timestep", np.nan)), V=np.asarray(g["V"][()]),
                     actadd=np.asarray(g["actadd"][()]), attributes=attributes, **optional)

    def __len__(self):
        return len(self.bases)

    def __iter__(self):
        return iter(self.bases)

    def select(self, *, model=None, perturbation=None, task=None, layer=None, timestep=None):
        """The bases that match every criterion given: layer is a real block index (a basis of a
        layer group matches each of its layers), timestep a value (matched within 1e-6)."""
        found = []
        for b in self.bases:
            if model is not None and b.model != model:
                continue
            if perturbation is not None and b.perturbation != perturbation:
                continue
            if task is not None and b.task != task:
                continue
            if layer is not None and int(layer) not in b.layers.tolist():
                continue
            if timestep is not None and find_timestep([b.timestep], float(timestep)) is None:
                continue
            found.append(b)
        return found

    def get(self, **criteria):
        """The one basis that matches (see select); a KeyError naming what the file holds otherwise."""
        found = self.select(**criteria)
        if len(found) == 1:
            return found[0]
        what = ", ".join(f"{k}={v!r}" for k, v in criteria.items() if v is not None)
        if not found:
            held = sorted({(b.perturbation, b.task, b.layer_group, b.timestep) for b in self.bases})[:8]
            raise KeyError(f"{self.path}: no basis with {what}; it holds (perturbation, task, layers, timestep) "
                           f"{held}{' ...' if len(self.bases) > 8 else ''}")
        raise KeyError(f"{self.path}: {len(found)} bases match {what} ({', '.join(b.path for b in found)}); "
                       "name the model, task or layer too")


def read_bases(path):
    """The bases of a `wam-separability basis` output file (BasisFile)."""
    return BasisFile(path)
