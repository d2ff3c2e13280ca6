"""Whether a steer reaches the actions: replay paired clean / perturbed inputs through the sampler,
unsteered and steered, with the same sampler noise, and compare the action chunks (issue 29, item 5).

    steering = wamsep.Steering(model.blocks, actadd, tokens=model.action_tokens)
    result = wamsep.action_reach(model, clean, perturbed, steering)
    print(result)  # reach 0.93 [0.90, 0.95], clean change 0.41 [0.37, 0.45] (32 pairs)

Definitions, per pair k (sample k of `clean` with sample k of `perturbed`), with a_x the action
chunk [A, action_dim] the sampler returns for input x and ||.|| the Euclidean norm over the whole
chunk:
    error_k    = ||a(pert_k) - a(clean_k)||              the perturbation's action error
    residual_k = ||a_steered(pert_k) - a(clean_k)||      what is left of it under the steer
    shift_k    = ||a_steered(clean_k) - a(clean_k)||     what the steer does where nothing is wrong
and over the pairs (ratios of sums, so that pairs the perturbation barely moves weigh little):
    reach        = 1 - sum_k residual_k / sum_k error_k   (1: the steer removes the error; 0: it
                   removes none, as a zero steer; < 0: it makes the actions worse)
    clean_change = sum_k shift_k / sum_k error_k          (0: clean inputs untouched; 1: it moves clean
                   actions as far as the perturbation moves them)
Intervals: percentile bootstrap over pairs (`bootstrap` resamples drawn from numpy's default_rng(seed)).
No action error (sum_k error_k = 0: the perturbed inputs gave the clean actions, as where a perturbation
changes the state rather than what the model reads, and the pairs are the clean and perturbed readings of
one state): there is nothing for a steer to remove, and the ratios are undefined. action_reach raises
NoActionError then; with allow_no_error=True it returns an ActionReach with no_action_error True and the
four ratios and their intervals NaN (write_reach_table writes such a row with action_error 0 and the
ratios empty, and the verdicts call that steer not steerable).

The sampler: `sample(inputs, steps)` returns the action chunks [N, A, action_dim] for a batch of
inputs, running its denoising loop over `steps` (a Clock's steps over the timesteps: each loop body
inside the step's timestep context, as Recorder.steps / Steering.steps give). Default:
`model.sample(inputs, steps=steps)`, the interface of wamsep.tinydit.TinyDiT and of the benchmark's
models (bench/closed_loop/policy.py). The same sampler noise: inputs that carry it (TinyDiT's
episodes: "noise") replay it as given; a sampler that draws noise from torch's global generator
gets torch.manual_seed(seed) before each of the four runs (inside torch.random.fork_rng over the CPU
and every CUDA device, so the caller's generator states are left as they were).
"""
import dataclasses
from typing import TYPE_CHECKING, Any, Callable, Dict, Iterable, Optional, Tuple

import numpy as np

if TYPE_CHECKING:
    from .steering import Steering


@dataclasses.dataclass(frozen=True)
class ActionReach:
    """action_reach's result (definitions: the module's docstring). Arrays are per pair, float64."""

    reach: float
    reach_interval: Tuple[float, float]
    clean_change: float
    clean_change_interval: Tuple[float, float]
    error: np.ndarray
    residual: np.ndarray
    shift: np.ndarray
    level: float

    @property
    def no_action_error(self) -> bool:
        """True where the perturbed inputs gave the clean actions: no error to remove, the ratios NaN."""
        return not bool(self.error.sum() > 0)

    @property
    def pairs(self) -> int:
        """N: the pairs the reach was measured on."""
        return int(self.error.shape[0])

    def __str__(self) -> str:
        if self.no_action_error:
            return (f"no action error: the perturbed inputs gave the clean actions ({self.pairs} pairs; the steer moves "
                    f"clean actions by {self.shift.mean():.4g} on average)")
        lo, hi = self.reach_interval
        clo, chi = self.clean_change_interval
        return (f"reach {self.reach:.3f} [{lo:.3f}, {hi:.3f}], clean change {self.clean_change:.3f} "
                f"[{clo:.3f}, {chi:.3f}] ({self.pairs} pairs, mean action error {self.error.mean():.4g}, "
                f"{100 * self.level:g}% bootstrap intervals)")


