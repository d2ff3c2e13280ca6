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

A feedback controller such as WA-LQR (per step a gain from a Riccati recursion, a state carried
over the denoising steps) is a Controller subclass: correction(context) returns V u for its u, and
reset() starts a rollout (Steering.rollout() calls it). Several controllers: Steering(modules,
[c1, c2]) adds their corrections.

Hooks run in the order they were registered: enter Steering before a Recorder on the same modules
and the recorder sees the steered outputs.
"""
import contextlib

import numpy as np

from .capture import block_output
from .hooks import ForwardHooks
from .timesteps import Clock, find_timestep
from .tokens import TokenSelection


class SteeringContext:
    """What a controller sees at one hooked module in one forward pass."""

    def __init__(self, layer, position, timestep, output, tokens):
        self.layer = layer          # the real block index (as in the dump's /layers)
        self.position = position    # the module's position in the hooked list
        self.timestep = timestep    # the clock's timestep value, None outside any step
        self.output = output        # the block output [B, S, D] (do not modify it)
        self.tokens = tokens        # the TokenSelection the correction is added to
        self._pooled = None

    @property
    def pooled(self):
        """The mean of the block output over the selected tokens, [B, D] (computed on first use)."""
        if self._pooled is None:
            self._pooled = self.tokens.pool(self.output.detach())
        return self._pooled


class Controller:
    """Decides the correction added at a hooked module. Override correction(); reset() is called at
    the start of each rollout (Steering.rollout()) for controllers that keep state across steps."""

    def reset(self):
        pass

    def correction(self, context):
        """A vector [D] or [B, D] (numpy or torch) to add to every selected token, or None."""
        raise NotImplementedError


class _Keyed:
    """Values by (layer, timestep); a timestep of None applies at every step of that layer."""

    def __init__(self, items):
        self.items = {}
        for (layer, timestep), value in items:
            self.items.setdefault(int(layer), []).append((None if timestep is None else float(timestep), value))

    def get(self, layer, timestep):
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


def _bases_for(bases, perturbation, task, layers, timesteps, model):
    """(layer, timestep, basis) for each layer (and each timestep, or every one the file holds)."""
    chosen = []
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
    """Adds gamma * a. vectors: {(layer, timestep): a} (timestep None: every step), or {layer: a}."""

    def __init__(self, vectors, gamma=1.0):
        self.gamma = float(gamma)
        # gamma * a once: the hook converts each correction array to a tensor once per device
        items = [((k if isinstance(k, tuple) else (k, None)), self.gamma * np.asarray(v, dtype=np.float64))
                 for k, v in vectors.items()]
        self.vectors = _Keyed(items)

    @classmethod
    def from_bases(cls, bases, *, perturbation, task, layers, timesteps=None, gamma=1.0, model=None):
        """The ActAdd vectors of a BasisFile at these layers (real block indices) and timesteps
        (values; None: every timestep the file has a basis for)."""
        return cls({(layer, t): b.actadd for layer, t, b in _bases_for(bases, perturbation, task, layers, timesteps, model)},
                   gamma)

    def correction(self, context):
        return self.vectors.get(context.layer, context.timestep)


class SubspaceActAdd(Controller):
    """Adds gamma * V e^z = gamma * V V'a: ActAdd restricted to the basis' subspace."""

    def __init__(self, bases_by_key, gamma=1.0):
        self.gamma = float(gamma)

        def shift(b):
            ez = b.ez if b.ez is not None else b.V.T.astype(np.float64) @ b.actadd
            return self.gamma * (b.V.astype(np.float64) @ np.asarray(ez, dtype=np.float64))

        self.shifts = _Keyed([((k if isinstance(k, tuple) else (k, None)), shift(b)) for k, b in bases_by_key.items()])

    @classmethod
    def from_bases(cls, bases, *, perturbation, task, layers, timesteps=None, gamma=1.0, model=None):
        return cls({(layer, t): b for layer, t, b in _bases_for(bases, perturbation, task, layers, timesteps, model)}, gamma)

    def correction(self, context):
        return self.shifts.get(context.layer, context.timestep)


class SubspaceFeedback(Controller):
    """Moves each sample's coordinates z = V'x (x: its pooled activation) toward target: the
    correction is V u with u = gain (target - z), gain a number or a k x k matrix. With gain 1 the
    steered pooled activation has V'x = target exactly (V is orthonormal). target: a [k] vector, or
    a callable (basis, context) -> [k] (e.g. lambda b, c: b.V.T @ clean_mean)."""

    def __init__(self, bases_by_key, target, gain=1.0):
        self.bases = _Keyed([((k if isinstance(k, tuple) else (k, None)), b) for k, b in bases_by_key.items()])
        self.target = target
        self.gain = gain

    @classmethod
    def from_bases(cls, bases, *, perturbation, task, layers, target, gain=1.0, timesteps=None, model=None):
        return cls({(layer, t): b for layer, t, b in _bases_for(bases, perturbation, task, layers, timesteps, model)},
                   target, gain)

    def correction(self, context):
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


class Steering(ForwardHooks):
    """Forward hooks on `modules` (in the order of `layers`, default 0 .. len - 1) that add the
    controller's correction to the selected tokens (tokens: as for Recorder; default all).
    controller: a Controller, or a list of them (their corrections add up). clock: a Clock shared
    with a Recorder (default: a new one); steps outside any timestep see context.timestep = None."""

    _what = "steering hooks"

    def __init__(self, modules, controller, *, layers=None, tokens=None, clock=None):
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
        self.clock = clock if clock is not None else Clock()
        self._handles = []
        self._tensors = {}  # id of a numpy correction -> {(device, dtype): tensor}

    def timestep(self, t):
        return self.clock.timestep(t)

    def steps(self, timesteps):
        return self.clock.steps(timesteps)

    def rollout(self):
        """Starts a rollout: resets every controller (their state across denoising steps)."""
        for c in self.controllers:
            if hasattr(c, "reset"):
                c.reset()


    def _as_tensor(self, correction, like):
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

    def _hook(self, position):
        def hook(module, inputs, output):
            hidden = block_output(output)
            context = SteeringContext(self.layers[position], position, self.clock.current, hidden, self.tokens)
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
            if isinstance(output, tuple):
                return (steered,) + tuple(output[1:])
            if isinstance(output, list):
                return [steered] + list(output[1:])
            return steered

        return hook
