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

Several forward passes per step (classifier-free guidance: a conditional and an unconditional
call of the model in one step) are numbered 0, 1, ... in the order the model runs them; `passes`
says which are recorded: pass 0 by default (the others are run, not recorded), or a dict
{pass: sink} that records each into its own sink.
"""
from __future__ import annotations

import contextlib
from typing import Any, Dict, Iterable, Iterator, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from .hooks import ForwardHooks
from .timesteps import Clock, find_timestep, shared_clock
from .tokens import TokenSelection, TokenSpec


def _as_per_sample(name: str, value: Any, B: int) -> List[Any]:
    if isinstance(value, (str, bytes)) or value is None or np.ndim(value) == 0:
        return [value] * B
    values = list(value)
    if len(values) != B:
        raise ValueError(f"{name}: {len(values)} values for a batch of {B}")
    return values


def block_output(output: Any) -> Any:
    """The hidden states of a module's output: the tensor itself, or the first element of a tuple / list."""
    hidden = output[0] if isinstance(output, (tuple, list)) else output
    if not hasattr(hidden, "dim"):
        raise TypeError(f"a hooked module returned {type(output).__name__}; expected a tensor or a tuple whose "
                        "first element is one")
    return hidden


class MemorySink:
    """Keeps captured samples in memory: arrays(perturbation, task, side) -> [N, L, T, D] float32.

    Example:
        >>> import numpy as np, wamsep
        >>> sink = wamsep.MemorySink()
        >>> sink.append("noise", "task_0", "pos", np.zeros((2, 6, 5, 32), np.float32))
        array([0, 1])
        >>> sink.append("noise", "task_0", "pos", np.ones((3, 6, 5, 32), np.float32))
        array([2, 3, 4])
        >>> sink.keys(), sink.arrays("noise", "task_0", "pos").shape
        ([('noise', 'task_0', 'pos')], (5, 6, 5, 32))
    """

    def __init__(self) -> None:
        self._values: Dict[Tuple[str, str, str], List[np.ndarray]] = {}
        self._rows: Dict[Tuple[str, str, str], List[np.ndarray]] = {}
        self._success: Dict[Tuple[str, str, str], List[int]] = {}
        self._pairs: Dict[Tuple[str, str], List[List[int]]] = {}

    def append(self, perturbation: str, task: str, side: str, values: Any, *, rows: Any = None,
               success: Any = None) -> np.ndarray:
        """Adds a batch [B, L, T, D] of one set; returns each sample's index in it (as DumpWriter.append)."""
        key = (perturbation, task, side)
        first = sum(v.shape[0] for v in self._values.get(key, []))
        self._values.setdefault(key, []).append(np.asarray(values))
        if rows is not None:
            self._rows.setdefault(key, []).append(np.asarray(rows))
        if success is not None:
            self._success.setdefault(key, []).extend(np.broadcast_to(success, (len(values),)).tolist())
        return np.arange(first, first + len(values))

    def add_pairs(self, perturbation: str, task: str, pairs: Any) -> None:
        """Adds (pos index, neg index) pairs of one (perturbation, task)."""
        self._pairs.setdefault((perturbation, task), []).extend(np.asarray(pairs).reshape(-1, 2).tolist())

    def keys(self) -> List[Tuple[str, str, str]]:
        """The (perturbation, task, side) sets held, sorted."""
        return sorted(self._values)

    def arrays(self, perturbation: str, task: str, side: str) -> np.ndarray:
        """The set's pooled values [N, L, T, D] (float32), in the order appended."""
        return np.concatenate(self._values[(perturbation, task, side)])

    def rows(self, perturbation: str, task: str, side: str) -> np.ndarray:
        """The set's unpooled rows [N, L, T, R, D]."""
        return np.concatenate(self._rows[(perturbation, task, side)])

    def success(self, perturbation: str, task: str, side: str) -> np.ndarray:
        """The set's success flags [N]."""
        return np.asarray(self._success[(perturbation, task, side)])

    def pairs(self, perturbation: str, task: str) -> np.ndarray:
        """The (perturbation, task)'s pairs [P, 2] (int64)."""
        return np.asarray(self._pairs.get((perturbation, task), []), dtype=np.int64).reshape(-1, 2)