class NoActionError(ValueError):
    """The perturbed inputs gave the clean inputs' actions exactly: there is no action error for a steer to remove."""


def _actions(sample: Callable[[Any, Any], Any], inputs: Any, steps: Any, seed: int) -> np.ndarray:
    import torch

    devices = list(range(torch.cuda.device_count())) if torch.cuda.is_available() else []
    with torch.random.fork_rng(devices=devices):
        torch.manual_seed(seed)
        with torch.no_grad():
            out = sample(inputs, steps)
    out = out[0] if isinstance(out, (tuple, list)) else out
    array = out.detach().cpu().double().numpy() if hasattr(out, "detach") else np.asarray(out, dtype=np.float64)
    return array.reshape(array.shape[0], -1)


def _ratio_interval(numerator: np.ndarray, denominator: np.ndarray, bootstrap: int, level: float, seed: int,
                    transform: Callable[[np.ndarray], np.ndarray]) -> Tuple[float, float]:
    rng = np.random.default_rng(seed)
    n = numerator.shape[0]
    picks = rng.integers(0, n, size=(bootstrap, n))
    num, den = numerator[picks].sum(1), denominator[picks].sum(1)
    with np.errstate(divide="ignore", invalid="ignore"):
        values = transform(num / den)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return (float("nan"), float("nan"))
    tail = 50 * (1 - level)
    lo, hi = (float(v) for v in np.percentile(values, [tail, 100 - tail]))
    return (lo, hi)


def reach_from_actions(clean: Any, perturbed: Any, clean_steered: Any, perturbed_steered: Any, *, bootstrap: int = 2000,
                       level: float = 0.95, seed: int = 0, allow_no_error: bool = False) -> ActionReach:
    """ActionReach from the four runs' action chunks ([N, ...] each, sample k of each the same pair):
    the arithmetic of action_reach, for actions obtained some other way (allow_no_error: as there)."""
    runs = [np.asarray(a, dtype=np.float64).reshape(np.shape(a)[0], -1) for a in
            (clean, perturbed, clean_steered, perturbed_steered)]
    if len({r.shape for r in runs}) != 1 or runs[0].shape[0] == 0:
        raise ValueError(f"action chunks: expected four arrays of one shape [N, ...] with N > 0, got "
                         f"{[r.shape for r in runs]}")
    if not all(np.isfinite(r).all() for r in runs):
        raise ValueError("action chunks: a value is not finite")
    a, p, a_s, p_s = runs
    error = np.linalg.norm(p - a, axis=1)
    residual = np.linalg.norm(p_s - a, axis=1)
    shift = np.linalg.norm(a_s - a, axis=1)
    total = error.sum()
    if not 0 < level < 1:
        raise ValueError(f"level: expected a number in (0, 1), got {level}")
    bootstrap = int(bootstrap)
    if bootstrap < 1:
        raise ValueError(f"bootstrap: expected at least 1 resample, got {bootstrap}")
    if not total > 0:
        if not allow_no_error:
            raise NoActionError("the perturbed inputs give the clean inputs' actions exactly: there is no action error "
                                "for a steer to remove (allow_no_error=True records it)")
        nan = float("nan")
        return ActionReach(reach=nan, reach_interval=(nan, nan), clean_change=nan, clean_change_interval=(nan, nan),
                           error=error, residual=residual, shift=shift, level=float(level))
    return ActionReach(
        reach=float(1 - residual.sum() / total),
        reach_interval=_ratio_interval(residual, error, bootstrap, level, seed, lambda r: 1 - r),
        clean_change=float(shift.sum() / total),
        clean_change_interval=_ratio_interval(shift, error, bootstrap, level, seed, lambda r: r),
        error=error, residual=residual, shift=shift, level=float(level))


