"""Clock: which denoising step (and which forward pass of it) the hooks of a Recorder or Steering are in.

A hook sees a block's output, not the sampler's state, so something says which step it is in:

- the sampler loop: `with clock.timestep(t): model(...)`, or `for t in clock.steps(schedule): ...`;
- the denoiser's own calls, for a loop one cannot edit: `with ForwardTimesteps(denoiser, "timestep"):`
  reads the timestep argument of each call of `denoiser.forward` (a parameter name, a position, or
  a function of (args, kwargs)) and runs the call inside that step;
- a scheduler's own calls: `with SchedulerTimesteps(scheduler):` opens the first step of
  `scheduler.timesteps` at `set_timesteps(...)` and the next one at each `step(...)`.

Every Recorder, Steering and driver made without `clock=` shares one process-wide clock
(`shared_clock()`), so they need no wiring. Steps and passes: consecutive entries with the same
timestep value are one step, each call of a hooked module within a step is one forward pass of it
(pass 0, 1, ...: classifier-free guidance's conditional and unconditional calls). Hooks read
`clock.current` and `clock.step` (a number that grows with every new step).
"""
from __future__ import annotations

import contextlib
import inspect
import math
from typing import Any, Callable, Iterable, Iterator, List, Optional, Sequence, Union

# Timesteps are matched by value within this relative tolerance (the CLI's kTimestepTolerance):
# a float32 timestep stored as float64 matches the sampler's value.
TIMESTEP_TOLERANCE = 1e-6

#: What a driver reads the timestep from: a parameter name, a position, or a function of (args, kwargs).
TimestepArgument = Union[str, int, Callable[[tuple, dict], Any]]


def timestep_value(t: Any) -> float:
    """A timestep as a float.

    Args:
        t: a Python or numpy number, or a tensor / array whose values are all equal (a sampler's
            per-sample timestep tensor).

    Returns:
        The value as a float.

    Raises:
        ValueError: an array of different values, an empty one, or a value that is not finite.
    """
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


def same_timestep(a: float, b: float) -> bool:
    """Whether two timestep values match (exactly, or within TIMESTEP_TOLERANCE relative)."""
    return a == b or abs(a - b) <= TIMESTEP_TOLERANCE * max(abs(a), abs(b))


def find_timestep(values: Sequence[float], t: float) -> Optional[int]:
    """The position of t in values (matched within TIMESTEP_TOLERANCE, an exact match first), or None."""
    best = None
    for i, v in enumerate(values):
        if v == t:
            return i
        if abs(v - t) <= TIMESTEP_TOLERANCE * max(abs(v), abs(t)) and best is None:
            best = i
    return best


class Clock:
    """The denoising step the model is in: `current` is its value (None outside any step).

    `step` counts the steps begun (consecutive entries with the same value are one step, so the
    two calls of classifier-free guidance inside one step are two passes of it). `listen(f)` calls
    f(event, value) at each new step ("step") and at each new sampler call a driver sees ("call").

    Example:
        >>> import wamsep
        >>> clock = wamsep.Clock()
        >>> with clock.timestep(999):
        ...     clock.current
        999.0
        >>> [(t, clock.current) for t in clock.steps([999, 500])]
        [(999, 999.0), (500, 500.0)]
    """

    def __init__(self) -> None:
        self.current: Optional[float] = None
        self.step: int = 0
        self._last: Optional[float] = None  # the value of the last step begun
        self._open = False  # a step opened by begin() (a scheduler driver), not by a with-block
        self._listeners: List[Callable[[str, Optional[float]], None]] = []

    # -- listeners (Steering.episode)
    def listen(self, listener: Callable[[str, Optional[float]], None]) -> Callable[[], None]:
        """Calls listener(event, value) at each "step" and "call" event; returns the function that stops it."""
        self._listeners.append(listener)
        return lambda: self._listeners.remove(listener) if listener in self._listeners else None

    def _emit(self, event: str, value: Optional[float]) -> None:
        for listener in list(self._listeners):
            listener(event, value)

    def new_call(self) -> None:
        """A new sampler call begins: the next timestep is a new step even if it equals the last one."""
        self._last = None
        self._emit("call", None)

    # -- steps
    def _enter(self, value: float) -> None:
        if self._last is None or not same_timestep(value, self._last):
            self.step += 1
            self._last = value
            self._emit("step", value)
        self.current = value

    def begin(self, t: Any) -> float:
        """Opens step t until end() or the next begin() (what a scheduler driver does)."""
        value = timestep_value(t)
        if self.current is not None and not self._open:
            raise RuntimeError(f"begin({value}) inside timestep({self.current})")
        self._open = True
        self._enter(value)
        return value

    def end(self) -> None:
        """Closes a step opened by begin()."""
        if self._open:
            self._open, self.current = False, None

    @contextlib.contextmanager
    def timestep(self, t: Any) -> Iterator[float]:
        """Hooks run inside this block belong to timestep t (its value, as stored in /timesteps).

        Inside a step of the same value (a driver and the loop both saying it) the block is part of
        that step; inside another step it is a RuntimeError (steps do not nest).
        """
        value = timestep_value(t)
        if self.current is not None and not self._open:
            if same_timestep(value, self.current):
                yield self.current
                return
            raise RuntimeError(f"timestep({value}) inside timestep({self.current}): steps do not nest")
        opened, self._open = self._open, False
        self._enter(value)
        try:
            yield value
        finally:
            self.current = None
            if opened:  # back to the scheduler's open step
                self._open, self.current = True, self._last

    def steps(self, timesteps: Iterable[Any]) -> Iterator[Any]:
        """Wraps a sampler's loop.

        `for t in clock.steps(schedule): eps = model(x, t); x = update(x, eps)` runs each loop body
        inside timestep(t). Breaking out of the loop or an exception in it ends the step as well (the
        generator is closed).
        """
        self.new_call()
        for t in timesteps:
            with self.timestep(t):
                yield t