class _Sample:
    """One sample block: the batch's labels and its [B, L, T, D] buffer while the hooks fill it."""

    def __init__(self, recorder: "Recorder", side: Any, task: Any, perturbation: Any, success: Any,
                 tokens: TokenSelection, rows: Optional[TokenSelection], sink: Any) -> None:
        self.recorder = recorder
        self.sink = sink
        self.passes: Dict[int, "_Sample"] = {}  # the block's samples by pass (set on the first pass' block)
        self.labels = (side, task, perturbation)
        self.success = success
        self.tokens = tokens
        self.rows_tokens = rows
        self.pooled: Any = None
        self.rows: Any = None
        self.filled = np.zeros((len(recorder.modules), len(recorder.timesteps)), dtype=bool)
        self.indices: Optional[np.ndarray] = None  # after the block: each sample's index in its (perturbation, task, side) set

    def record(self, position: int, slot: int, hidden: Any) -> None:
        import torch

        if self.filled[position, slot]:
            raise RuntimeError(f"the hook of layer {self.recorder.layers[position]} ran twice at timestep "
                               f"{self.recorder.timesteps[slot]} in one sample block, in two steps of that value (a "
                               "schedule that repeats a timestep? the passes of one step are told apart only when "
                               "they are consecutive)")
        hidden = hidden.detach()
        if hidden.dtype != torch.float32:
            hidden = hidden.float()
        selected: Any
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

    def finish(self) -> None:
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
        groups: Dict[Tuple[Any, Any, Any], List[int]] = {}
        for b in range(B):
            groups.setdefault((perturbation[b], task[b], side[b]), []).append(b)
        indices = self.indices = np.empty(B, dtype=np.int64)
        sink = self.sink
        for (p, t, s), members in groups.items():
            given = [success[b] for b in members]
            flags = None if all(f is None for f in given) else np.asarray(given, dtype=np.int64)
            chosen = np.asarray(members)
            indices[chosen] = sink.append(p, t, s, values[chosen], rows=None if rows is None else rows[chosen],
                                          success=flags)


