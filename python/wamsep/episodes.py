"""Episode: one episode of several sampler calls (action chunks), for controllers whose law depends
on the chunk index tau (WA-LQR's r(tau) schedule: `lqr --chunks H --tau-r TAU_R`).

    with steering.episode():                 # tau = 0 for the first sampler call
        for _ in range(3):
            policy.select_action(observation)  # the policy's own loop; tau = 0, 1, 2

The rule that tells sampler calls apart, without editing the loop: a new call begins
- when a driver says so (`SchedulerTimesteps`: each `set_timesteps(...)`; `clock.steps(...)`: each
  loop), or
- when a new step begins with the episode's first timestep value (the first step of its first
  call, or `first_timestep=`) after other steps: diffusion samplers run their schedule from the
  same first value every call.
At each new call after the first, every controller with a `chunk` attribute gets chunk = tau (the
number of calls before it) and every controller is reset (its per-forward-pass state).
"""
from __future__ import annotations

from typing import Any, Callable, List, Optional, Sequence

from .timesteps import Clock, same_timestep, timestep_value


class Episode:
    """Counts the sampler calls of one episode and sets each controller's action chunk.

    Args:
        controllers: the controllers to advance (a WALQR, or any object with `chunk` / `reset()`).
        clock: the clock whose steps are watched (a Steering's).
        first_timestep: the value that starts each sampler call (default: the first step seen).

    Attributes:
        chunk: tau of the sampler call in progress (0 for the first).
        calls: how many sampler calls have begun.
    """

    def __init__(self, controllers: Sequence[Any], clock: Clock, *, first_timestep: Optional[float] = None) -> None:
        self.controllers = list(controllers)
        self.clock = clock
        self.first = None if first_timestep is None else timestep_value(first_timestep)
        self.calls = 0
        self.chunk = 0
        self._pending_call = False  # a driver said a new call begins
        self._steps_in_call = 0
        self._stop: Optional[Callable[[], None]] = None

    def _set_chunk(self, tau: int) -> None:
        self.chunk = tau
        for c in self.controllers:
            if hasattr(c, "chunk"):
                try:
                    c.chunk = tau
                except KeyError as error:
                    raise KeyError(f"{error.args[0]}; this episode's sampler call {tau + 1} needs chunk {tau}: make "
                                   f"the gains with `lqr --chunks` >= the sampler calls per episode") from None
            if hasattr(c, "reset"):
                c.reset()

    def _event(self, event: str, value: Optional[float]) -> None:
        if event == "call":
            self._pending_call = self._steps_in_call > 0
            return
        assert value is not None
        if self.first is None:
            self.first = value
        new_call = self._steps_in_call > 0 and (self._pending_call or same_timestep(value, self.first))
        self._pending_call = False
        if self._steps_in_call == 0 and self.calls == 0:
            self.calls = 1
        elif new_call:
            self.calls += 1
            self._set_chunk(self.calls - 1)
            self._steps_in_call = 0
        self._steps_in_call += 1

    def __enter__(self) -> "Episode":
        if self._stop is not None:
            raise RuntimeError("the episode is entered already")
        self.calls, self._steps_in_call, self._pending_call = 0, 0, False
        self._set_chunk(0)
        self._stop = self.clock.listen(self._event)
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._stop is not None:
            self._stop()
            self._stop = None
