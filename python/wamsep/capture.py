"""Recorder: forward hooks that capture pooled block outputs per denoising step and sample.

    with wamsep.DumpWriter("dump.h5", model="my-wam", module="action", layers=range(12), timesteps=schedule) as dump, \\
         wamsep.Recorder(model.blocks, dump, tokens=action_tokens) as recorder:
        with recorder.sample(side="pos", task="task_0", perturbation="noise"):
            for t in recorder.steps(schedule):      # the sampler loop: each body inside recorder.timestep(t)
                eps = model(x, t, ...); x = update(x, eps, t)

Each hooked module's output (a tensor [B, S, D], or a tuple whose first element is one) is pooled
over the selected tokens (the mean; all tokens, a slice, positions or a boolean mask) at every
stored timestep, into a [B, L, T, D] float32 buffer on the output's device; at the end of the
sample block the batch goes to the sink (a DumpWriter, or a MemorySink) in one piece. Forward
passes outside a sample block, and steps not in the stored timesteps, are not recorded. The hooks
are removed when the with-block ends, also on an exception; a sample block that raises records
nothing.
"""
import contextlib

import numpy as np

from .hooks import ForwardHooks
from .timesteps import Clock, find_timestep
from .tokens import TokenSelection


def _as_per_sample(name, value, B):
    if isinstance(value, (str, bytes)) or value is None or np.ndim(value) == 0:
        return [value] * B
    values = list(value)
    if len(values) != B:
        raise ValueError(f"{name}: {len(values)} values for a batch of {B}")
    return values


def block_output(output):
    """The hidden states of a module's output: the tensor itself, or the first element of a tuple / list."""
    hidden = output[0] if isinstance(output, (tuple, list)) else output
    if not hasattr(hidden, "dim"):
        raise TypeError(f"a hooked module returned {type(output).__name__}; expected a tensor or a tuple whose "
                        "first element is one")
    return hidden


class MemorySink:
    """Keeps captured samples in memory: arrays(perturbation, task, side) -> [N, L, T, D] float32."""

    def __init__(self):
        self._values, self._rows, self._success, self._pairs = {}, {}, {}, {}

    def append(self, perturbation, task, side, values, *, rows=None, success=None):
        key = (perturbation, task, side)
        first = sum(v.shape[0] for v in self._values.get(key, []))
        self._values.setdefault(key, []).append(np.asarray(values))
        if rows is not None:
            self._rows.setdefault(key, []).append(np.asarray(rows))
        if success is not None:
            self._success.setdefault(key, []).extend(np.broadcast_to(success, (len(values),)).tolist())
        return np.arange(first, first + len(values))

    def add_pairs(self, perturbation, task, pairs):
        self._pairs.setdefault((perturbation, task), []).extend(np.asarray(pairs).reshape(-1, 2).tolist())

    def keys(self):
        return sorted(self._values)

    def arrays(self, perturbation, task, side):
        return np.concatenate(self._values[(perturbation, task, side)])

    def rows(self, perturbation, task, side):
        return np.concatenate(self._rows[(perturbation, task, side)])

    def success(self, perturbation, task, side):
        return np.asarray(self._success[(perturbation, task, side)])

    def pairs(self, perturbation, task):
        return np.asarray(self._pairs.get((perturbation, task), []), dtype=np.int64).reshape(-1, 2)


