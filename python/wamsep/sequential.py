"""ActAdd vectors for several layers that do not stack: each measured on activations already steered
at the earlier layers and steps (issue 29, item 4).

    vectors = wamsep.sequential_vectors(model, clean, perturbed, layers=[1, 3])
    actadd = wamsep.ActAdd(vectors)           # gamma = 1: the perturbed mean lands on the clean one at every
                                              # steered (layer, timestep), on these pairs
Vectors measured each on unsteered activations (the `basis` command's ActAdd a at each layer) stack
when applied together: the shift added at layer l1 reaches l2 through the residual stream, and l2's
own vector, which already undoes the whole gap there, adds to it, so at gamma = 1 the mean at l2
overshoots (by about the gap, in a residual network whose blocks pass a shift on).

Here the hook points run in the sampler's order (timestep by timestep, layer by layer within a
forward pass), and at each steered (layer, timestep) the vector is
    a = mean over the clean inputs (unsteered) - mean over the perturbed inputs as they arrive there,
the latter with gamma times every earlier point's vector already applied: one pass over the perturbed
batch measures them all (the correction of each point is known when the point is reached), and a
rerun with ActAdd(vectors, gamma) reproduces that pass. At gamma = 1 the steered perturbed mean then
equals the clean mean at every steered point exactly, up to rounding, whatever the blocks do between
them; on other inputs than these pairs it holds as well as the mean contrast transfers.
Means are over `tokens` (default: the model's action_tokens) pooled per sample, as Recorder pools.
"""
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence, Set, Tuple

import numpy as np

from .steering import Controller, Steering, SteeringContext


class _Means(Controller):
    """Records the batch mean of the pooled activation at each hooked (layer, timestep); corrects nothing."""

    def __init__(self, layers: Iterable[int]) -> None:
        self.layers: Set[int] = set(layers)
        self.means: Dict[Tuple[int, Optional[float]], np.ndarray] = {}

    def correction(self, context: SteeringContext) -> None:
        if context.layer in self.layers:
            key = (int(context.layer), context.timestep)
            if key in self.means:
                raise RuntimeError(f"layer {context.layer} ran twice at timestep {context.timestep} in one sampler run")
            self.means[key] = context.pooled.double().mean(0).cpu().numpy()
        return None


class _Sequential(Controller):
    def __init__(self, clean_means: Dict[Tuple[int, Optional[float]], np.ndarray], layers: Iterable[int],
                 timesteps: Optional[List[float]], gamma: float) -> None:
        self.clean, self.layers, self.timesteps, self.gamma = clean_means, set(layers), timesteps, gamma
        self.vectors: Dict[Tuple[int, Optional[float]], np.ndarray] = {}

    def _steered(self, timestep: Optional[float]) -> bool:
        if self.timesteps is None:
            return True
        from .timesteps import find_timestep

        return timestep is not None and find_timestep(self.timesteps, timestep) is not None

    def correction(self, context: SteeringContext) -> Optional[np.ndarray]:
        if context.layer not in self.layers or not self._steered(context.timestep):
            return None
        key = (int(context.layer), context.timestep)
        if key not in self.clean:
            raise RuntimeError(f"layer {context.layer} at timestep {context.timestep}: the clean run did not reach it")
        if key in self.vectors:
            raise RuntimeError(f"layer {context.layer} ran twice at timestep {context.timestep} in one sampler run")
        a = self.clean[key] - context.pooled.double().mean(0).cpu().numpy()
        self.vectors[key] = a
        return self.gamma * a


def sequential_vectors(model: Any, clean: Any, perturbed: Any, layers: Iterable[int], *, modules: Optional[Iterable[Any]] = None,
                       module_layers: Optional[Iterable[int]] = None, tokens: Any = None,
                       timesteps: Optional[Iterable[float]] = None, steer_timesteps: Optional[Iterable[float]] = None,
                       sample: Optional[Callable[[Any, Any], Any]] = None,
                       gamma: float = 1.0) -> Dict[Tuple[int, Optional[float]], np.ndarray]:
    """{(layer, timestep): a [D] float64} for ActAdd(vectors, gamma) at `layers` (the module docstring).

    model: its `blocks` (default modules), `action_tokens` (default tokens), `timesteps` (the
    schedule) and `sample(inputs, steps=)` (default sampler). clean, perturbed: paired input batches
    (the same sampler noise). layers: the steered layers (real indices; module_layers gives each
    module's, default 0 .. len - 1). steer_timesteps: the steered steps (default every step).
    sample(inputs, steps) -> actions, as for action_reach. gamma: the strength the vectors are
    measured under (use the same in ActAdd).

    Returns:
        {(layer, timestep): a [D] float64}, for wamsep.ActAdd(vectors, gamma).

    Raises:
        ValueError: a layer the hooked modules do not have, or no steered point reached.
        RuntimeError: a layer that runs twice at one timestep in a sampler run.

    Example:
        >>> import wamsep
        >>> from wamsep.tinydit import TinyDiT, episodes
        >>> model = TinyDiT(seed=0)  # 6 blocks, D = 32, DDIM over 999, 749, 500, 250, 0
        >>> clean, perturbed = (episodes(model, 0, 16, seed=1, perturbation=p) for p in (None, "camera"))  # pairs
        >>> vectors = wamsep.sequential_vectors(model, clean, perturbed, layers=[1, 3])
        >>> len(vectors), vectors[3, 999.0].shape  # 2 layers x 5 steps
        (10, (32,))
        >>> actadd = wamsep.ActAdd(vectors)  # block 3's vectors measured with block 1's applied
    """
    import torch

    modules = list(model.blocks if modules is None else modules)
    tokens = getattr(model, "action_tokens", None) if tokens is None else tokens
    schedule = list(model.timesteps if timesteps is None else timesteps)
    run = sample if sample is not None else (lambda inputs, steps: model.sample(inputs, steps=steps))
    layers = [int(x) for x in layers]
    known = [int(x) for x in (module_layers if module_layers is not None else range(len(modules)))]
    missing = [x for x in layers if x not in known]
    if missing:
        raise ValueError(f"layers: {missing} not among the hooked modules' layers {known}")
    steps = None if steer_timesteps is None else [float(t) for t in steer_timesteps]

    means = _Means(layers)
    with torch.no_grad(), Steering(modules, means, layers=known, tokens=tokens) as hooks:
        run(clean, hooks.steps(schedule))
    measure = _Sequential(means.means, layers, steps, float(gamma))
    with torch.no_grad(), Steering(modules, measure, layers=known, tokens=tokens) as hooks:
        run(perturbed, hooks.steps(schedule))
    if not measure.vectors:
        raise ValueError(f"no steered point was reached: layers {layers}, timesteps {steps} (the schedule: {schedule})")
    return measure.vectors
