"""Forward hooks on a list of modules, removed on exit (also on an exception): what the Recorder
and the Steering share. A subclass sets `modules`, `clock`, `_handles = []` and `_hook(position)`,
the hook of the module at that position, and optionally `_rank` (where its hooks run among the
package's hooks on one module: 0 first, 1 in entry order, 2 last)."""
from __future__ import annotations

from typing import Any, Callable, Dict, FrozenSet, List, Optional, Tuple, TypeVar

Hooks = TypeVar("Hooks", bound="ForwardHooks")


class ForwardHooks:
    _what = "hooks"  # for the message of a second attach
    _rank = 1        # 0: before the package's other hooks, 1: in entry order, 2: after them
    modules: List[Any]
    clock: Any
    _handles: List[Any]

    def _hook(self, position: int) -> Callable[..., Any]:  # pragma: no cover - every subclass has one
        raise NotImplementedError

    def attach(self: Hooks) -> Hooks:
        """Registers the hooks (a RuntimeError if they are attached already)."""
        if self._handles:
            raise RuntimeError(f"the {self._what} are attached already")
        self._calls: Dict[int, Tuple[int, int]] = {}
        try:
            for position, module in enumerate(self.modules):
                hook = self._hook(position)
                hook._wamsep_rank = self._rank  # type: ignore[attr-defined]
                self._handles.append(module.register_forward_hook(hook))
                _order_hooks(module)
        except BaseException:
            self.detach()
            raise
        return self

    def detach(self) -> None:
        """Removes the hooks."""
        while self._handles:
            self._handles.pop().remove()

    def __enter__(self: Hooks) -> Hooks:
        return self.attach()

    def __exit__(self, *exc: Any) -> None:
        self.detach()

    def _pass(self, position: int) -> int:
        """The forward pass of the current step this call of module `position` is (0, 1, ...): its
        calls counted since the clock's step began."""
        step = self.clock.step
        last = self._calls.get(position)
        index = last[1] + 1 if last is not None and last[0] == step else 0
        self._calls[position] = (step, index)
        return index


def _order_hooks(module: Any) -> None:
    """Puts the package's rank-0 hooks first and rank-2 hooks last on the module, the others (and
    hooks not the package's) in the order they were registered."""
    hooks = getattr(module, "_forward_hooks", None)
    if hooks is None:
        return
    ranks = {key: getattr(hook, "_wamsep_rank", 1) for key, hook in hooks.items()}
    for key in [k for k, r in ranks.items() if r == 0][::-1]:
        hooks.move_to_end(key, last=False)
    for key in [k for k, r in ranks.items() if r == 2]:
        hooks.move_to_end(key)


def passes_spec(name: str, passes: Any) -> Optional[FrozenSet[int]]:
    """passes= of a Recorder or Steering as a set of pass indices (None: every pass)."""
    if passes is None or (isinstance(passes, str) and passes == "all"):
        return None
    values = [passes] if isinstance(passes, int) else list(passes)
    if not values or not all(isinstance(p, int) and not isinstance(p, bool) and p >= 0 for p in values):
        raise ValueError(f"{name}: expected 'all', a pass index >= 0 or a list of them, got {passes!r}")
    return frozenset(values)