class Recorder(ForwardHooks):
    """Forward hooks on `modules` that record pooled block outputs into a sink.

    Args:
        modules: the DiT blocks, in the order of `layers`.
        sink: a DumpWriter, or by default a MemorySink.
        layers: the real block index of each module (default: the sink's layers, else 0 .. len - 1).
        timesteps: the stored timestep values (default: the sink's); other steps are not recorded.
        tokens: the token selection pooled (TokenSelection or its spec: None = all, a slice,
            positions, a boolean mask).
        rows: None, True (the pooled tokens unpooled) or a selection: unpooled rows [B, L, T, R, D]
            kept with each sample (FORMAT.md's pos_rows / neg_rows).
        clock: the Clock of the steps (default: the shared one, `wamsep.shared_clock()`).
        passes: which forward passes of a step are recorded: a pass index (default 0, the first
            call of the model in the step), or a dict {pass index: sink} recording each of those
            passes into its own sink (then `sink` is None). Passes not named run unrecorded.
        steered: None: the hooks run in entry order among the package's (enter a Steering first to
            record its steered outputs); True: the outputs after every Steering on the modules,
            whatever the entry order; False: the outputs before any Steering.
        channels_first: the block outputs are [B, D, S] (channels first: a 1-D U-Net's [B, C, T],
            as LeRobot's diffusion policy has), not [B, S, D]; tokens select along the last axis.

    Raises:
        TypeError: `modules` is empty or holds something other than torch modules.
        ValueError: layers, timesteps, passes or steered that do not fit the modules or the sink.
        RuntimeError: (while recording) a forward pass outside any step, a sample block that ends
            with a (layer, timestep) missing, one timestep value run in two separate steps.

    Example:
        >>> import wamsep
        >>> from wamsep.tinydit import TinyDiT, episodes
        >>> model = TinyDiT(seed=0)  # 6 blocks, D = 32, DDIM over 999, 749, 500, 250, 0
        >>> with wamsep.Recorder(model.blocks, timesteps=model.timesteps, tokens=model.action_tokens) as recorder:
        ...     with recorder.sample("pos", "task_0", "clean") as block:  # one sampler run of 4 samples
        ...         actions = model.sample(episodes(model, 0, 4, seed=1), steps=recorder.steps(model.timesteps))
        >>> recorder.sink.arrays("clean", "task_0", "pos").shape   # [N, L, T, D]
        (4, 6, 5, 32)
        >>> block.indices  # each sample's index in its set
        array([0, 1, 2, 3])
    """

    _what = "recorder's hooks"

    def __init__(self, modules: Iterable[Any], sink: Any = None, *, layers: Optional[Iterable[int]] = None,
                 timesteps: Optional[Iterable[float]] = None, tokens: Union[TokenSelection, TokenSpec] = None,
                 rows: Union[None, bool, TokenSelection, TokenSpec] = None, clock: Optional[Clock] = None,
                 passes: Union[int, Mapping[int, Any]] = 0, steered: Optional[bool] = None,
                 channels_first: bool = False) -> None:
        import torch

        self.modules = list(modules)
        if not self.modules or not all(isinstance(m, torch.nn.Module) for m in self.modules):
            raise TypeError("modules: expected a non-empty list of torch.nn.Module")
        if isinstance(passes, Mapping):
            if sink is not None:
                raise ValueError("passes: a dict of sinks per pass, and a sink: give one or the other")
            if not passes or not all(isinstance(p, int) and not isinstance(p, bool) and p >= 0 for p in passes):
                raise ValueError(f"passes: expected a dict {{pass index >= 0: sink}}, got {dict(passes)!r}")
            self.sinks: Dict[int, Any] = {int(p): s for p, s in passes.items()}
        elif isinstance(passes, int) and not isinstance(passes, bool) and passes >= 0:
            self.sinks = {passes: MemorySink() if sink is None else sink}
        else:
            raise ValueError(f"passes: expected a pass index >= 0 or a dict {{pass: sink}}, got {passes!r}")
        if steered not in (None, True, False):
            raise ValueError(f"steered: expected None, True or False, got {steered!r}")
        self._rank = {None: 1, True: 2, False: 0}[steered]
        self.sink = self.sinks[min(self.sinks)]
        sink_layers = getattr(self.sink, "layers", None)
        sink_timesteps = getattr(self.sink, "timesteps", None)
        self.layers = [int(x) for x in (layers if layers is not None else sink_layers if sink_layers is not None
                                        else range(len(self.modules)))]
        if len(self.layers) != len(self.modules):
            raise ValueError(f"layers: {len(self.layers)} layer indices for {len(self.modules)} modules")
        if timesteps is None:
            timesteps = sink_timesteps
        if timesteps is None:
            raise ValueError("timesteps: give the stored timestep values (here or through the sink)")
        self.timesteps = [float(t) for t in timesteps]
        for s in self.sinks.values():
            s_layers, s_timesteps = getattr(s, "layers", None), getattr(s, "timesteps", None)
            if s_layers is not None and list(map(int, s_layers)) != self.layers:
                raise ValueError(f"layers: {self.layers} differ from the sink's {list(map(int, s_layers))}")
            if s_timesteps is not None and [float(t) for t in s_timesteps] != self.timesteps:
                raise ValueError(f"timesteps: {self.timesteps} differ from the sink's {list(map(float, s_timesteps))}")
        self.tokens = tokens if isinstance(tokens, TokenSelection) else TokenSelection(tokens)
        if rows is True:
            rows = self.tokens
        self.rows = None if rows is None or rows is False else rows if isinstance(rows, TokenSelection) else TokenSelection(rows)
        self.clock = clock if clock is not None else shared_clock()
        self.channels_first = bool(channels_first)
        self._handles: List[Any] = []
        self._samples: Optional[Dict[int, _Sample]] = None
        self._slots: Dict[float, Optional[int]] = {}  # timestep value -> slot (or None), memoized per value

    # -- the denoising step
    def timestep(self, t: Any) -> "contextlib.AbstractContextManager[float]":
        """Context: forward passes inside it belong to timestep t (see Clock.timestep)."""
        return self.clock.timestep(t)

    def steps(self, timesteps: Iterable[Any]) -> Iterator[Any]:
        """Wraps a sampler loop: each loop body runs inside timestep(t) (see Clock.steps)."""
        return self.clock.steps(timesteps)

    # -- hooks (attach, detach, with: ForwardHooks)
    def _slot(self, t: float) -> Optional[int]:
        if t not in self._slots:
            self._slots[t] = find_timestep(self.timesteps, t)
        return self._slots[t]

    def _hook(self, position: int) -> Any:
        def hook(module: Any, inputs: Any, output: Any) -> None:
            samples = self._samples
            if samples is None:
                return None
            t = self.clock.current
            if t is None:
                raise RuntimeError(f"layer {self.layers[position]} ran in a sample block outside any timestep: run each "
                                   "sampler step inside recorder.timestep(t) (or iterate recorder.steps(schedule), or "
                                   "drive the clock with wamsep.ForwardTimesteps / wamsep.SchedulerTimesteps)")
            sample = samples.get(self._pass(position))
            if sample is None:
                return None
            slot = self._slot(t)
            if slot is not None:
                hidden = block_output(output)
                sample.record(position, slot, hidden.transpose(1, 2) if self.channels_first else hidden)
            return None

        return hook

    # -- samples
    @contextlib.contextmanager
    def sample(self, side: Any, task: Any, perturbation: Any, *, success: Any = None,
               tokens: Union[TokenSelection, TokenSpec] = None) -> Iterator[_Sample]:
        """One batch of samples: every forward pass inside the block (one sampler run) belongs to it.

        Args:
            side: "pos" / "neg", one value for the batch or one per sample (so are task,
                perturbation and success).
            task: the task label.
            perturbation: the perturbation label.
            success: 0 / 1 or None.
            tokens: overrides the recorder's selection for this block (a [B, S] mask, say).

        Yields:
            The block (of the first recorded pass); after it, `.indices` holds each sample's index
            in its set, and `.passes` the block of each recorded pass.
        """
        if not self._handles:
            raise RuntimeError("recorder.sample(...) outside `with recorder:` (the hooks are not attached)")
        if self._samples is not None:
            raise RuntimeError("sample blocks do not nest")
        selection = self.tokens if tokens is None else tokens if isinstance(tokens, TokenSelection) else TokenSelection(tokens)
        blocks = {p: _Sample(self, side, task, perturbation, success, selection, self.rows, s) for p, s in sorted(self.sinks.items())}
        first = blocks[min(blocks)]
        first.passes = blocks
        self._samples = blocks
        self._calls.clear()
        try:
            yield first
        finally:
            self._samples = None
        for block in blocks.values():
            block.finish()
