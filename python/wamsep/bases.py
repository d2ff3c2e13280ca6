"""read_bases / BasisFile: the `basis` command's OUT.h5 (README.md, "basis: rows, output and memory")
by name, instead of decoding /index by hand.

    bases = wamsep.read_bases("basis.h5")
    b = bases.get(perturbation="noise", task="task_0", layer=3, timestep=0.5)
    b.V, b.ez, b.vz, b.actadd, b.singular_values, b.rank, b.layers

Every basis group /bases/NNNN is read whole (V is D x k float32; the file is small) and the file is
closed. Only what a basis is made of is required (V and actadd); every other dataset and attribute
is read when present, so files with more (or fewer) of them read all the same.
"""
import os
from typing import Any, Callable, Dict, Iterator, List, Optional, Tuple, Union
from dataclasses import dataclass, field

import h5py
import numpy as np

from . import _formats
from .timesteps import find_timestep

F = _formats.basis  # the file's names (io/basis_format.hpp)


def _text(value: Any) -> Any:
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    if isinstance(value, (bytes, np.bytes_)):
        return bytes(value).decode("utf-8", errors="surrogateescape")
    return value if isinstance(value, str) else value


def _scalar(value: Any) -> Any:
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
    ez: Optional[np.ndarray] = None       # [k] V'a
    vz: Optional[np.ndarray] = None       # [k] ez / |ez|
    ez_norm: Optional[float] = None
    singular_values: Optional[np.ndarray] = None
    explained_variance_cumulative: Optional[np.ndarray] = None
    n_rows: Optional[int] = None
    rank: Optional[int] = None
    attributes: Dict[str, Any] = field(default_factory=dict)  # every attribute of the group, as read

    @property
    def k(self) -> int:
        """The rank k: V's column count."""
        return int(self.V.shape[1])

    @property
    def dim(self) -> int:
        """D: V's row count, the block output's width."""
        return int(self.V.shape[0])


def _finite(path: str, where: str, name: str, array: Any) -> np.ndarray:
    array = np.asarray(array)
    if array.dtype.kind not in "fiub":
        raise ValueError(f"{path}: {where}/{name}: holds {array.dtype} values; expected numbers")
    if not np.isfinite(array).all():
        raise ValueError(f"{path}: {where}/{name}: holds a value that is not finite; a basis must be finite")
    return array


def _read_bases(path: str, trace: Callable[[str], None]) -> Tuple[Dict[str, Any], List["Basis"]]:
    """The bases of a `basis` output (BasisFile's reading, without the child): (file attributes, the
    bases); trace(object) before each object it touches."""
    path = str(path)
    trace("/")
    with h5py.File(path, "r") as f:
        trace(f"/ attribute {F.complete}")
        complete = f.attrs.get(F.complete)
        # TRUE (the enum boolean h5py reads as numpy.bool_) since the outputs are typed; "yes" before.
        if complete is not None and not (isinstance(complete, (bool, np.bool_)) and complete) and _text(complete) != "yes":
            raise ValueError(f"{path}: /: attribute complete = {_text(complete)!r}; the file is not a complete basis output")
        trace(f"/{F.bases}")
        if F.bases not in f or not isinstance(f[F.bases], h5py.Group):
            raise ValueError(f"{path}: no group /bases: not an output of `wam-separability basis`")
        attributes: Dict[str, Any] = {}
        for name in f.attrs:
            trace(f"/ attribute {name}")
            attributes[name] = _text(f.attrs[name])
        trace(f"/{F.index}/{F.index_path}")
        if F.index in f and F.index_path in f[F.index]:
            raw = np.asarray(f[F.index][F.index_path][()])
            if raw.ndim != 1:
                raise ValueError(f"{path}: /index/path is {list(raw.shape)}; expected a list of group paths")
            paths = [_text(p) for p in raw]
            if not all(isinstance(p, str) for p in paths):
                raise ValueError(f"{path}: /index/path: expected strings")
        else:
            paths = [f"/{F.bases}/{name}" for name in sorted(f[F.bases])]
        return attributes, [_read_basis(path, f, p, trace) for p in paths]


