"""Steering: forward hooks that add a controller's correction to block outputs at chosen layers and
denoising steps (README.md, "From PyTorch").

    bases = wamsep.read_bases("basis.h5")
    actadd = wamsep.ActAdd.from_bases(bases, perturbation="noise", task="task_0", layers=[3], gamma=1.0)
    with wamsep.Steering(model.blocks, actadd, tokens=action_tokens) as steering:
        for t in steering.steps(schedule): ...

At every hooked module the hook asks the controller for a correction given a SteeringContext (the
layer, the timestep, the block output, its pooled mean over the selected tokens); None leaves the
output alone, a vector [D] (or [B, D], one per sample) is added to every selected token, so the
pooled mean moves by exactly that vector. Controllers:

  ActAdd(vectors, gamma)               gamma * a at each (layer, timestep) it has a vector for (paper Eq. 4)
  SubspaceActAdd(bases, gamma)         gamma * V e^z: the part of a inside the basis' subspace V
  SubspaceFeedback(bases, target, gain)  V u with u = gain (target - V'x): a feedback law in the
                                       subspace's coordinates z = V'x, per sample

  WALQR(bases, gains)                  WA-LQR (paper Sec. 4.2): per (block, timestep, action chunk) the
                                       `lqr` command's gain, V_{l+1} K_l alpha_l v_l from stage l's
                                       feature-tracking error alpha_l, per sample

A controller of one's own is a Controller subclass: correction(context) returns V u for its u, and
reset() starts a rollout (Steering.rollout() calls it). Several controllers: Steering(modules,
[c1, c2]) adds their corrections.

Hooks run in the order they were registered: enter Steering before a Recorder on the same modules
and the recorder sees the steered outputs (or make the Recorder with steered=True: then the order
does not matter). Without `clock=` every Steering and Recorder share one clock.
`steering.episode()`: one episode of several sampler calls (action chunks), tau advanced per call.
"""
from __future__ import annotations

import contextlib
import os
from typing import TYPE_CHECKING, Any, Callable, Dict, Iterable, Iterator, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from .capture import block_output
from .hooks import ForwardHooks, passes_spec
from .timesteps import Clock, find_timestep, shared_clock
from .tokens import TokenSelection, TokenSpec

if TYPE_CHECKING:
    from .bases import Basis, BasisFile
    from .episodes import Episode
    from .gains import GainsFile

#: A vector added at a block: [D] or [B, D], numpy or torch (None: no correction).
Correction = Any
#: The keys of a controller's vectors or bases: (layer, timestep value), a timestep of None meaning every
#: step of that layer, or a layer alone (the same).
Key = Union[int, Tuple[int, Optional[float]]]


class SteeringContext:
    """What a controller sees at one hooked module in one forward pass."""

    def __init__(self, layer: int, position: int, timestep: Optional[float], output: Any, tokens: TokenSelection,
                 pass_index: int = 0) -> None:
        self.pass_index = pass_index  # the forward pass of the step (0, 1, ...: CFG's calls in their order)
        self.layer = layer          # the real block index (as in the dump's /layers)
        self.position = position    # the module's position in the hooked list
        self.timestep = timestep    # the clock's timestep value, None outside any step
        self.output = output        # the block output [B, S, D] (do not modify it)
        self.tokens = tokens        # the TokenSelection the correction is added to
        self._pooled: Any = None

    @property
    def pooled(self) -> Any:
        """The mean of the block output over the selected tokens, [B, D] (computed on first use)."""
        if self._pooled is None:
            self._pooled = self.tokens.pool(self.output.detach())
        return self._pooled


class Controller:
    """Decides the correction added at a hooked module. Override correction(); reset() is called at
    the start of each rollout (Steering.rollout()) for controllers that keep state across steps."""

    def reset(self) -> None:
        pass

    def correction(self, context: SteeringContext) -> Correction:
        """A vector [D] or [B, D] (numpy or torch) to add to every selected token, or None."""
        raise NotImplementedError


