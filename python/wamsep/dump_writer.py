"""DumpWriter: writes the activation-dump format (data/FORMAT.md) as samples come, N unknown up front.

The layout is FORMAT.md's: HDF5 1.10 file format (checksummed superblock, object headers and chunk
indexes), fixed-length string attributes, compact /layers and /timesteps (inside their checksummed
object headers), fletcher32 on every chunked dataset, no compression.

Chunking. A (perturbation, task, side) set whose samples all fit in its share of the buffer is
written at close in one piece with chunks (N, 1, 1, D): the layout of a dump written in one go, each
(layer, timestep) slab one chunk. A set that outgrows it is written as it comes, chunks of
`chunk_samples` samples (c, 1, 1, D) along a resizable sample axis: a slab read touches ceil(N / c)
chunks of c x D values each (`inspect` says so in one warning line, with the h5repack command that
makes it one chunk), which costs the sweep little (bench/capture_bench.py measures it). Unpooled
rows are written at each append with FORMAT.md's chunks (1, 1, 1, R, D).

Memory. Pending samples never take more than `buffer_bytes` (default 256 MiB), the block being
written included, whatever N is; chunk_samples = buffer_bytes / (4 x one sample's bytes). On top of
it: the batch being appended (converted to the file's dtype), and 1 byte per sample for success
flags and 16 bytes per pair, kept until close.

Validity. The file is written under a hidden temporary name in the destination folder
(`.NAME.partial-PID-N`) without the root attribute format_version, which every reader of the
format requires. close() writes the last samples, closes the file, fsyncs it, reopens it to add
format_version = 1, closes and fsyncs it again, then renames it to NAME (os.replace, atomic). So a
file under NAME is always complete. An exception or Ctrl-C (KeyboardInterrupt), in __init__ too,
removes the temporary; a signal that kills the process leaves it behind: killed before
format_version, a temporary the tool refuses ("missing integer attribute 'format_version'");
killed in close()'s last step, between format_version and the rename, the complete dump under the
hidden name. A capture does not resume inside a file: write one file per (perturbation, task), or
per batch of them (the tool takes several files of one model together), and skip the names that
exist, since only complete files ever get them.

Full disk. HDF5 1.10 does not survive a failed write (its metadata cache is left half-flushed and
the close crashes the process later), so the writer reserves room in the temporary
(posix_fallocate) before HDF5 writes: a full disk is an OSError raised before any write, the
capture is given up (the temporary removed, later appends a ValueError) and the process goes on.
A file given up is closed with its descriptor pointed at an anonymous memory file, so that its
close writes nothing to the disk.
"""
import errno
import itertools
import os
import re
from pathlib import Path
from types import TracebackType
from typing import Any, Dict, Iterable, List, Literal, NoReturn, Optional, Tuple, Type, Union, cast

import h5py
import numpy as np

FORMAT_VERSION = 1
DEFAULT_BUFFER_BYTES = 256 << 20
SIDES = ("pos", "neg")
_COMPACT_LIMIT = 60000  # bytes: HDF5's compact datasets hold at most 64 KiB in the object header
_temporary_numbers = itertools.count()
_RESERVE_BASE = 2 << 20          # bytes kept free ahead of HDF5 for its metadata and the close
_CHUNK_CACHE_BYTES = 1 << 20     # HDF5's default chunk cache per open dataset: dirty chunks written later
_RESERVE_STEP = 64 << 20         # at most this much reserved ahead of need


def _check_name(kind: str, name: Any) -> str:
    if not isinstance(name, str) or not name or name in (".", "..") or "/" in name or "\0" in name:
        raise ValueError(f"{kind}: expected a non-empty name without '/' or NUL, got {name!r}")
    return name


def _fixed_string(text: str) -> np.bytes_:
    return np.bytes_(text.encode("utf-8"))