def _read_basis(file_path: str, f: Any, path: str, trace: Callable[[str], None]) -> Basis:
    trace(path)
    if path not in f or not isinstance(f[path], h5py.Group):
        raise ValueError(f"{file_path}: /index lists {path}, which the file does not hold as a group")
    g = f[path]
    attributes: Dict[str, Any] = {}
    for name, value in g.attrs.items():
        trace(f"{path} attribute {name}")
        attributes[name] = _text(value)
    values: Dict[str, np.ndarray] = {}
    for name in (F.V, F.actadd, F.ez, F.vz, F.ez_norm, F.singular_values, F.explained_variance_cumulative, F.n_rows, F.rank,
                 F.layers):
        trace(f"{path}/{name}")
        dataset = g.get(name)
        if dataset is None:
            if name in (F.V, F.actadd):
                raise ValueError(f"{file_path}: {path}: no dataset {name}")
            continue
        if not isinstance(dataset, h5py.Dataset):
            raise ValueError(f"{file_path}: {path}/{name}: is not a dataset")
        values[name] = _finite(file_path, path, name, dataset[()])
    V, actadd = values.pop(F.V), values.pop(F.actadd)
    if V.ndim != 2 or V.shape[0] < 1:
        raise ValueError(f"{file_path}: {path}/V is {list(V.shape)}; expected [D, k]")
    D, k = V.shape
    if actadd.shape != (D,):
        raise ValueError(f"{file_path}: {path}/actadd is {list(actadd.shape)}; expected [D] = [{D}]")
    for name in (F.ez, F.vz, F.singular_values, F.explained_variance_cumulative):
        if name in values and values[name].shape != (k,):
            raise ValueError(f"{file_path}: {path}/{name} is {list(values[name].shape)}; expected [k] = [{k}]")
    for name in (F.ez_norm, F.n_rows, F.rank):
        if name in values and values[name].size != 1:
            raise ValueError(f"{file_path}: {path}/{name} is {list(values[name].shape)}; expected one number")
    if F.vz in values:  # ez / |ez|: a unit vector, or 0 where |ez| = 0
        norm = float(np.linalg.norm(values[F.vz].astype(np.float64)))
        if norm != 0 and abs(norm - 1) > 1e-3:
            raise ValueError(f"{file_path}: {path}/vz has norm {norm:g}; expected a unit vector (ez / |ez|) or 0")
    if F.ez_norm in values and not float(values[F.ez_norm].reshape(-1)[0]) >= 0:
        raise ValueError(f"{file_path}: {path}/ez_norm is {values[F.ez_norm].reshape(-1)[0]}; expected |ez| >= 0")
    layers = values.pop(F.layers, np.array([], np.int64))
    if layers.dtype.kind not in "iu" and layers.size:
        raise ValueError(f"{file_path}: {path}/layers holds {layers.dtype} values; expected block indices")
    layers = np.asarray(layers, dtype=np.int64).reshape(-1)
    optional = {name: _scalar(value) for name, value in values.items()}
    timestep = attributes.get(F.timestep, np.nan)
    try:
        timestep = float(timestep)
    except (TypeError, ValueError):
        raise ValueError(f"{file_path}: {path}: attribute timestep is {timestep!r}; expected a number") from None
    for name in (F.model, F.perturbation, F.task, F.layer_group):
        if name in attributes and not isinstance(attributes[name], str):
            raise ValueError(f"{file_path}: {path}: attribute {name} is {attributes[name]!r}; expected a string")
    layer_group = attributes.get(F.layer_group, ",".join(map(str, layers)))
    return Basis(path=path, model=str(attributes.get(F.model, "")), perturbation=str(attributes.get(F.perturbation, "")),
                 task=str(attributes.get(F.task, "")), layer_group=str(layer_group), layers=layers,
                 timestep=timestep, V=V, actadd=actadd, attributes=attributes, **optional)


class BasisFile:
    """The bases of one `basis` output file, in the file's order. The file is first read in a child
    process (see read_bases); trusted=True skips it."""

    def __init__(self, path: Union[str, "os.PathLike[str]"], *, trusted: bool = False, timeout: float = 5.0) -> None:
        from ._contained import read_file

        self.path = str(path)
        self.attributes, self.bases = read_file("basis", _read_bases, self.path, trusted=trusted, timeout=timeout)

    def __len__(self) -> int:
        return len(self.bases)

    def __iter__(self) -> Iterator[Basis]:
        return iter(self.bases)

    def select(self, *, model: Optional[str] = None, perturbation: Optional[str] = None, task: Optional[str] = None,
               layer: Optional[int] = None, timestep: Optional[float] = None) -> List[Basis]:
        """The bases that match every criterion given: layer is a real block index (a basis of a
        layer group matches each of its layers), timestep a value (matched within 1e-6)."""
        found: List[Basis] = []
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

    def get(self, **criteria: Any) -> Basis:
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


def read_bases(path: Union[str, "os.PathLike[str]"], *, trusted: bool = False, timeout: float = 5.0) -> BasisFile:
    """The bases of a `wam-separability basis` output file (BasisFile); a ValueError naming the file
    and object when it is not one, incomplete, its shapes disagree, a value is not finite or HDF5
    cannot read it. The file is first read in a child process (wamsep._contained: a damaged file
    that crashes or hangs HDF5 is a ValueError, `timeout` seconds without progress a hang);
    trusted=True skips the child, for files you made.

    Args:
        path: the `basis` command's output.
        trusted: read it in this process only (no child).
        timeout: seconds without progress after which the child's read is a hang.

    Returns:
        The BasisFile: its bases in the file's order, found by get(...) / select(...).

    Raises:
        ValueError: not a complete basis output, or damaged (named by file and object).
        FileNotFoundError: no such file.

    Example:
        >>> import wamsep
        >>> bases = wamsep.read_bases("noise_basis.h5")  # `wam-separability basis noise.h5 -k 4 -o noise_basis.h5`
        >>> b = bases.get(perturbation="noise", task="task_0", layer=3, timestep=999)
        >>> b.V.shape, b.actadd.shape, b.k
        ((32, 4), (32,), 4)
    """
    return BasisFile(path, trusted=trusted, timeout=timeout)