class _Keyed:
    """Values by (layer, timestep); a timestep of None applies at every step of that layer."""

    def __init__(self, items: Iterable[Tuple[Tuple[Any, Any], Any]]) -> None:
        self.items: Dict[int, List[Tuple[Optional[float], Any]]] = {}
        for (layer, timestep), value in items:
            self.items.setdefault(int(layer), []).append((None if timestep is None else float(timestep), value))

    def get(self, layer: int, timestep: Optional[float]) -> Any:
        entries = self.items.get(int(layer), [])
        if timestep is not None:
            timed = [(t, v) for t, v in entries if t is not None]
            i = find_timestep([t for t, _ in timed], timestep)
            if i is not None:
                return timed[i][1]
        for t, v in entries:
            if t is None:
                return v
        return None


def _bases_for(bases: "BasisFile", perturbation: Optional[str], task: Optional[str], layers: Iterable[int],
               timesteps: Optional[Iterable[float]], model: Optional[str]) -> List[Tuple[int, float, "Basis"]]:
    """(layer, timestep, basis) for each layer (and each timestep, or every one the file holds)."""
    chosen: List[Tuple[int, float, "Basis"]] = []
    for layer in layers:
        if timesteps is None:
            found = bases.select(model=model, perturbation=perturbation, task=task, layer=layer)
            if not found:
                bases.get(model=model, perturbation=perturbation, task=task, layer=layer)  # raises, naming what exists
            steps = [b.timestep for b in found]
            if len(set(steps)) != len(steps):
                raise KeyError(f"{bases.path}: several bases for layer {layer} at one timestep: name the model or task")
            chosen += [(layer, b.timestep, b) for b in found]
        else:
            chosen += [(layer, t, bases.get(model=model, perturbation=perturbation, task=task, layer=layer, timestep=t))
                       for t in timesteps]
    return chosen


class ActAdd(Controller):
    """Adds gamma * a. vectors: {(layer, timestep): a} (timestep None: every step), or {layer: a}.

    Args:
        vectors: the ActAdd vectors a [D] by (layer, timestep) or by layer.
        gamma: the strength.

    Example:
        >>> import numpy as np
        >>> import wamsep
        >>> from wamsep.tinydit import TinyDiT, episodes
        >>> model = TinyDiT(seed=0)  # 6 blocks, D = 32, DDIM over 999, 749, 500, 250, 0
        >>> batch = episodes(model, 0, 4, seed=1, perturbation="noise")
        >>> def pooled(*controllers):  # the block outputs [N, L, T, D], pooled over the action tokens
        ...     with wamsep.Steering(model.blocks, list(controllers), tokens=model.action_tokens), \\
        ...          wamsep.Recorder(model.blocks, timesteps=model.timesteps, tokens=model.action_tokens,
        ...                          steered=True) as recorder:
        ...         with recorder.sample("neg", "task_0", "noise"):
        ...             actions = model.sample(batch, steps=recorder.steps(model.timesteps))
        ...     return recorder.sink.arrays("noise", "task_0", "neg")
        >>> moved = pooled(wamsep.ActAdd({2: np.full(32, 0.5)})) - pooled()  # a at block 2, every step
        >>> bool(np.abs(moved[:, 2, 0] - 0.5).max() < 1e-5), bool((moved[:, :2, 0] == 0).all())  # at the first step
        (True, True)
    """

    def __init__(self, vectors: Mapping[Key, Any], gamma: float = 1.0) -> None:
        self.gamma = float(gamma)
        # gamma * a once: the hook converts each correction array to a tensor once per device
        items = [((k if isinstance(k, tuple) else (k, None)), self.gamma * np.asarray(v, dtype=np.float64))
                 for k, v in vectors.items()]
        self.vectors = _Keyed(items)

    @classmethod
    def from_bases(cls, bases: "BasisFile", *, perturbation: Optional[str], task: Optional[str], layers: Iterable[int],
                   timesteps: Optional[Iterable[float]] = None, gamma: float = 1.0, model: Optional[str] = None) -> "ActAdd":
        """The ActAdd vectors of a BasisFile at these layers (real block indices) and timesteps
        (values; None: every timestep the file has a basis for).

        Raises:
            KeyError: no basis (or several) for one of them; the message says what the file holds.
        """
        return cls({(layer, t): b.actadd for layer, t, b in _bases_for(bases, perturbation, task, layers, timesteps, model)},
                   gamma)

    def correction(self, context: SteeringContext) -> Correction:
        return self.vectors.get(context.layer, context.timestep)