def action_reach(model: Any, clean: Any, perturbed: Any, steering: "Steering", *,
                 sample: Optional[Callable[[Any, Any], Any]] = None, timesteps: Optional[Iterable[float]] = None,
                 seed: int = 0, bootstrap: int = 2000, level: float = 0.95, allow_no_error: bool = False) -> ActionReach:
    """How much of the perturbation's action error the steer removes, and how far it moves clean actions.

    model: the policy (its `timesteps`, and `sample` unless `sample=` is given). clean, perturbed: the
    paired inputs, one batch each (sample k of one with sample k of the other; the same sampler noise).
    steering: a wamsep.Steering (not entered: this function enters it for the two steered runs and
    calls its rollout() before each). sample: sample(inputs, steps) -> actions [N, ...] (default:
    model.sample(inputs, steps=steps)). timesteps: the sampler's schedule (default model.timesteps).
    seed: torch's seed before each sampler run, and the bootstrap's. allow_no_error: where the perturbed
    inputs give the clean actions, return an ActionReach with no_action_error True (default: raise
    NoActionError). Returns an ActionReach.

    Args:
        model: the policy.
        clean: the clean inputs.
        perturbed: the perturbed inputs, paired with `clean`.
        steering: the Steering to measure, not entered.
        sample: the sampler, sample(inputs, steps) -> actions.
        timesteps: the sampler's schedule.
        seed: the seed of the sampler runs and of the bootstrap.
        bootstrap: the bootstrap's resamples.
        level: the intervals' level.
        allow_no_error: record, rather than raise, inputs with no action error.

    Returns:
        The ActionReach: reach and clean_change with their intervals, and the per-pair errors.

    Raises:
        TypeError: `steering` is not a Steering.
        RuntimeError: `steering` is entered already.
        ValueError: unpaired batches.
        NoActionError: perturbed inputs with no action error to remove (a ValueError), unless allow_no_error.

    Example:
        >>> import wamsep
        >>> from wamsep.tinydit import TinyDiT, episodes
        >>> model = TinyDiT(seed=0)  # 6 blocks, D = 32, DDIM over 999, 749, 500, 250, 0
        >>> clean, perturbed = (episodes(model, 0, 8, seed=2, perturbation=p) for p in (None, "noise"))
        >>> nothing = wamsep.ActAdd({})  # a steer that adds nothing removes nothing
        >>> result = wamsep.action_reach(model, clean, perturbed, wamsep.Steering(model.blocks, nothing), bootstrap=100)
        >>> result.reach, result.clean_change, result.pairs
        (0.0, 0.0, 8)
    """
    from .steering import Steering

    if not isinstance(steering, Steering):
        raise TypeError(f"steering: expected a wamsep.Steering (not entered), got {type(steering).__name__}")
    if steering._handles:
        raise RuntimeError("steering: its hooks are attached already; pass it un-entered, action_reach enters it")
    schedule = list(model.timesteps if timesteps is None else timesteps)
    run = sample if sample is not None else (lambda inputs, steps: model.sample(inputs, steps=steps))
    actions: Dict[str, np.ndarray] = {}
    for name, inputs in (("clean", clean), ("perturbed", perturbed)):
        actions[name] = _actions(run, inputs, steering.clock.steps(schedule), seed)
    with steering:
        for name, inputs in (("clean", clean), ("perturbed", perturbed)):
            steering.rollout()
            actions[name + "_steered"] = _actions(run, inputs, steering.clock.steps(schedule), seed)
    if actions["clean"].shape != actions["perturbed"].shape:
        raise ValueError(f"clean and perturbed inputs gave actions of shapes {actions['clean'].shape} and "
                         f"{actions['perturbed'].shape}: expected paired batches of one size")
    return reach_from_actions(actions["clean"], actions["perturbed"], actions["clean_steered"],
                              actions["perturbed_steered"], bootstrap=bootstrap, level=level, seed=seed,
                              allow_no_error=allow_no_error)
