"""Trajectory: a real sampler run's block outputs and block arguments per step, and the stage maps
of WA-LQR's latent dynamics made from them, for any block sequence (wamsep.dynamics).

    with wamsep.ForwardTimesteps(model, "t"), wamsep.Trajectory(model.blocks) as trajectory:
        model.sample(batch)                                  # the model's own loop
    for step, t in enumerate(trajectory.timesteps):
        A, z = wamsep.latent_jacobians(trajectory.stage_map(step, layers), trajectory.states(step, layers),
                                       V[step], tokens)

While attached, each call of a block at a step of the clock (pass 0 by default: the conditional
call of classifier-free guidance) keeps its output (the tensor, or a tuple's first element) and the
arguments it was called with after the first (conditioning, memory, keyword arguments), detached.
`stage_map(step, layers)(l, x)` runs the blocks after block layers[l] up to block layers[l + 1] on
x with those arguments, so a model with cross-attention or FiLM needs no closure written by hand.
Block positions are positions in the hooked list (block i of model.blocks is position i).
"""
from __future__ import annotations

from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

from .capture import block_output
from .timesteps import Clock, same_timestep, shared_clock


def _detached(value: Any) -> Any:
    if hasattr(value, "detach"):
        return value.detach()
    if isinstance(value, tuple):
        return tuple(_detached(v) for v in value)
    if isinstance(value, list):
        return [_detached(v) for v in value]
    if isinstance(value, dict):
        return {k: _detached(v) for k, v in value.items()}
    return value