class SubspaceActAdd(Controller):
    """Adds gamma * V e^z = gamma * V V'a: ActAdd restricted to the basis' subspace.

    Args:
        bases_by_key: the bases (wamsep.bases.Basis) by (layer, timestep) or by layer.
        gamma: the strength.

    Example:
        >>> import numpy as np, wamsep
        >>> bases = wamsep.read_bases("noise_basis.h5")
        >>> subspace = wamsep.SubspaceActAdd.from_bases(bases, perturbation="noise", task="task_0", layers=[3])
        >>> b = bases.get(perturbation="noise", task="task_0", layer=3, timestep=999)
        >>> shift = subspace.shifts.get(3, 999.0)  # what it adds at block 3, t = 999
        >>> bool(np.allclose(shift, b.V @ (b.V.T @ b.actadd), atol=1e-6))  # the part of a inside span V
        True
    """

    def __init__(self, bases_by_key: Mapping[Key, "Basis"], gamma: float = 1.0) -> None:
        self.gamma = float(gamma)

        def shift(b: "Basis") -> np.ndarray:
            ez = b.ez if b.ez is not None else b.V.T.astype(np.float64) @ b.actadd
            return self.gamma * (b.V.astype(np.float64) @ np.asarray(ez, dtype=np.float64))

        self.shifts = _Keyed([((k if isinstance(k, tuple) else (k, None)), shift(b)) for k, b in bases_by_key.items()])

    @classmethod
    def from_bases(cls, bases: "BasisFile", *, perturbation: Optional[str], task: Optional[str], layers: Iterable[int],
                   timesteps: Optional[Iterable[float]] = None, gamma: float = 1.0,
                   model: Optional[str] = None) -> "SubspaceActAdd":
        """The subspace ActAdd of a BasisFile's bases at these layers and timesteps (as ActAdd.from_bases)."""
        return cls({(layer, t): b for layer, t, b in _bases_for(bases, perturbation, task, layers, timesteps, model)}, gamma)

    def correction(self, context: SteeringContext) -> Correction:
        return self.shifts.get(context.layer, context.timestep)


class SubspaceFeedback(Controller):
    """Moves each sample's coordinates z = V'x (x: its pooled activation) toward target: the
    correction is V u with u = gain (target - z), gain a number or a k x k matrix. With gain 1 the
    steered pooled activation has V'x = target exactly (V is orthonormal). target: a [k] vector, or
    a callable (basis, context) -> [k] (e.g. lambda b, c: b.V.T @ clean_mean)."""

    def __init__(self, bases_by_key: Mapping[Key, "Basis"], target: Any, gain: Any = 1.0) -> None:
        self.bases = _Keyed([((k if isinstance(k, tuple) else (k, None)), b) for k, b in bases_by_key.items()])
        self.target = target
        self.gain = gain

    @classmethod
    def from_bases(cls, bases: "BasisFile", *, perturbation: Optional[str], task: Optional[str], layers: Iterable[int],
                   target: Any, gain: Any = 1.0, timesteps: Optional[Iterable[float]] = None,
                   model: Optional[str] = None) -> "SubspaceFeedback":
        """The feedback law on a BasisFile's bases at these layers and timesteps (as ActAdd.from_bases)."""
        return cls({(layer, t): b for layer, t, b in _bases_for(bases, perturbation, task, layers, timesteps, model)},
                   target, gain)

    def correction(self, context: SteeringContext) -> Correction:
        import torch

        b = self.bases.get(context.layer, context.timestep)
        if b is None:
            return None
        V = torch.as_tensor(b.V, dtype=torch.float64, device=context.output.device)
        z = context.pooled.double() @ V                                   # [B, k]
        target = self.target(b, context) if callable(self.target) else self.target
        error = torch.as_tensor(np.asarray(target, dtype=np.float64), device=V.device) - z
        gain = torch.as_tensor(np.asarray(self.gain, dtype=np.float64), device=V.device)
        u = error * gain if gain.dim() == 0 else error @ gain.T            # [B, k]
        return u @ V.T                                                     # [B, D]