def _create_compact(group: Any, name: str, data: Any) -> None:
    """A small dataset stored inside its (checksummed) object header, as `synth` writes them."""
    data = np.ascontiguousarray(data)
    if data.nbytes > _COMPACT_LIMIT:
        group.create_dataset(name, data=data, chunks=data.shape, fletcher32=True)
        return
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_layout(h5py.h5d.COMPACT)
    dcpl.set_obj_track_times(False)
    space = h5py.h5s.create_simple(data.shape)
    dataset = h5py.h5d.create(group.id, name.encode(), h5py.h5t.py_create(data.dtype, logical=True), space, dcpl=dcpl)
    dataset.write(h5py.h5s.ALL, h5py.h5s.ALL, data)
    dataset.close()


def _discard(file: Any) -> None:
    """Closes an h5py File that is given up, without letting HDF5 write to its disk again.

    After a failed write (a full disk: ENOSPC) HDF5 1.10's metadata cache is left half-flushed, and
    closing the file retries the writes, fails again and leaves freed objects behind: the process
    dies of SIGSEGV later, when Python releases the dataset ids still referenced (by the
    exception's traceback, at exit). So before the close the file's descriptor is pointed at an
    anonymous memory file (memfd; dup2 keeps HDF5's descriptor number): the close then writes what
    it wants there, succeeds and frees everything in order, and the temporary on disk is untouched
    (the caller removes it)."""
    try:
        if file.id.valid:
            descriptor = file.id.get_vfd_handle()
            if hasattr(os, "memfd_create") and isinstance(descriptor, int) and descriptor >= 0:
                sink = os.memfd_create("wamsep-discarded-hdf5")
                try:
                    os.dup2(sink, descriptor)
                finally:
                    os.close(sink)
    except Exception:  # no descriptor to redirect (another driver): close it as it is
        pass
    try:
        file.close()
    except Exception:
        pass


def _raise_write_error(path: Union[str, Path], error: BaseException) -> NoReturn:
    """Re-raises what interrupted a write; h5py's RuntimeError for a failed write or flush (a full
    disk: HDF5 says errno = 28) becomes the OSError every other write error is."""
    if isinstance(error, RuntimeError):
        match = re.search(r"errno = (\d+)", str(error))
        code = int(match.group(1)) if match else None
        raise OSError(code, f"{path}: writing the dump failed ({os.strerror(code) if code else ' '.join(str(error).split())[:200]})") from error
    raise error


def _fsync(path: Union[str, Path]) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class _SampleSet:
    """The pos or neg samples of one (perturbation, task): pending samples, the dataset once created."""

    def __init__(self, group_path: str, side: str) -> None:
        self.path = f"{group_path}/{side}"
        self.side = side
        self.count = 0          # samples appended
        self.written = 0        # samples in the dataset
        self.pending: List[np.ndarray] = []       # arrays [b, L, T, D] not yet written, in order
        self.pending_count = 0
        self.dataset: Any = None
        self.rows: Any = None        # the [N, L, T, R, D] dataset, created at the first append with rows
        self.row_count: Optional[int] = None   # R, or 0 when the samples came without rows
        self.success = bytearray()
        self.flagged = 0        # samples that came with a success flag