class Trajectory:
    """Keeps each block's output and arguments per step of one sampler run.

    Args:
        blocks: the block sequence (torch modules), called in this order by the model.
        clock: the clock of the steps (default: the shared one).
        passes: the pass of each step kept (default 0).

    Attributes:
        timesteps: the step values in the order they ran.

    Raises:
        TypeError: `blocks` is empty or holds something other than torch modules.

    Example:
        >>> import wamsep
        >>> from wamsep.tinydit import TinyDiT, episodes
        >>> model = TinyDiT(seed=0)  # 6 blocks, D = 32, DDIM over 999, 749, 500, 250, 0
        >>> with wamsep.ForwardTimesteps(model, "t"), wamsep.Trajectory(model.blocks) as trajectory:
        ...     actions = model.sample(episodes(model, 0, 4, seed=3))  # the model's own loop
        >>> trajectory.timesteps
        [999.0, 749.0, 500.0, 250.0, 0.0]
        >>> [tuple(x.shape) for x in trajectory.states(0, [1, 4])]  # blocks 1 and 4 at t = 999: [B, S, D]
        [(4, 21, 32), (4, 21, 32)]
    """

    def __init__(self, blocks: Sequence[Any], *, clock: Optional[Clock] = None, passes: int = 0) -> None:
        import torch

        self.blocks = list(blocks)
        if not self.blocks or not all(isinstance(m, torch.nn.Module) for m in self.blocks):
            raise TypeError("blocks: expected a non-empty list of torch.nn.Module")
        self.clock = clock if clock is not None else shared_clock()
        self.passes = int(passes)
        self.timesteps: List[float] = []
        self._steps: List[Dict[int, Tuple[tuple, dict, Any]]] = []
        self._serial: List[int] = []
        self._calls: Dict[int, Tuple[int, int]] = {}
        self._saved: Optional[List[Tuple[bool, Any]]] = None
        self._replaying = False

    def _record(self, position: int, args: tuple, kwargs: dict, output: Any) -> None:
        t = self.clock.current
        if t is None or self._replaying:
            return
        step = self.clock.step
        last = self._calls.get(position)
        index = last[1] + 1 if last is not None and last[0] == step else 0
        self._calls[position] = (step, index)
        if index != self.passes:
            return
        if not self._serial or self._serial[-1] != step:
            self._serial.append(step)
            self.timesteps.append(t)
            self._steps.append({})
        self._steps[-1][position] = (_detached(args[1:]), _detached(kwargs), block_output(output).detach())

    def attach(self) -> "Trajectory":
        """Wraps each block's forward (restored by detach)."""
        if self._saved is not None:
            raise RuntimeError("the trajectory is attached already")
        self._saved = []
        for position, block in enumerate(self.blocks):
            original = block.forward
            self._saved.append(("forward" in vars(block), original))

            def forward(*args: Any, _original: Any = original, _position: int = position, **kwargs: Any) -> Any:
                output = _original(*args, **kwargs)
                self._record(_position, args, kwargs, output)
                return output

            block.forward = forward
        return self

    def detach(self) -> None:
        """Restores the blocks' forward."""
        if self._saved is None:
            return
        for block, (had_own, original) in zip(self.blocks, self._saved):
            if had_own:
                block.forward = original
            else:
                del block.forward
        self._saved = None

    def __enter__(self) -> "Trajectory":
        return self.attach()

    def __exit__(self, *exc: Any) -> None:
        self.detach()

    def _step(self, step: int) -> Dict[int, Tuple[tuple, dict, Any]]:
        if not 0 <= step < len(self._steps):
            raise IndexError(f"step {step}: the trajectory holds {len(self._steps)} steps")
        return self._steps[step]

    def _entry(self, step: int, position: int) -> Tuple[tuple, dict, Any]:
        entries = self._step(step)
        if position not in entries:
            raise KeyError(f"block {position} did not run at step {step} (timestep {self.timesteps[step]:g}) of the trajectory")
        return entries[position]

    def step_of(self, timestep: float) -> int:
        """The index of a timestep value among `timesteps` (a KeyError if it did not run)."""
        for i, t in enumerate(self.timesteps):
            if same_timestep(float(timestep), t):
                return i
        raise KeyError(f"timestep {timestep:g}: the trajectory holds {self.timesteps}")

    def states(self, step: int, layers: Sequence[int]) -> List[Any]:
        """The outputs [B, S, D] of the blocks at these positions at this step (latent_jacobians' states)."""
        return [self._entry(step, int(layer))[2] for layer in layers]

    def stage_map(self, step: int, layers: Sequence[int]) -> Callable[[int, Any], Any]:
        """stage_map(l, x) for wamsep.dynamics: the blocks after layers[l] up to layers[l + 1] applied
        to x, each with the arguments it had at this step of the run.

        Args:
            step: the step's index in `timesteps` (step_of(value) finds it).
            layers: increasing block positions, the stages.

        Returns:
            stage_map(l, x): x [B, S, D] through the blocks after layers[l] up to layers[l + 1].

        Raises:
            ValueError: layers that do not increase.
            KeyError: a step or block that did not run.

        Example:
            >>> import torch
            >>> import wamsep
            >>> from wamsep.tinydit import TinyDiT, episodes
            >>> model = TinyDiT(seed=0)  # 6 blocks, D = 32, DDIM over 999, 749, 500, 250, 0
            >>> with wamsep.ForwardTimesteps(model, "t"), wamsep.Trajectory(model.blocks) as trajectory:
            ...     actions = model.sample(episodes(model, 0, 4, seed=3))  # the model's own loop
            >>> stage_map, states = trajectory.stage_map(0, [1, 4]), trajectory.states(0, [1, 4])
            >>> torch.allclose(stage_map(0, states[0]), states[1], atol=1e-6)  # blocks 2, 3, 4 with the run's conditioning
            True
        """
        layers = [int(x) for x in layers]
        if any(b <= a for a, b in zip(layers, layers[1:])):
            raise ValueError(f"layers: expected increasing block positions, got {layers}")
        entries = [{p: self._entry(step, p)[:2] for p in range(a + 1, b + 1)} for a, b in zip(layers, layers[1:])]

        def apply(l: int, x: Any) -> Any:
            self._replaying = True
            try:
                for position, (args, kwargs) in entries[l].items():
                    x = block_output(self.blocks[position](x, *args, **kwargs))
            finally:
                self._replaying = False
            return x

        return apply
