"""Clock: which denoising step a forward pass belongs to, for the hooks of a Recorder or Steering.

A hook sees a block's output, not the sampler's state, so the sampler loop says which step it is in:
`with clock.timestep(t): model(...)`, or `for t in clock.steps(schedule): ...` around the loop
body. Hooks read `clock.current`. A Recorder and a Steering given the same clock share the steps.
"""
import contextlib
import math

# Timesteps are matched by value within this relative tolerance (the CLI's kTimestepTolerance):
# a float32 timestep stored as float64 matches the sampler's value.
TIMESTEP_TOLERANCE = 1e-6


def timestep_value(t):
    """A timestep as a float: a Python or numpy number, or a tensor / array whose values are all
    equal (a sampler's per-sample timestep tensor); anything else is a ValueError."""
    if hasattr(t, "detach"):  # a torch tensor, without importing torch here
        t = t.detach().cpu().numpy()
    if hasattr(t, "shape") and getattr(t, "ndim", 0) > 0:
        flat = t.reshape(-1)
        if flat.size == 0 or (flat != flat[0]).any():
            raise ValueError(f"timestep: expected one value, got an array of {flat.size} different values")
        t = flat[0]
    value = float(t)
    if not math.isfinite(value):
        raise ValueError(f"timestep: expected a finite value, got {value}")
    return value


def find_timestep(values, t):
    """The position of t in values (matched within TIMESTEP_TOLERANCE, an exact match first), or None."""
    best = None
    for i, v in enumerate(values):
        if v == t:
            return i
        if abs(v - t) <= TIMESTEP_TOLERANCE * max(abs(v), abs(t)) and best is None:
            best = i
    return best


class Clock:
    """The denoising step the model is in: None outside any step."""

    def __init__(self):
        self.current = None

    @contextlib.contextmanager
    def timestep(self, t):
        """Hooks run inside this block belong to timestep t (its value, as stored in /timesteps)."""
        value = timestep_value(t)
        if self.current is not None:
            raise RuntimeError(f"timestep({value}) inside timestep({self.current}): steps do not nest")
        self.current = value
        try:
            yield value
        finally:
            self.current = None

    def steps(self, timesteps):
        """Wraps a sampler's loop: `for t in clock.steps(schedule): eps = model(x, t); x = update(x, eps)`
        runs each loop body inside timestep(t). Breaking out of the loop or an exception in it ends the
        step as well (the generator is closed)."""
        for t in timesteps:
            with self.timestep(t):
                yield t