class WALQR(Controller):
    """WA-LQR with the gains of `wam-separability lqr` (README.md, "lqr"; docs/dynamics-format.md).

    Stage l is the output of block gains.layers[l]. In each forward pass the controller measures,
    at every stage, each sample's coordinates z_l = V_l' pool(x_l) (its own correction included;
    another controller's at the same block is not seen) and feature-tracking error
    alpha_l = beta*_l - v_l' z_l; at stage l + 1 it adds V_{l+1} delta u_l with
    delta u_l = K_{l,t,tau} alpha_l v_l (= -K delta z_l, delta z = -alpha v).
    Stage 0 is measured only; the hooks must cover every layer of the gains file, in order.

    The action chunk tau (which gain of the r(tau) schedule) is `controller.chunk`: 0 at the start,
    set it before each sampler call of an episode (`controller.chunk = tau`) or call
    `controller.next_chunk()` after each; `steering.rollout()` (reset()) clears the state of the
    forward pass and keeps tau. A timestep the gains file lacks is a KeyError, unless
    strict=False (such steps are left alone). `log`: when record=True, one entry per stage and
    forward pass: (chunk, timestep, layer, alpha [B], |u| [B]) as numpy arrays (|u| = 0 at stage 0).

    Args:
        bases: the `basis` output (a path or a BasisFile) the gains were made from.
        gains: the `lqr` output (a path or a GainsFile).
        chunk: tau to start with.
        strict: a timestep without gains is a KeyError (False: left alone).
        record: keep `log`.
        model: the model name to pick the bases by (a file of several models).

    Raises:
        ValueError: gains that do not match the bases (another basis file, d_z, v^z, the model),
            or of `lqr --control dynamics`.
        KeyError: (while steering) a timestep without gains (strict), a chunk past `lqr --chunks`.
        RuntimeError: (while steering) a stage reached before the one ahead of it.

    Example:
        >>> import wamsep
        >>> from wamsep.tinydit import TinyDiT, episodes
        >>> model = TinyDiT(seed=0)  # 6 blocks, D = 32, DDIM over 999, 749, 500, 250, 0
        >>> walqr = wamsep.WALQR("noise_basis.h5", "gains.h5", record=True)  # `basis` and `lqr --chunks 3` outputs
        >>> walqr.layers, walqr.gains.chunks
        ([0, 1, 2, 3, 4, 5], 3)
        >>> with wamsep.Steering(model.blocks, walqr, tokens=model.action_tokens) as steering:
        ...     with steering.episode():
        ...         for call in range(3):  # one episode of three sampler calls: tau = 0, 1, 2
        ...             actions = model.sample(episodes(model, 0, 4, seed=call), steps=steering.steps(model.timesteps))
        >>> sorted({chunk for chunk, *_ in walqr.log})
        [0, 1, 2]
    """

    def __init__(self, bases: Union["BasisFile", str, "os.PathLike[str]"], gains: Union["GainsFile", str, "os.PathLike[str]"], *,
                 chunk: int = 0, strict: bool = True, record: bool = False, model: Optional[str] = None) -> None:
        from .bases import BasisFile, read_bases
        from .gains import GainsFile, read_gains

        self.bases = bases if isinstance(bases, BasisFile) else read_bases(bases)
        self.gains = gains if isinstance(gains, GainsFile) else read_gains(gains)
        g = self.gains
        if g.control != "subspace":
            raise ValueError(f"{g.path}: gains of `lqr --control {g.control}`: the runtime applies u = V_(l+1) delta u "
                             "(B~ = I, `--control subspace`) only")
        self.layers = [int(x) for x in g.layers]
        if len(set(self.layers)) != len(self.layers):
            raise ValueError(f"{g.path}: /layers {self.layers} repeats a layer")
        self._stage = {layer: l for l, layer in enumerate(self.layers)}
        self.V = [[self._matching_basis(t, l, model).V.astype(np.float64) for l in range(len(self.layers))]
                  for t in range(len(g.timesteps))]
        self.strict = bool(strict)
        self.record = bool(record)
        self.log: List[Tuple[int, float, int, np.ndarray, np.ndarray]] = []
        self._tensors: Dict[Tuple[Any, Any], Any] = {}
        self._state: Dict[int, Tuple[int, Any]] = {}
        self.chunk = chunk

    @classmethod
    def from_files(cls, basis_path: Union[str, "os.PathLike[str]"], gains_path: Union[str, "os.PathLike[str]"],
                   **options: Any) -> "WALQR":
        """The controller of a `basis` output and the `lqr` output made from it."""
        return cls(basis_path, gains_path, **options)

    def _matching_basis(self, t: int, l: int, model: Optional[str]) -> "Basis":
        """The basis of stage l at timestep t, checked against what the gains file says it was made from."""
        g, bases = self.gains, self.bases
        layer, timestep = self.layers[l], float(g.timesteps[t])
        mismatch = f"{g.path} does not match {bases.path}"
        try:
            b = bases.get(model=model, perturbation=g.perturbation or None, task=g.task or None, layer=layer, timestep=timestep)
        except KeyError as error:
            raise ValueError(f"{mismatch}: the gains' stage layer {layer}, timestep {timestep:g} "
                             f"(perturbation {g.perturbation!r}, task {g.task!r}): {error.args[0]}") from None
        where = f"layer {layer}, timestep {timestep:g} ({b.path})"
        if g.model and b.model and g.model != b.model:
            raise ValueError(f"{mismatch}: the gains are for model {g.model!r}, the basis at {where} for {b.model!r}")
        if g.basis_path is not None and g.basis_path[t][l] != b.path:
            raise ValueError(f"{mismatch}: the gains' basis at {where} is {g.basis_path[t][l]}")
        if b.k != g.dz:
            raise ValueError(f"{mismatch}: d_z = {g.dz} in the gains, k = {b.k} in the basis at {where}")
        if not np.isfinite(np.asarray(b.V, dtype=np.float64)).all():
            raise ValueError(f"{bases.path}: {b.path}/V holds a value that is not finite")
        if not np.isfinite(g.K).all() or not np.isfinite(g.vz).all() or not np.isfinite(g.beta_target).all():
            raise ValueError(f"{g.path}: /K, /vz or /beta_target holds a value that is not finite")
        # Written so that a NaN fails it (a comparison with NaN is false).
        if b.vz is None or not np.abs(np.asarray(b.vz, dtype=np.float64) - g.vz[t, l]).max() <= 1e-6:
            raise ValueError(f"{mismatch}: v^z of the basis at {where} differs from the gains' /vz (another basis file?)")
        return b

    # -- the action chunk
    @property
    def chunk(self) -> int:
        """The action chunk tau whose gains apply (0 .. the file's chunks - 1)."""
        return self._chunk

    @chunk.setter
    def chunk(self, tau: int) -> None:
        if isinstance(tau, bool) or int(tau) != tau or not 0 <= int(tau) < self.gains.chunks:
            raise KeyError(f"{self.gains.path}: no gains for action chunk {tau!r}: the file holds chunks "
                           f"0 .. {self.gains.chunks - 1} (lqr --chunks)")
        self._chunk = int(tau)
        self._state = {}

    def next_chunk(self) -> None:
        """The next action chunk (after a sampler call): a KeyError past the file's last chunk."""
        self.chunk = self._chunk + 1

    def reset(self) -> None:
        self._state = {}

    # -- the hook
    def _tensor(self, key: Tuple[Any, ...], value: Any, device: Any) -> Any:
        cached = self._tensors.get((key, device))
        if cached is None:
            import torch

            cached = torch.as_tensor(value, dtype=torch.float64, device=device)
            self._tensors[(key, device)] = cached
        return cached

    def correction(self, context: SteeringContext) -> Correction:
        l = self._stage.get(int(context.layer))
        if l is None:
            return None
        g = self.gains
        if context.timestep is None:
            raise RuntimeError(f"layer {context.layer}: a forward pass outside any timestep; WA-LQR's gains are per "
                               "timestep (run each sampler step inside steering.timestep(t), or steering.steps(schedule))")
        t = find_timestep(g.timesteps.tolist(), context.timestep)
        if t is None:
            self._state = {}
            if self.strict:
                raise KeyError(f"{g.path}: no gains at timestep {context.timestep:g}: the file holds "
                               f"{[float(x) for x in g.timesteps]} (WALQR(..., strict=False) leaves other steps alone)")
            return None
        device = context.output.device
        V = self._tensor(("V", t, l), self.V[t][l], device)
        z = context.pooled.double() @ V                                        # [B, k]
        u = None
        if l > 0:
            previous = self._state.get(l - 1)
            if previous is None or previous[0] != t:
                raise RuntimeError(f"layer {context.layer} at timestep {context.timestep:g}: stage {l - 1} (layer "
                                   f"{self.layers[l - 1]}) was not measured before it in this forward pass: hook every "
                                   f"layer of {g.path} ({self.layers}), in order")
            alpha = previous[1]
            Kv = self._tensor(("Kv", t, self._chunk, l - 1), g.K[t, self._chunk, l - 1] @ g.vz[t, l - 1], device)
            du = alpha[:, None] * Kv[None, :]                                  # [B, k]
            z = z + du                                                         # V' V = I: the steered state
            u = du @ V.T                                                       # [B, D]
        vz = self._tensor(("vz", t, l), g.vz[t, l], device)
        alpha = g.beta_target[t, l] - z @ vz                                   # [B]
        if l == 0:
            self._state = {}  # a new forward pass
        self._state[l] = (t, alpha)
        if self.record:
            norm = u.norm(dim=1) if u is not None else alpha.new_zeros(alpha.shape)
            self.log.append((self._chunk, float(g.timesteps[t]), int(context.layer), alpha.cpu().numpy(), norm.cpu().numpy()))
        return u