_SHARED = Clock()


def shared_clock() -> Clock:
    """The process-wide clock every Recorder, Steering and driver made without `clock=` uses."""
    return _SHARED


def _extractor(module: Any, timestep: TimestepArgument) -> Callable[[tuple, dict], Any]:
    if callable(timestep):
        return timestep
    if isinstance(timestep, bool) or not isinstance(timestep, (str, int)):
        raise TypeError(f"timestep: expected a parameter name, a position or a function of (args, kwargs), got {timestep!r}")
    if isinstance(timestep, int):
        position = timestep
        return lambda args, kwargs: args[position]
    signature = inspect.signature(module.forward)
    if timestep not in signature.parameters:
        raise ValueError(f"timestep: {type(module).__name__}.forward has no parameter {timestep!r} "
                         f"(it has {list(signature.parameters)})")
    name = timestep

    def extract(args: tuple, kwargs: dict) -> Any:
        bound = signature.bind(*args, **kwargs)
        bound.apply_defaults()
        return bound.arguments[name]

    return extract


class ForwardTimesteps:
    """Drives a clock from the denoiser's own calls, for a sampler loop one does not edit.

    While attached (a with-block), each call of `denoiser(...)` runs inside `clock.timestep(t)`,
    t read from the call's arguments: `timestep` is the forward's parameter name ("timestep",
    "t"), its position among the positional arguments, or a function (args, kwargs) -> t. The
    denoiser's `forward` is wrapped on the instance and restored on exit; its hooks run as before.

    Args:
        denoiser: the torch module the sampler calls once per pass (the whole model, not a block).
        timestep: where its timestep argument is.
        clock: the clock to drive (default: the shared one).

    Raises:
        ValueError: `timestep` names no parameter of the denoiser's forward.
        TypeError: `timestep` is not a name, a position or a function.

    Example:
        >>> import wamsep
        >>> from wamsep.tinydit import TinyDiT, episodes
        >>> model = TinyDiT(seed=0)  # 6 blocks, D = 32, DDIM over 999, 749, 500, 250, 0
        >>> with wamsep.ForwardTimesteps(model, "t"), \\
        ...      wamsep.Recorder(model.blocks, timesteps=model.timesteps) as recorder:
        ...     with recorder.sample("pos", "task_0", "clean"):
        ...         actions = model.sample(episodes(model, 0, 4, seed=1))  # the model's own loop, unedited
        >>> recorder.sink.arrays("clean", "task_0", "pos").shape  # [N, L, T, D]
        (4, 6, 5, 32)
    """

    def __init__(self, denoiser: Any, timestep: TimestepArgument, *, clock: Optional[Clock] = None) -> None:
        self.denoiser = denoiser
        self.clock = clock if clock is not None else shared_clock()
        self._extract = _extractor(denoiser, timestep)
        self._saved: Optional[tuple] = None

    def attach(self) -> "ForwardTimesteps":
        """Wraps the denoiser's forward (a RuntimeError if this driver is attached already)."""
        if self._saved is not None:
            raise RuntimeError("the timestep driver is attached already")
        module, clock, extract = self.denoiser, self.clock, self._extract
        had_own = "forward" in vars(module)
        original = module.forward

        def forward(*args: Any, **kwargs: Any) -> Any:
            with clock.timestep(extract(args, kwargs)):
                return original(*args, **kwargs)

        forward.__wrapped__ = original  # type: ignore[attr-defined]
        module.forward = forward
        self._saved = (had_own, original)
        return self

    def detach(self) -> None:
        """Restores the denoiser's forward."""
        if self._saved is None:
            return
        had_own, original = self._saved
        if had_own:
            self.denoiser.forward = original
        else:
            del self.denoiser.forward
        self._saved = None

    def __enter__(self) -> "ForwardTimesteps":
        return self.attach()

    def __exit__(self, *exc: Any) -> None:
        self.detach()