class _Sample:
    """One sample block: the batch's labels and its [B, L, T, D] buffer while the hooks fill it."""

    def __init__(self, recorder, side, task, perturbation, success, tokens, rows):
        self.recorder = recorder
        self.labels = (side, task, perturbation)
        self.success = success
        self.tokens = tokens
        self.rows_tokens = rows
        self.pooled = None
        self.rows = None
        self.filled = np.zeros((len(recorder.modules), len(recorder.timesteps)), dtype=bool)
        self.indices = None  # after the block: each sample's index in its (perturbation, task, side) set

    def record(self, position, slot, hidden):
        import torch

        if self.filled[position, slot]:
            raise RuntimeError(f"the hook of layer {self.recorder.layers[position]} ran twice at timestep "
                               f"{self.recorder.timesteps[slot]} in one sample block (two forward passes per step, "
                               "e.g. classifier-free guidance? give them one batch, or record one of them)")
        hidden = hidden.detach()
        if hidden.dtype != torch.float32:
            hidden = hidden.float()
        if self.tokens.kind == "mask":
            selected, pooled = None, self.tokens.pool(hidden)
        else:
            selected = self.tokens.select(hidden)
            pooled = selected.mean(1)
        if self.pooled is None:
            L, T = self.filled.shape
            self.pooled = torch.empty((pooled.shape[0], L, T, pooled.shape[1]), dtype=torch.float32, device=pooled.device)
        elif pooled.shape[0] != self.pooled.shape[0] or pooled.shape[1] != self.pooled.shape[3]:
            raise RuntimeError(f"layer {self.recorder.layers[position]}: a block output of batch {pooled.shape[0]} and "
                               f"D = {pooled.shape[1]} after batch {self.pooled.shape[0]} and D = {self.pooled.shape[3]}")
        self.pooled[:, position, slot] = pooled
        if self.rows_tokens is not None:
            rows = selected if self.rows_tokens is self.tokens else self.rows_tokens.select(hidden)
            if self.rows is None:
                L, T = self.filled.shape
                self.rows = torch.empty((rows.shape[0], L, T, rows.shape[1], rows.shape[2]), dtype=torch.float32,
                                        device=rows.device)
            elif rows.shape[1] != self.rows.shape[3]:
                raise RuntimeError(f"layer {self.recorder.layers[position]}: {rows.shape[1]} rows after {self.rows.shape[3]}")
            self.rows[:, position, slot] = rows
        self.filled[position, slot] = True

    def finish(self):
        if not self.filled.all():
            position, slot = np.argwhere(~self.filled)[0]
            raise RuntimeError(f"sample block ended without activations of layer {self.recorder.layers[position]} at "
                               f"timestep {self.recorder.timesteps[slot]} ({int((~self.filled).sum())} of "
                               f"{self.filled.size} missing): was each stored step run inside recorder.timestep(t)?")
        values = self.pooled.cpu().numpy()
        rows = None if self.rows is None else self.rows.cpu().numpy()
        B = values.shape[0]
        side, task, perturbation = (_as_per_sample(name, v, B) for name, v in zip(("side", "task", "perturbation"), self.labels))
        success = _as_per_sample("success", self.success, B)
        groups = {}
        for b in range(B):
            groups.setdefault((perturbation[b], task[b], side[b]), []).append(b)
        self.indices = np.empty(B, dtype=np.int64)
        sink = self.recorder.sink
        for (p, t, s), members in groups.items():
            flags = [success[b] for b in members]
            flags = None if all(f is None for f in flags) else np.asarray(flags, dtype=np.int64)
            members = np.asarray(members)
            self.indices[members] = sink.append(p, t, s, values[members], rows=None if rows is None else rows[members],
                                                success=flags)