class DumpWriter:
    """Streams samples into a dump at `path`, valid only once close() has run (also as a context
    manager: a with-block that raises removes the temporary file instead).

    model, module: the root attributes (e.g. "cosmos-policy-2b", "action").
    layers: the real block index of each stored layer; timesteps: the value of each stored step.
    dtype: "float32" (default), "float16" or "float64", the stored activations' type.
    buffer_bytes: the bound on pending samples (see the module's docstring); chunk_samples: the
    sample count c of a streamed set's chunks (default: buffer_bytes / (4 x one sample's bytes)).

    Args:
        path: the dump's file name (its folder must exist).
        model: the root attribute `model`.
        module: the root attribute `module`.
        layers: the real block index of each stored layer.
        timesteps: the value of each stored timestep.
        dtype: the stored activations' type.
        buffer_bytes: the bound on pending samples.
        chunk_samples: c, the sample count of a streamed set's chunks.

    Raises:
        ValueError: bad layers, timesteps or dtype; at append(), values of the wrong shape or not
            finite; at close(), a dump that would be invalid (no file is then written).
        OSError: the disk is full or a write fails (the temporary is removed; nothing under `path`).

    Example:
        >>> import h5py, numpy as np, wamsep
        >>> rng = np.random.default_rng(0)
        >>> with wamsep.DumpWriter("tiny.h5", model="my-wam", module="action", layers=[0, 1],
        ...                        timesteps=[999, 0]) as dump:
        ...     for side in ("pos", "neg"):  # [B, L, T, D] per append, as samples come
        ...         indices = dump.append("noise", "task_0", side, rng.normal(size=(3, 2, 2, 8)))
        >>> with h5py.File("tiny.h5") as f:  # complete under its name only after the with-block
        ...     f["perturbations/noise/task_0/neg"].shape, int(f.attrs["format_version"])
        ((3, 2, 2, 8), 1)
    """

    def __init__(self, path: Union[str, "os.PathLike[str]"], *, model: str, module: str, layers: Iterable[int],
                 timesteps: Iterable[float], dtype: str = "float32", buffer_bytes: int = DEFAULT_BUFFER_BYTES,
                 chunk_samples: Optional[int] = None) -> None:
        self.path = Path(path)
        self.model, self.module = str(model), str(module)
        self.layers = np.asarray(list(layers), dtype=np.int64)
        self.timesteps = np.asarray(list(timesteps), dtype=np.float64)
        if self.layers.ndim != 1 or self.layers.size == 0:
            raise ValueError("layers: expected at least one block index")
        if self.timesteps.ndim != 1 or self.timesteps.size == 0 or not np.isfinite(self.timesteps).all():
            raise ValueError("timesteps: expected at least one finite value")
        if np.unique(self.layers).size != self.layers.size or np.unique(self.timesteps).size != self.timesteps.size:
            raise ValueError("layers / timesteps: a value appears twice")
        if dtype not in ("float16", "float32", "float64"):
            raise ValueError(f"dtype: expected float16, float32 or float64, got {dtype!r}")
        self.dtype = np.dtype(dtype)
        self.buffer_bytes = int(buffer_bytes)
        self._chunk_samples = chunk_samples
        self.dim: Optional[int] = None
        self._sets: Dict[Tuple[str, str, str], _SampleSet] = {}    # (perturbation, task, side) -> _SampleSet
        self._pairs: Dict[Tuple[str, str], List[np.ndarray]] = {}   # (perturbation, task) -> list of int64 arrays [P, 2]
        self._pending_bytes = 0
        self._file: Any = None
        self._fd: Optional[int] = None
        self._reserved = 0
        if self.path.is_dir():
            raise IsADirectoryError(f"{self.path}: is a folder; expected the dump's file name")
        if not self.path.parent.is_dir():
            raise FileNotFoundError(f"{self.path}: folder {self.path.parent} does not exist")
        self.temporary_path = self.path.parent / f".{self.path.name}.partial-{os.getpid()}-{next(_temporary_numbers)}"
        if os.path.lexists(self.temporary_path):  # not ours (the name holds this process' id): never removed
            raise FileExistsError(f"{self.temporary_path}: exists; expected a free temporary name")
        # From here on the temporary is ours: whatever interrupts the rest of __init__ (a
        # KeyboardInterrupt included, even one that lands before the file is assigned) removes it.
        file_id = None
        try:
            fapl = h5py.h5p.create(h5py.h5p.FILE_ACCESS)
            fapl.set_libver_bounds(h5py.h5f.LIBVER_V110, h5py.h5f.LIBVER_V110)
            fcpl = h5py.h5p.create(h5py.h5p.FILE_CREATE)
            fcpl.set_obj_track_times(False)
            file_id = h5py.h5f.create(str(self.temporary_path).encode(), h5py.h5f.ACC_EXCL, fcpl=fcpl, fapl=fapl)
            self._file = h5py.File(file_id)
            self._fd, self._reserved = self._file.id.get_vfd_handle(), 0
            self._reserve(0)
            self._file.attrs["model"] = _fixed_string(self.model)
            self._file.attrs["module"] = _fixed_string(self.module)
            _create_compact(self._file, "layers", self.layers)
            _create_compact(self._file, "timesteps", self.timesteps)
            # format_version comes last, in close(): without it no reader takes the file for a dump.
        except BaseException:
            if self._file is None and file_id is not None:
                self._file = h5py.File(file_id)
            self.abort()
            raise

    # ------------------------------------------------------------------ the sample sets
    @property
    def closed(self) -> bool:
        """Whether close() or abort() has run (the file is complete under its name, or given up)."""
        return self._file is None

    def _sample_bytes(self) -> int:
        return int(self.layers.size * self.timesteps.size * cast(int, self.dim) * self.dtype.itemsize)

    @property
    def chunk_samples(self) -> Optional[int]:
        """c, the sample count of a streamed set's chunks (known once D is, at the first append)."""
        if self.dim is None:
            return None
        if self._chunk_samples is not None:
            return int(self._chunk_samples)
        return max(1, self.buffer_bytes // (4 * self._sample_bytes()))

    @property
    def _chunk(self) -> int:  # chunk_samples once D is known (every caller runs after the first append)
        return cast(int, self.chunk_samples)

    def _check_buffer(self) -> None:
        c, sample = self._chunk, self._sample_bytes()
        if c < 1 or 2 * c * sample > self.buffer_bytes:
            raise ValueError(f"buffer_bytes: {self.buffer_bytes} bytes cannot hold two chunks of {c} samples of "
                             f"{sample} bytes (L = {self.layers.size}, T = {self.timesteps.size}, D = {self.dim}, "
                             f"{self.dtype.name}); give at least {4 * sample} bytes or a smaller chunk_samples")
        if c * cast(int, self.dim) * self.dtype.itemsize >= 1 << 32:
            raise ValueError(f"chunk_samples: {c} samples of D = {self.dim} make chunks over HDF5's 4 GiB limit")

    def _set(self, perturbation: str, task: str, side: str) -> _SampleSet:
        key = (_check_name("perturbation", perturbation), _check_name("task", task), side)
        if side not in SIDES:
            raise ValueError(f"side: expected 'pos' or 'neg', got {side!r}")
        if key not in self._sets:
            self._sets[key] = _SampleSet(f"/perturbations/{perturbation}/{task}", side)
        return self._sets[key]

    def count(self, perturbation: str, task: str, side: str) -> int:
        """How many samples of this set were appended so far."""
        s = self._sets.get((perturbation, task, side))
        return 0 if s is None else s.count

    def append(self, perturbation: str, task: str, side: str, values: Any, *, rows: Any = None,
               success: Any = None) -> np.ndarray:
        """Appends samples to /perturbations/<perturbation>/<task>/<side>: values [B, L, T, D] (or one
        sample [L, T, D]) of pooled activations; rows [B, L, T, R, D] of unpooled rows (the same R for
        every sample of the task, on both sides or neither); success: one flag or B flags (0 / 1),
        for every sample of the side or for none. Returns the samples' indices in the set (for pairs)."""
        self._require_open()
        values = np.asarray(values)
        if values.ndim == 3:
            values = values[None]
            rows = None if rows is None else np.asarray(rows)[None]
        L, T = self.layers.size, self.timesteps.size
        if values.ndim != 4 or values.shape[1:3] != (L, T) or values.shape[0] == 0 or values.shape[3] == 0:
            raise ValueError(f"values: expected [B, L = {L}, T = {T}, D] pooled activations, got shape {values.shape}")
        if not np.issubdtype(values.dtype, np.floating) and not np.issubdtype(values.dtype, np.integer):
            raise ValueError(f"values: expected numbers, got {values.dtype}")
        B, D = values.shape[0], values.shape[3]
        if self.dim is None:
            self.dim = D
            self._check_buffer()
        elif D != self.dim:
            raise ValueError(f"values: D = {D} differs from D = {self.dim} of the samples before (a dump has one D)")
        s = self._set(perturbation, task, side)
        stored = values.astype(self.dtype, copy=True)
        self._check_finite(stored, s, "values")
        stored_rows = None
        if rows is not None:
            rows = np.asarray(rows)
            if rows.ndim != 5 or rows.shape[:3] != (B, L, T) or rows.shape[4] != D or rows.shape[3] == 0:
                raise ValueError(f"rows: expected [B = {B}, L = {L}, T = {T}, R, D = {D}], got shape {rows.shape}")
            stored_rows = rows.astype(self.dtype, copy=False)
            self._check_finite(stored_rows, s, "rows")
        R = 0 if rows is None else rows.shape[3]
        if s.row_count is not None and R != s.row_count:
            raise ValueError(f"rows: {s.path}: {'R = ' + str(R) if R else 'no rows'} after "
                             f"{'R = ' + str(s.row_count) if s.row_count else 'samples without rows'}")
        flags = None
        if success is not None:
            flags = np.broadcast_to(np.asarray(success), (B,)).astype(np.int64)
            if not np.isin(flags, (0, 1)).all():
                raise ValueError(f"success: expected flags 0 or 1, got {np.unique(flags).tolist()}")
        first = s.count
        try:
            if stored_rows is not None:
                self._write_rows(s, stored_rows, first)
            s.row_count = R
            s.pending.append(stored)
            s.pending_count += B
            s.count += B
            self._pending_bytes += stored.nbytes
            s.success.extend(bytes(flags.astype(np.uint8)) if flags is not None else bytes(B))
            s.flagged += 0 if flags is None else B
            self._flush_full_chunks(s)
            self._keep_within_buffer()
        except BaseException as error:
            # A write that failed (a full disk, an interrupt inside HDF5) leaves the file unusable:
            # the capture is given up and the temporary removed; later appends are a ValueError.
            self.abort()
            _raise_write_error(self.temporary_path, error)
        return np.arange(first, first + B)

    def add_pairs(self, perturbation: str, task: str, pairs: Any) -> None:
        """Adds explicit (pos index, neg index) pairs to /perturbations/<perturbation>/<task>/pairs
        (FORMAT.md's pairing rule 1; without any, samples pair by index or cyclically). Indices are
        those append() returned; they are checked against N+ and N- at close."""
        self._require_open()
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        if (pairs < 0).any():
            raise ValueError("pairs: indices must be >= 0")
        key = (_check_name("perturbation", perturbation), _check_name("task", task))
        self._pairs.setdefault(key, []).append(pairs.copy())

    def _check_finite(self, array: np.ndarray, s: _SampleSet, what: str) -> None:
        if not np.isfinite(array).all():
            where = np.argwhere(~np.isfinite(array))[0]
            raise ValueError(f"{what}: {s.path}: sample {s.count + where[0]} is not finite at layer {self.layers[where[1]]}, "
                             f"timestep {self.timesteps[where[2]]}{' (beyond float16?)' if self.dtype.itemsize == 2 else ''}")

    def _write_rows(self, s: _SampleSet, rows: np.ndarray, first: int) -> None:
        B, L, T, R, D = rows.shape
        self._reserve(rows.nbytes)
        if s.rows is None:
            s.rows = self._file.create_dataset(f"{s.path}_rows", shape=(0, L, T, R, D), maxshape=(None, L, T, R, D),
                                               dtype=self.dtype, chunks=(1, 1, 1, R, D), fletcher32=True)
        s.rows.resize(first + B, axis=0)
        s.rows[first:first + B] = rows

    # ------------------------------------------------------------------ room on the disk
    def _reserve(self, extra: int) -> None:
        """Makes sure the disk holds room for `extra` more bytes of values plus what HDF5 may write
        on its own (metadata, the chunk cache's dirty chunks, the close), before HDF5 writes them:
        HDF5 1.10 does not survive a failed write (its metadata cache is left half-flushed, and the
        close that follows crashes), so a full disk must be met here, as an OSError before any
        write. The room is allocated in the temporary (posix_fallocate), where no other process
        can take it; the file is cut to its real end at close."""
        if self._fd is None:
            return
        open_datasets = sum((s.dataset is not None) + (s.rows is not None) for s in self._sets.values())
        need = self._file.id.get_filesize() + int(extra) + _RESERVE_BASE + _CHUNK_CACHE_BYTES * open_datasets
        if need <= self._reserved:
            return
        want = need + min(_RESERVE_STEP, need // 8)  # a little ahead: one allocation per several writes
        try:
            os.posix_fallocate(self._fd, 0, want)
        except OSError as error:
            if error.errno in (errno.EOPNOTSUPP, errno.EINVAL, getattr(errno, "ENOSYS", -1)):
                self._fd = None  # a file system without preallocation: writes meet the disk as they come
                return
            raise OSError(error.errno, f"{self.path}: no room for the dump on its disk: {os.strerror(cast(int, error.errno))} "
                                       f"(reserving {want} bytes for the temporary {self.temporary_path.name})") from None
        self._reserved = want

    # ------------------------------------------------------------------ writing pending samples
    def _write_pending(self, s: _SampleSet, n: int) -> None:
        """Writes the first n pending samples of s in one block (the one copy a flush makes)."""
        pieces, taken = [], 0
        while taken < n:
            piece = s.pending[0]
            if taken + piece.shape[0] <= n:
                pieces.append(s.pending.pop(0))
                taken += piece.shape[0]
            else:
                k = n - taken
                pieces.append(piece[:k])
                s.pending[0] = piece[k:]
                taken = n
        block = pieces[0] if len(pieces) == 1 else np.concatenate(pieces)
        del pieces
        self._reserve(block.nbytes)
        if s.dataset is None:
            L, T, D = block.shape[1:]
            s.dataset = self._file.create_dataset(s.path, shape=(0, L, T, D), maxshape=(None, L, T, D), dtype=self.dtype,
                                                  chunks=(self._chunk, 1, 1, D), fletcher32=True)
        s.dataset.resize(s.written + n, axis=0)
        s.dataset[s.written:s.written + n] = block
        s.written += n
        s.pending_count -= n
        self._pending_bytes -= block.nbytes

    def _flush_full_chunks(self, s: _SampleSet) -> None:
        c = self._chunk
        while s.pending_count >= c:
            self._write_pending(s, c - (s.written % c))

    def _keep_within_buffer(self) -> None:
        # Pending samples plus the block a flush copies stay within buffer_bytes: pending at most
        # buffer - one chunk. Over it, the set with the most pending samples is written (a partial chunk).
        limit = self.buffer_bytes - self._chunk * self._sample_bytes()
        while self._pending_bytes > limit:
            s = max(self._sets.values(), key=lambda x: x.pending_count)
            self._write_pending(s, min(s.pending_count, self._chunk - (s.written % self._chunk)))

    # ------------------------------------------------------------------ closing
    def _require_open(self) -> None:
        if self._file is None:
            raise ValueError(f"{self.path}: the writer is closed")

    def _problems(self) -> List[str]:
        problems: List[str] = []
        tasks = sorted({(p, t) for p, t, _ in self._sets} | set(self._pairs))
        if not tasks:
            problems.append("no samples were appended")
        for p, t in tasks:
            sets: Dict[str, Any] = {side: self._sets.get((p, t, side)) for side in SIDES}  # _SampleSet or None
            where = f"/perturbations/{p}/{t}"
            for side, s in sets.items():
                if s is None or s.count == 0:
                    problems.append(f"{where}: no {side} samples (a task needs both sides)")
                elif 0 < s.flagged < s.count:
                    problems.append(f"{where}: success flags for {s.flagged} of the {s.count} {side} samples "
                                    "(all or none)")
            if all(s is not None for s in sets.values()) and sets["pos"].row_count != sets["neg"].row_count:
                problems.append(f"{where}: pos has R = {sets['pos'].row_count} rows per sample, neg R = "
                                f"{sets['neg'].row_count} (rows on both sides or neither, the same R)")
            if (p, t) in self._pairs and all(s is not None for s in sets.values()):
                pairs = np.concatenate(self._pairs[(p, t)])
                for k, (i, j) in enumerate(pairs):
                    if i >= sets["pos"].count or j >= sets["neg"].count:
                        problems.append(f"{where}/pairs: pair {k} = ({i}, {j}) is out of range: N+ = {sets['pos'].count}, "
                                        f"N- = {sets['neg'].count}")
                        break
        return problems

    def close(self) -> None:
        """Writes what is pending and makes the file a complete dump under its name. A dump that
        would be invalid (a task without one of its sides, flags for some samples only, a pair out
        of range) is a ValueError, and no file is left."""
        if self._file is None:
            return
        try:
            problems = self._problems()
            if problems:
                raise ValueError(f"{self.path}: not a valid dump: {problems[0]}"
                                 + (f" (and {len(problems) - 1} more problems)" if len(problems) > 1 else ""))
            for s in self._sets.values():
                if s.dataset is None:  # never streamed: one chunk per (layer, timestep) slab, as written in one go
                    block = np.concatenate(s.pending) if len(s.pending) > 1 else s.pending[0]
                    s.pending = []
                    self._reserve(block.nbytes)
                    self._file.create_dataset(s.path, data=block, chunks=(block.shape[0], 1, 1, block.shape[3]),
                                              fletcher32=True)
                    s.written, s.pending_count = block.shape[0], 0
                else:
                    while s.pending_count:
                        self._write_pending(s, min(s.pending_count, self._chunk - (s.written % self._chunk)))
                if s.flagged:
                    _create_compact(self._file[s.path].parent, f"{s.side}_success", np.frombuffer(bytes(s.success), np.uint8))
            self._reserve(sum(16 * sum(len(x) for x in pieces) for pieces in self._pairs.values())
                          + sum(len(x.success) for x in self._sets.values()))
            for (p, t), pieces in self._pairs.items():
                _create_compact(self._file[f"/perturbations/{p}/{t}"], "pairs", np.concatenate(pieces))
            self._file.flush()
            end = self._file.id.get_filesize()
            self._file.close()
            self._file = None
            if self._fd is not None:
                os.truncate(self.temporary_path, end)  # the room reserved past HDF5's end of file goes back
            _fsync(self.temporary_path)
            # The completeness marker, in a second, one-attribute step after every value and every
            # other object is on disk: no state of an interrupted close has it without them.
            if self._fd is not None:  # room for the attribute (an object header may grow) before HDF5 opens it
                size = os.stat(self.temporary_path).st_size
                with open(self.temporary_path, "r+b") as f:
                    os.posix_fallocate(f.fileno(), 0, size + _RESERVE_BASE)
            self._file = h5py.File(self.temporary_path, "r+", libver=("v110", "v110"))
            self._file.attrs["format_version"] = np.int64(FORMAT_VERSION)
            self._file.flush()
            end = self._file.id.get_filesize()
            self._file.close()
            self._file = None
            if self._fd is not None:
                os.truncate(self.temporary_path, end)
            _fsync(self.temporary_path)
            os.replace(self.temporary_path, self.path)
            _fsync(self.path.parent)
        except BaseException as error:
            self.abort()
            _raise_write_error(self.temporary_path, error)

    def abort(self) -> None:
        """Gives the capture up: closes and removes the temporary file. Nothing is left under the name."""
        if self._file is not None:
            _discard(self._file)
            self._file = None
        try:
            os.unlink(self.temporary_path)
        except FileNotFoundError:
            pass
        self._sets.clear()
        self._pairs.clear()
        self._pending_bytes = 0

    def __enter__(self) -> "DumpWriter":
        return self

    def __exit__(self, kind: Optional[Type[BaseException]], value: Optional[BaseException],
                 traceback: Optional[TracebackType]) -> Literal[False]:
        if kind is None:
            self.close()
        else:
            self.abort()
        return False

    def __del__(self) -> None:
        # Dropped without close(): the samples are not a dump.
        if getattr(self, "_file", None) is not None:
            try:
                self.abort()
            except Exception:  # interpreter shutdown: h5py or os may be gone already
                pass