class SchedulerTimesteps:
    """Drives a clock from a scheduler object's own calls (a diffusers scheduler, or any object
    with `set_timesteps(...)`, a `timesteps` sequence after it and `step(model_output, timestep, ...)`).

    `set_timesteps(...)` starts a sampler call and opens the step `timesteps[0]`; each `step(out, t,
    ...)` closes step t and opens the one after it in `timesteps` (none after the last). So the model
    calls between two scheduler steps belong to the step the scheduler is about to take, whatever
    the loop looks like. Both methods are wrapped on the instance and restored on exit.

    Args:
        scheduler: the scheduler the sampler loop uses.
        clock: the clock to drive (default: the shared one).

    Raises:
        TypeError: the scheduler has no set_timesteps() or step().

    Example:
        >>> import wamsep
        >>> class Scheduler:  # what the driver uses of a diffusers scheduler
        ...     def set_timesteps(self, steps):
        ...         self.timesteps = [999.0, 500.0, 0.0][:steps]
        ...     def step(self, model_output, timestep):
        ...         return model_output
        >>> scheduler, seen = Scheduler(), []
        >>> with wamsep.SchedulerTimesteps(scheduler) as driver:
        ...     scheduler.set_timesteps(3)
        ...     for t in scheduler.timesteps:  # a loop that never mentions the clock
        ...         seen.append(driver.clock.current)
        ...         x = scheduler.step(None, t)
        >>> seen
        [999.0, 500.0, 0.0]
    """

    def __init__(self, scheduler: Any, *, clock: Optional[Clock] = None) -> None:
        for name in ("set_timesteps", "step"):
            if not callable(getattr(scheduler, name, None)):
                raise TypeError(f"scheduler: {type(scheduler).__name__} has no {name}() method")
        self.scheduler = scheduler
        self.clock = clock if clock is not None else shared_clock()
        self._saved: Optional[dict] = None
        self._schedule: List[float] = []
        self._index = 0

    def _open(self, index: int) -> None:
        self._index = index
        self.clock.end()
        if index < len(self._schedule):
            self.clock.begin(self._schedule[index])

    def attach(self) -> "SchedulerTimesteps":
        """Wraps the scheduler's set_timesteps and step."""
        if self._saved is not None:
            raise RuntimeError("the scheduler driver is attached already")
        scheduler = self.scheduler
        saved = {name: ("set_timesteps" in vars(scheduler) if name == "set_timesteps" else "step" in vars(scheduler),
                        getattr(scheduler, name)) for name in ("set_timesteps", "step")}
        set_timesteps, step = saved["set_timesteps"][1], saved["step"][1]

        def wrapped_set_timesteps(*args: Any, **kwargs: Any) -> Any:
            result = set_timesteps(*args, **kwargs)
            self._schedule = [timestep_value(t) for t in scheduler.timesteps]
            self.clock.end()
            self.clock.new_call()
            self._open(0)
            return result

        def wrapped_step(model_output: Any, timestep: Any, *args: Any, **kwargs: Any) -> Any:
            result = step(model_output, timestep, *args, **kwargs)
            self._open(self._index + 1)  # the entry after the open one (a schedule may repeat a value: Heun)
            return result

        scheduler.set_timesteps = wrapped_set_timesteps
        scheduler.step = wrapped_step
        self._saved = saved
        return self

    def detach(self) -> None:
        """Restores the scheduler's methods and closes an open step."""
        if self._saved is None:
            return
        for name, (had_own, original) in self._saved.items():
            if had_own:
                setattr(self.scheduler, name, original)
            else:
                delattr(self.scheduler, name)
        self._saved = None
        self.clock.end()

    def __enter__(self) -> "SchedulerTimesteps":
        return self.attach()

    def __exit__(self, *exc: Any) -> None:
        self.detach()