class Recorder(ForwardHooks):
    """Forward hooks on `modules` (the DiT blocks, in the order of `layers`) that record pooled
    outputs into `sink` (a DumpWriter, or by default a MemorySink).

    layers: the real block index of each module (default: the sink's layers, else 0 .. len - 1).
    timesteps: the stored timestep values (default: the sink's); other steps are not recorded.
    tokens: the token selection pooled (TokenSelection or its spec: None = all, a slice, positions,
    a boolean mask). rows: None, True (the pooled tokens unpooled) or a selection: unpooled rows
    [B, L, T, R, D] kept with each sample (FORMAT.md's pos_rows / neg_rows).
    clock: a Clock shared with a Steering, say (default: a new one).
    """

    _what = "recorder's hooks"

    def __init__(self, modules, sink=None, *, layers=None, timesteps=None, tokens=None, rows=None, clock=None):
        import torch

        self.modules = list(modules)
        if not self.modules or not all(isinstance(m, torch.nn.Module) for m in self.modules):
            raise TypeError("modules: expected a non-empty list of torch.nn.Module")
        self.sink = MemorySink() if sink is None else sink
        sink_layers = getattr(self.sink, "layers", None)
        sink_timesteps = getattr(self.sink, "timesteps", None)
        self.layers = [int(x) for x in (layers if layers is not None else sink_layers if sink_layers is not None
                                        else range(len(self.modules)))]
        if len(self.layers) != len(self.modules):
            raise ValueError(f"layers: {len(self.layers)} layer indices for {len(self.modules)} modules")
        if sink_layers is not None and list(map(int, sink_layers)) != self.layers:
            raise ValueError(f"layers: {self.layers} differ from the sink's {list(map(int, sink_layers))}")
        if timesteps is None:
            timesteps = sink_timesteps
        if timesteps is None:
            raise ValueError("timesteps: give the stored timestep values (here or through the sink)")
        self.timesteps = [float(t) for t in timesteps]
        if sink_timesteps is not None and [float(t) for t in sink_timesteps] != self.timesteps:
            raise ValueError(f"timesteps: {self.timesteps} differ from the sink's {list(map(float, sink_timesteps))}")
        self.tokens = tokens if isinstance(tokens, TokenSelection) else TokenSelection(tokens)
        if rows is True:
            rows = self.tokens
        self.rows = None if rows is None or rows is False else rows if isinstance(rows, TokenSelection) else TokenSelection(rows)
        self.clock = clock if clock is not None else Clock()
        self._handles = []
        self._sample = None
        self._slots = {}  # timestep value -> slot (or None), memoized per value

    # -- the denoising step
    def timestep(self, t):
        """Context: forward passes inside it belong to timestep t (see Clock.timestep)."""
        return self.clock.timestep(t)

    def steps(self, timesteps):
        """Wraps a sampler loop: each loop body runs inside timestep(t) (see Clock.steps)."""
        return self.clock.steps(timesteps)

    # -- hooks (attach, detach, with: ForwardHooks)
    def _slot(self, t):
        if t not in self._slots:
            self._slots[t] = find_timestep(self.timesteps, t)
        return self._slots[t]

    def _hook(self, position):
        def hook(module, inputs, output):
            sample = self._sample
            if sample is None:
                return None
            t = self.clock.current
            if t is None:
                raise RuntimeError(f"layer {self.layers[position]} ran in a sample block outside any timestep: run each "
                                   "sampler step inside recorder.timestep(t) (or iterate recorder.steps(schedule))")
            slot = self._slot(t)
            if slot is not None:
                sample.record(position, slot, block_output(output))
            return None

        return hook

    # -- samples
    @contextlib.contextmanager
    def sample(self, side, task, perturbation, *, success=None, tokens=None):
        """One batch of samples: every forward pass inside the block (one sampler run) belongs to it.
        side ("pos" / "neg"), task, perturbation and success (0 / 1 or None) are one value for the
        batch or one per sample. tokens overrides the recorder's selection for this block (a [B, S]
        mask, say). Yields the block; after it, `.indices` holds each sample's index in its set."""
        if not self._handles:
            raise RuntimeError("recorder.sample(...) outside `with recorder:` (the hooks are not attached)")
        if self._sample is not None:
            raise RuntimeError("sample blocks do not nest")
        selection = self.tokens if tokens is None else tokens if isinstance(tokens, TokenSelection) else TokenSelection(tokens)
        block = _Sample(self, side, task, perturbation, success, selection, self.rows)
        self._sample = block
        try:
            yield block
        finally:
            self._sample = None
        block.finish()