class Steering(ForwardHooks):
    """Forward hooks on `modules` that add the controller's correction to the selected tokens.

    Args:
        modules: the blocks, in the order of `layers`.
        controller: a Controller (any object with correction(context)), or a list of them (their
            corrections add up).
        layers: the real block index of each module (default 0 .. len - 1).
        tokens: the tokens the correction is added to (as for Recorder; default all).
        clock: the Clock of the steps (default: the shared one, as every Recorder's); forward
            passes outside any step see context.timestep = None.
        passes: which forward passes of a step are steered: "all" (default) or a pass index / list
            of them (classifier-free guidance: 0 is the model's first call in the step).
        channels_first: the block outputs are [B, D, S] (a 1-D U-Net's [B, C, T]), as for Recorder.

    Raises:
        TypeError: `modules` is not a list of torch modules, or a controller has no correction().
        ValueError: layers that do not fit the modules, a bad `passes`; (while steering) a
            correction whose shape is neither [D] nor [B, D].

    Example:
        >>> import wamsep
        >>> from wamsep.tinydit import TinyDiT, episodes
        >>> model = TinyDiT(seed=0)  # 6 blocks, D = 32, DDIM over 999, 749, 500, 250, 0
        >>> bases = wamsep.read_bases("noise_basis.h5")  # `wam-separability basis noise.h5 -k 4 -o noise_basis.h5`
        >>> actadd = wamsep.ActAdd.from_bases(bases, perturbation="noise", task="task_0", layers=[3])
        >>> with wamsep.Steering(model.blocks, actadd, tokens=model.action_tokens) as steering:
        ...     actions = model.sample(episodes(model, 0, 4, seed=1, perturbation="noise"),
        ...                            steps=steering.steps(model.timesteps))
        >>> tuple(actions.shape)  # the steered action chunk [B, A, action_dim]
        (4, 4, 7)
    """

    _what = "steering hooks"

    def __init__(self, modules: Iterable[Any], controller: Any, *, layers: Optional[Iterable[int]] = None,
                 tokens: Union[TokenSelection, TokenSpec] = None, clock: Optional[Clock] = None,
                 passes: Any = "all", channels_first: bool = False) -> None:
        import torch

        self.modules = list(modules)
        if not self.modules or not all(isinstance(m, torch.nn.Module) for m in self.modules):
            raise TypeError("modules: expected a non-empty list of torch.nn.Module")
        self.layers = [int(x) for x in (layers if layers is not None else range(len(self.modules)))]
        if len(self.layers) != len(self.modules):
            raise ValueError(f"layers: {len(self.layers)} layer indices for {len(self.modules)} modules")
        self.controllers = list(controller) if isinstance(controller, (list, tuple)) else [controller]
        for c in self.controllers:
            if not callable(getattr(c, "correction", None)):
                raise TypeError(f"controller: {type(c).__name__} has no correction(context) method")
        self.tokens = tokens if isinstance(tokens, TokenSelection) else TokenSelection(tokens)
        self.clock = clock if clock is not None else shared_clock()
        self.passes = passes_spec("passes", passes)
        self.channels_first = bool(channels_first)
        self._handles: List[Any] = []
        self._tensors: Dict[int, Tuple[Any, Dict[Tuple[Any, Any], Any]]] = {}  # id of a numpy correction -> {(device, dtype): tensor}

    def timestep(self, t: Any) -> "contextlib.AbstractContextManager[float]":
        """Context: forward passes inside it belong to timestep t (see Clock.timestep)."""
        return self.clock.timestep(t)

    def steps(self, timesteps: Iterable[Any]) -> Iterator[Any]:
        """Wraps a sampler loop: each loop body runs inside timestep(t) (see Clock.steps)."""
        return self.clock.steps(timesteps)

    def rollout(self) -> None:
        """Starts a rollout: resets every controller (their state across denoising steps)."""
        for c in self.controllers:
            if hasattr(c, "reset"):
                c.reset()

    def episode(self, *, first_timestep: Optional[float] = None) -> "Episode":
        """Context for one episode of several sampler calls (action chunks): see wamsep.episodes.Episode.

        At its start every controller is reset and a WALQR's chunk set to 0; each later sampler
        call sets the chunk to tau = 1, 2, ... and resets the controllers' state.

        Args:
            first_timestep: the step value that starts each sampler call (default: the first one seen).

        Returns:
            The Episode (a context manager): `.calls` counts the sampler calls, `.chunk` is tau.

        Raises:
            KeyError: (during the episode) a sampler call past the gains' chunks (`lqr --chunks`).

        Example:
            >>> import wamsep
            >>> from wamsep.tinydit import TinyDiT, episodes
            >>> model = TinyDiT(seed=0)  # 6 blocks, D = 32, DDIM over 999, 749, 500, 250, 0
            >>> walqr = wamsep.WALQR("noise_basis.h5", "gains.h5")  # `basis` and `lqr --chunks 3` outputs
            >>> with wamsep.ForwardTimesteps(model, "t"), \\
            ...      wamsep.Steering(model.blocks, walqr, tokens=model.action_tokens) as steering:
            ...     with steering.episode() as episode:
            ...         for call in range(3):  # three sampler calls, the model's own loop: tau = 0, 1, 2
            ...             actions = model.sample(episodes(model, 0, 4, seed=call))
            >>> episode.calls, walqr.chunk
            (3, 2)
        """
        from .episodes import Episode

        return Episode(self.controllers, self.clock, first_timestep=first_timestep)


    def _as_tensor(self, correction: Any, like: Any) -> Any:
        import torch

        if isinstance(correction, torch.Tensor):
            return correction.to(device=like.device, dtype=like.dtype)
        key = (like.device, like.dtype)
        cached = self._tensors.get(id(correction))
        if cached is None or cached[0] is not correction:
            if len(self._tensors) > 256:  # a controller that makes new arrays each call: keep no history
                self._tensors.clear()
            cached = (correction, {})
            self._tensors[id(correction)] = cached
        if key not in cached[1]:
            cached[1][key] = torch.as_tensor(np.asarray(correction), device=like.device).to(like.dtype)
        return cached[1][key]

    def _hook(self, position: int) -> Callable[[Any, Any, Any], Any]:
        def hook(module: Any, inputs: Any, output: Any) -> Any:
            index = self._pass(position)
            if self.passes is not None and index not in self.passes:
                return None
            hidden = block_output(output)
            if self.channels_first:
                hidden = hidden.transpose(1, 2)
            context = SteeringContext(self.layers[position], position, self.clock.current, hidden, self.tokens, index)
            total = None
            for controller in self.controllers:
                c = controller.correction(context)
                if c is None:
                    continue
                c = self._as_tensor(c, hidden)
                if c.shape[-1] != hidden.shape[-1] or c.dim() not in (1, 2) or (c.dim() == 2 and c.shape[0] != hidden.shape[0]):
                    raise ValueError(f"layer {self.layers[position]}: a correction of shape {tuple(c.shape)} for a block "
                                     f"output of {tuple(hidden.shape)}; expected [D] or [B, D]")
                total = c if total is None else total + c
            if total is None:
                return None
            steered = self.tokens.add(hidden, total)
            if self.channels_first:
                steered = steered.transpose(1, 2)
            if isinstance(output, tuple):
                return (steered,) + tuple(output[1:])
            if isinstance(output, list):
                return [steered] + list(output[1:])
            return steered

        return hook
